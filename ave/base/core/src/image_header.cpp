#include "ave/base/core/image_header.hpp"

#include <zlib.h>

#include <array>
#include <cstddef>

namespace ave::base::core {
namespace {

std::uint32_t be16(std::span<const std::uint8_t> b, std::size_t at) {
  return static_cast<std::uint32_t>(b[at]) << 8 | b[at + 1];
}
std::uint32_t be32(std::span<const std::uint8_t> b, std::size_t at) { return be16(b, at) << 16 | be16(b, at + 2); }

ImageHeader failed(std::string why) {
  ImageHeader h;
  h.problem = std::move(why);
  return h;
}

// SOFn are C0..CF except DHT (C4), JPG (C8) and DAC (CC), which share the range.
bool is_frame_header(std::uint8_t marker) {
  return marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
}

ImageHeader jpeg_header(std::span<const std::uint8_t> b) {
  if (b.size() < 4 || b[0] != 0xFF || b[1] != 0xD8) return failed("not a JPEG (no SOI marker)");
  ImageHeader h;
  bool have_frame = false;
  std::size_t at = 2;
  for (;;) {
    if (at + 1 >= b.size()) return failed("JPEG ends inside its headers");
    if (b[at] != 0xFF) return failed("JPEG header is not a marker where one must be");
    while (at + 1 < b.size() && b[at + 1] == 0xFF) ++at;  // fill bytes
    if (at + 1 >= b.size()) return failed("JPEG ends inside its headers");
    const std::uint8_t marker = b[at + 1];
    at += 2;
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) continue;  // no length
    if (marker == 0xD8 || marker == 0xD9) return failed("JPEG has no image data before its end");
    if (at + 2 > b.size()) return failed("JPEG ends inside its headers");
    const std::size_t length = be16(b, at);
    if (length < 2 || at + length > b.size()) return failed("a JPEG segment runs past the end of the data");
    if (is_frame_header(marker)) {
      if (length < 8) return failed("JPEG frame header is too short");
      h.height_px = be16(b, at + 3);
      h.width_px = be16(b, at + 5);
      if (h.width_px == 0 || h.height_px == 0) return failed("JPEG frame header gives a zero size");
      have_frame = true;
    }
    at += length;
    if (marker == 0xDA) break;  // SOS: entropy-coded data follows
  }
  if (!have_frame) return failed("JPEG has no frame header (SOF) before its scan");
  // A complete JPEG ends with EOI; camera drivers pad their buffers with zeros after it
  // (devices/rig's jpeg_is_complete allows the same).
  std::size_t end = b.size();
  while (end > at && b[end - 1] == 0x00) --end;
  const bool eoi = end >= at + 2 && b[end - 2] == 0xFF && b[end - 1] == 0xD9;
  if (!eoi) return failed("JPEG is truncated (no EOI marker at its end)");
  return h;
}

ImageHeader png_header(std::span<const std::uint8_t> b) {
  static constexpr std::array<std::uint8_t, 8> signature{0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  static constexpr std::array<std::uint8_t, 12> iend{0, 0, 0, 0, 'I', 'E', 'N', 'D', 0xAE, 0x42, 0x60, 0x82};
  if (b.size() < 8 + 25 + 12 || !std::equal(signature.begin(), signature.end(), b.begin())) return failed("not a PNG (no signature)");
  if (be32(b, 8) != 13 || b[12] != 'I' || b[13] != 'H' || b[14] != 'D' || b[15] != 'R') return failed("PNG does not start with IHDR");
  const auto crc = static_cast<std::uint32_t>(crc32(0L, b.data() + 12, 17));
  if (crc != be32(b, 29)) return failed("PNG IHDR fails its CRC");
  ImageHeader h;
  h.width_px = be32(b, 16);
  h.height_px = be32(b, 20);
  if (h.width_px == 0 || h.height_px == 0) return failed("PNG IHDR gives a zero size");
  if (!std::equal(iend.begin(), iend.end(), b.end() - 12)) return failed("PNG is truncated (no IEND chunk at its end)");
  return h;
}

} // namespace

ImageHeader read_image_header(std::span<const std::uint8_t> bytes, ImageFormat format) {
  return format == ImageFormat::jpeg ? jpeg_header(bytes) : png_header(bytes);
}

} // namespace ave::base::core
