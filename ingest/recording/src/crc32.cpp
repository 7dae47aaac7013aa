#include "crc32.hpp"

#include <zlib.h>

namespace ave::ingest::recording::detail {

std::uint32_t crc32_update(std::uint32_t crc, const void* data, std::size_t size) {
  // zlib returns its initial value (0) for a null buffer whatever `crc` is; an empty span's
  // data() may be null, and an empty piece must leave a running CRC as it is.
  if (size == 0) return crc;
  return static_cast<std::uint32_t>(crc32_z(crc, static_cast<const Bytef*>(data), size));
}

} // namespace ave::ingest::recording::detail
