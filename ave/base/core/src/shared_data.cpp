#include "ave/base/core/shared_data.hpp"

#include <cstdlib>

namespace ave::base::core {

std::optional<std::filesystem::path> find_shared_dir(const std::filesystem::path& start) {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("AVE_SHARED_DIR"); env != nullptr && *env != '\0') {
    fs::path p(env);
    if (fs::is_directory(p)) return fs::canonical(p);
    return std::nullopt;
  }
  std::error_code ec;
  fs::path dir = fs::weakly_canonical(fs::absolute(start, ec), ec);
  while (!dir.empty()) {
    fs::path sibling = dir.parent_path() / "shared";
    if (fs::exists(dir / "CMakePresets.json") && fs::is_directory(sibling / "data")) return sibling;
    if (dir == dir.parent_path()) break;
    dir = dir.parent_path();
  }
  return std::nullopt;
}

} // namespace ave::base::core
