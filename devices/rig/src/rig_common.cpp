#include "devices/rig/rig_common.hpp"

#include "ave/base/core/error.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fmt/format.h>

#include <ctime>
#include <stdexcept>

namespace ave::devices::rig {

std::size_t raw_image_bytes(RawPixelFormat format, int width_px, int height_px, std::size_t stride_bytes) {
  if (width_px <= 0 || height_px <= 0 || width_px > base::core::max_frame_dimension_px || height_px > base::core::max_frame_dimension_px) {
    return 0;
  }
  const auto w = static_cast<std::size_t>(width_px);
  const auto h = static_cast<std::size_t>(height_px);
  std::size_t bytes = 0;
  switch (format) {
    case RawPixelFormat::yuyv:
      if (width_px % 2 != 0 || stride_bytes < w * 2) return 0;
      bytes = stride_bytes * h;
      break;
    case RawPixelFormat::nv12:
      if (width_px % 2 != 0 || height_px % 2 != 0 || stride_bytes < w) return 0;
      bytes = stride_bytes * h * 3 / 2;
      break;
  }
  return bytes > base::core::max_frame_bytes * 4 ? 0 : bytes;
}

std::vector<std::uint8_t> encode_raw_to_jpeg(const RawImage& image, int quality) {
  if (quality < 1 || quality > 100) throw std::invalid_argument(fmt::format("JPEG quality {} is outside 1..100", quality));
  const std::size_t need = raw_image_bytes(image.format, image.width_px, image.height_px, image.stride_bytes);
  if (need == 0) {
    throw base::core::InputError("raw image", fmt::format("invalid geometry {}x{} stride {}", image.width_px, image.height_px,
                                              image.stride_bytes));
  }
  if (image.data.size() < need) {
    throw base::core::InputError("raw image", fmt::format("{} bytes for a {}x{} image that needs {}", image.data.size(),
                                              image.width_px, image.height_px, need));
  }
  // OpenCV only reads through these headers (cvtColor's source); the const_cast never writes.
  void* src = const_cast<std::uint8_t*>(image.data.data());
  cv::Mat bgr;
  if (image.format == RawPixelFormat::yuyv) {
    const cv::Mat yuyv(image.height_px, image.width_px, CV_8UC2, src, image.stride_bytes);
    cv::cvtColor(yuyv, bgr, cv::COLOR_YUV2BGR_YUYV);
  } else {
    const cv::Mat nv12(image.height_px * 3 / 2, image.width_px, CV_8UC1, src, image.stride_bytes);
    cv::cvtColor(nv12, bgr, cv::COLOR_YUV2BGR_NV12);
  }
  std::vector<std::uint8_t> out;
  if (!cv::imencode(".jpg", bgr, out, {cv::IMWRITE_JPEG_QUALITY, quality}) || out.empty()) {
    throw std::runtime_error("OpenCV could not encode the frame as JPEG");
  }
  return out;
}

FrameEncoder make_jpeg_encoder(int quality) {
  if (quality < 1 || quality > 100) throw std::invalid_argument(fmt::format("JPEG quality {} is outside 1..100", quality));
  return [quality](const RawImage& image) { return encode_raw_to_jpeg(image, quality); };
}

bool jpeg_is_complete(std::span<const std::uint8_t> data) {
  if (data.size() < 4 || data[0] != 0xFF || data[1] != 0xD8) return false;
  std::size_t end = data.size();
  while (end > 2 && data[end - 1] == 0x00) --end;  // zero padding after EOI
  return end >= 4 && data[end - 2] == 0xFF && data[end - 1] == 0xD9;
}

std::int64_t host_monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::string bounded_device_id(std::string id) {
  if (id.size() <= base::core::max_device_id_bytes) return id;
  std::size_t cut = base::core::max_device_id_bytes;
  // Step back over UTF-8 continuation bytes so the id stays valid text.
  while (cut > 0 && (static_cast<unsigned char>(id[cut]) & 0xC0) == 0x80) --cut;
  id.resize(cut);
  return id;
}

} // namespace ave::devices::rig
