#include "ave/base/core/temp_dir.hpp"

#include "ave/base/core/error.hpp"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <vector>

namespace ave::base::core {

std::filesystem::path make_temporary_directory(const std::string& prefix) {
  std::error_code ec;
  std::filesystem::path base = std::filesystem::temp_directory_path(ec);
  if (ec) throw OutputError("TMPDIR", "no temporary directory: " + ec.message());
  const std::string pattern = (base / (prefix + "XXXXXX")).string();
  std::vector<char> name(pattern.begin(), pattern.end());
  name.push_back('\0');
  if (::mkdtemp(name.data()) == nullptr) throw OutputError(base.string(), std::string("cannot make a directory: ") + std::strerror(errno));
  return std::filesystem::path(name.data());
}

} // namespace ave::base::core
