#pragma once
// Where a file is expected, a FIFO, a device or a directory must get an error naming it, never a
// reader that waits forever for a writer (a FIFO's open() blocks) or reads without end
// (/dev/zero). Readers that open a file themselves do it with O_NONBLOCK and check fstat (see
// open_regular_file); a library that opens by name (GDAL, SQLite, Exiv2) is given the name only
// after require_regular_file.
#include <filesystem>

namespace ave::base::core {

// Throws ave::base::core::InputError naming `path` when it does not exist, cannot be reached (a
// symlink loop, no permission) or is not a regular file (after following symlinks). Does not
// open it, so it never blocks.
void require_regular_file(const std::filesystem::path& path);

// Opens `path` read-only (O_CLOEXEC) without blocking on a FIFO and returns the descriptor (the
// caller closes it) once fstat says it is a regular file; throws as require_regular_file, or
// InputError "cannot open: <why>".
int open_regular_file(const std::filesystem::path& path);

} // namespace ave::base::core
