#pragma once
// A fresh private (0700) directory under the system's temporary directory ($TMPDIR, else /tmp)
// with a short name: what local sockets need, since a socket path has at most 107 bytes.
#include <filesystem>
#include <string>

namespace ave::base::core {

// `prefix` followed by six random characters. Throws ave::base::core::OutputError naming the temporary
// directory when it cannot be made.
std::filesystem::path make_temporary_directory(const std::string& prefix);

} // namespace ave::base::core
