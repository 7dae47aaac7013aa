#pragma once
#include <filesystem>
#include <optional>

namespace ave::base::core {

// Where the real third-party data lives: $AVE_SHARED_DIR if set, else ../shared relative to
// the project root (found by walking up from `start` to the directory holding CMakePresets.json
// and a `shared` sibling). Returns nullopt when no such directory exists.
std::optional<std::filesystem::path> find_shared_dir(const std::filesystem::path& start);

} // namespace ave::base::core
