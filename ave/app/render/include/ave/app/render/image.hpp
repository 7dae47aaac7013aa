#pragma once
// 8-bit RGBA images in memory and on disk (OpenCV image codecs).
#include <cstdint>
#include <filesystem>
#include <vector>

namespace ave::app::render {

// Row-major, top row first, 4 bytes per pixel (R, G, B, A).
struct Rgba8Image {
  int width_px = 0, height_px = 0;
  std::vector<std::uint8_t> rgba;

  Rgba8Image() = default;
  Rgba8Image(int width, int height);  // all zero (transparent black)
  bool empty() const { return width_px == 0 || height_px == 0; }
  std::uint8_t* pixel(int x, int y) { return rgba.data() + (static_cast<std::size_t>(y) * width_px + x) * 4; }
  const std::uint8_t* pixel(int x, int y) const {
    return rgba.data() + (static_cast<std::size_t>(y) * width_px + x) * 4;
  }
};

// Reads JPEG, PNG, TIFF, ... with the EXIF orientation applied (so intrinsics from ave_photo fit).
// Throws ave::base::core::InputError naming `path` when it is missing or cannot be decoded.
Rgba8Image read_image(const std::filesystem::path& path);

// Writes a PNG atomically (temporary file, fsync, rename). Throws ave::base::core::OutputError naming `path`.
void write_png(const std::filesystem::path& path, const Rgba8Image& image);

// Area-averaged downsampling so the longer side is at most max_side_px (a copy when it already is).
Rgba8Image downsample_to(const Rgba8Image& image, int max_side_px);

} // namespace ave::app::render
