#pragma once
// Shared secrets (the tokens of TCP listeners) live in files, so they are not in the process list
// or the configuration: the file's first line, trailing whitespace removed.
#include <filesystem>
#include <string>

namespace ave::base::core {

// Throws ave::base::core::InputError naming the file when it is not a regular file, is larger than 4096
// bytes, or holds no token of at least `min_length` characters. Warns (once per call) when
// others may read it.
std::string read_token_file(const std::filesystem::path& file, std::size_t min_length = 16);

} // namespace ave::base::core
