// RGBA8 images through OpenCV's codecs. OpenCV decodes to BGR(A); AVE's images are RGBA, top row
// first, so every read and write converts. IMREAD_COLOR applies the EXIF orientation (OpenCV
// does so unless IMREAD_IGNORE_ORIENTATION is given), which is what ave_photo's intrinsics assume.
#include "ave/app/render/image.hpp"

#include "ave/base/core/atomic_file.hpp"
#include "ave/base/core/error.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string_view>
#include <system_error>

namespace ave::app::render {

Rgba8Image::Rgba8Image(int width, int height)
    : width_px(std::max(width, 0)), height_px(std::max(height, 0)),
      rgba(static_cast<std::size_t>(std::max(width, 0)) * static_cast<std::size_t>(std::max(height, 0)) * 4, 0) {}

namespace {

cv::Mat as_mat(const Rgba8Image& image) {
  // OpenCV wants a non-const pointer; the Mat is only read from.
  return cv::Mat(image.height_px, image.width_px, CV_8UC4, const_cast<std::uint8_t*>(image.rgba.data()));
}

Rgba8Image from_mat_rgba(const cv::Mat& rgba) {
  Rgba8Image out(rgba.cols, rgba.rows);
  for (int y = 0; y < rgba.rows; ++y)
    std::memcpy(out.pixel(0, y), rgba.ptr<std::uint8_t>(y), static_cast<std::size_t>(rgba.cols) * 4);
  return out;
}

} // namespace

Rgba8Image read_image(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw base::core::InputError(path.string(), "no such image file");
  cv::Mat bgr;
  try {
    bgr = cv::imread(path.string(), cv::IMREAD_COLOR);
  } catch (const cv::Exception& e) {
    throw base::core::InputError(path.string(), std::string("cannot decode image: ") + e.what());
  }
  if (bgr.empty()) throw base::core::InputError(path.string(), "cannot decode image (unknown format or corrupt file)");
  cv::Mat rgba;
  cv::cvtColor(bgr, rgba, cv::COLOR_BGR2RGBA);
  return from_mat_rgba(rgba);
}

void write_png(const std::filesystem::path& path, const Rgba8Image& image) {
  if (image.empty() || image.rgba.size() != static_cast<std::size_t>(image.width_px) * image.height_px * 4)
    throw base::core::OutputError(path.string(), "cannot write an empty or inconsistent image");
  cv::Mat bgra;
  cv::cvtColor(as_mat(image), bgra, cv::COLOR_RGBA2BGRA);
  std::vector<unsigned char> bytes;
  try {
    if (!cv::imencode(".png", bgra, bytes)) throw base::core::OutputError(path.string(), "PNG encoding failed");
  } catch (const cv::Exception& e) {
    throw base::core::OutputError(path.string(), std::string("PNG encoding failed: ") + e.what());
  }
  base::core::write_file_atomically(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

Rgba8Image downsample_to(const Rgba8Image& image, int max_side_px) {
  const int longer = std::max(image.width_px, image.height_px);
  if (image.empty() || max_side_px <= 0 || longer <= max_side_px) return image;
  const double scale = static_cast<double>(max_side_px) / longer;
  const int w = std::max(1, static_cast<int>(std::lround(image.width_px * scale)));
  const int h = std::max(1, static_cast<int>(std::lround(image.height_px * scale)));
  cv::Mat out;
  cv::resize(as_mat(image), out, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  return from_mat_rgba(out);
}

} // namespace ave::app::render
