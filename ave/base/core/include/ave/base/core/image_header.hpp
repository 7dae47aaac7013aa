#pragma once
// What an encoded image says of itself, read from its headers without decoding it: enough to
// refuse, at the boundary, bytes that only start like an image (random data after FF D8 FF, a
// truncated file, a 100×100 image claiming 16384×16384) before anything stores them.
//
// JPEG: the markers from SOI to the first SOS are walked (each segment's length must fit), the
// frame header (SOF0..SOF15) gives the size, and the data must end with EOI (FF D9; zero bytes
// after it, as camera drivers pad their buffers, are allowed). PNG: the
// signature, IHDR as the first chunk (its CRC checked) gives the size, and the data must end with
// the IEND chunk. Cost: a walk over the headers plus a look at the last bytes, no pixel decoded.
#include <cstdint>
#include <span>
#include <string>

namespace ave::base::core {

enum class ImageFormat { jpeg, png };

struct ImageHeader {
  std::uint32_t width_px = 0;
  std::uint32_t height_px = 0;
  std::string problem;  // "" when the bytes are a complete image of `format`; else why not
  explicit operator bool() const { return problem.empty(); }
};

// Never throws; any input is safe.
ImageHeader read_image_header(std::span<const std::uint8_t> bytes, ImageFormat format);

} // namespace ave::base::core
