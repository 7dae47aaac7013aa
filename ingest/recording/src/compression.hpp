#pragma once
// Chunk compression: zstd (one Zstandard frame) and lz4 (one LZ4 frame, as MCAP requires).
// Both are deterministic for the same input and level (single-threaded, no timestamps).
#include "ingest/recording/mcap_types.hpp"

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace ave::ingest::recording::detail {

// Compresses `size` bytes; level 0 means the library default. Throws std::runtime_error on an
// internal compressor failure (not expected for valid arguments).
std::vector<std::uint8_t> compress(Compression c, int level, const std::uint8_t* data, std::size_t size);

// Decompresses exactly `uncompressed_size` bytes (the caller has already checked it against its
// limit). Returns nullopt with `why` set when the data is not a valid frame of that size.
std::optional<std::vector<std::uint8_t>> decompress(Compression c, const std::uint8_t* data, std::size_t size,
                                                    std::size_t uncompressed_size, std::string& why);

// Decompresses as much of a possibly truncated frame as it can, up to `max_size` bytes (recovery
// of a torn chunk: counting the messages it held).
std::vector<std::uint8_t> decompress_prefix(Compression c, const std::uint8_t* data, std::size_t size,
                                            std::size_t max_size);

} // namespace ave::ingest::recording::detail
