#pragma once
// The viewer's compact world cache: a versioned little-endian binary file that holds a
// WorldModel exactly (every field, every double bit for bit) and loads with one read and a
// parse. The format is described in world_cache.cpp.
#include "ave/world/model/world_model.hpp"

#include <filesystem>

namespace ave::world::files {

// The format version this build writes and the only one it reads.
inline constexpr unsigned world_cache_version = 1;

// Writes `world` to `path` atomically (temporary file in the same directory, fsync, rename).
// Throws ave::base::core::OutputError naming `path` when it cannot be written (directory missing, disk full,
// `path` exists and is not a regular file).
void write_world_cache(const model::WorldModel& world, const std::filesystem::path& path);

// Reads a cache written by write_world_cache. Throws ave::base::core::InputError naming `path` when the file
// cannot be read, is not a world cache, has another version, is truncated or corrupt (checksums),
// or holds values out of range. Allocations are bounded by the file's size: no count in the file
// is trusted before it is checked against the bytes that remain.
model::WorldModel read_world_cache(const std::filesystem::path& path);

} // namespace ave::world::files
