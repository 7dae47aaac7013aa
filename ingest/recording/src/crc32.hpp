#pragma once
// CRC-32 as MCAP uses it (IEEE 802.3, reflected polynomial 0xEDB88320, initial value and final
// XOR 0xFFFFFFFF), computed by zlib's crc32_z. Incremental: crc32_update(crc32_update(0, a), b) ==
// crc32(a+b).
#include <cstddef>
#include <cstdint>

namespace ave::ingest::recording::detail {

// `crc` is a previous result (0 to start); returns the CRC of everything so far.
std::uint32_t crc32_update(std::uint32_t crc, const void* data, std::size_t size);
inline std::uint32_t crc32(const void* data, std::size_t size) { return crc32_update(0, data, size); }

} // namespace ave::ingest::recording::detail
