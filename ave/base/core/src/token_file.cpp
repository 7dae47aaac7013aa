#include "ave/base/core/token_file.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>

#include <cstdio>
#include <fstream>
#include <sys/stat.h>

namespace ave::base::core {

std::string read_token_file(const std::filesystem::path& file, std::size_t min_length) {
  const std::string name = file.string();
  struct stat st {};
  if (::stat(file.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) throw InputError(name, "is not a readable token file");
  constexpr off_t max_bytes = 4096;
  if (st.st_size > max_bytes) throw InputError(name, "is larger than 4096 bytes; a token file holds one line");
  // ave_core has no logger: the warning goes to stderr directly.
  if ((st.st_mode & 0077) != 0) std::fprintf(stderr, "warning: %s is readable by others (mode %04o); chmod 600 it\n", name.c_str(), st.st_mode & 07777);
  std::ifstream in(file, std::ios::binary);
  std::string token;
  if (!in || !std::getline(in, token)) throw InputError(name, "cannot be read or is empty");
  while (!token.empty() && (token.back() == '\r' || token.back() == ' ' || token.back() == '\t')) token.pop_back();
  if (token.size() < min_length) throw InputError(name, fmt::format("holds no token of at least {} characters", min_length));
  return token;
}

} // namespace ave::base::core
