#pragma once
// What every capture-rig backend (V4L2, libcamera, gpsd) shares: where messages go, how raw
// images become JPEG, and the host clock.
#include "ave/base/core/device_messages.hpp"

#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

namespace ave::devices::rig {

// Receives every message a backend produces, called from the backend's own thread (one thread per
// backend instance, so calls from one backend never overlap). It must not block for long: the
// backend's buffers are requeued before the call, but a slow sink drops frames at the driver.
using MessageSink = std::function<void(base::core::DeviceMessage&&)>;

// An uncompressed image as a camera delivers it.
enum class RawPixelFormat { yuyv, nv12 };

struct RawImage {
  RawPixelFormat format = RawPixelFormat::yuyv;
  int width_px = 0;
  int height_px = 0;
  std::size_t stride_bytes = 0;          // bytes per row of the (first) plane
  std::span<const std::uint8_t> data;    // YUYV: stride*height; NV12: stride*height*3/2
};

// Turns a raw image into an encoded one (JPEG), called from the backend's own thread. Returns
// the encoded bytes; throws std::exception on failure (the backend counts and skips the frame).
using FrameEncoder = std::function<std::vector<std::uint8_t>(const RawImage&)>;

// The bytes a raw image of this format and geometry needs, or 0 when the geometry is invalid
// (width/height <= 0 or above max_frame_dimension_px, stride shorter than a row, or the result
// above max_frame_bytes * 4).
std::size_t raw_image_bytes(RawPixelFormat format, int width_px, int height_px, std::size_t stride_bytes);

// The default encoder: OpenCV cvtColor (YUYV or NV12 -> BGR) and imencode(".jpg").
// `quality` 1..100. Throws ave::base::core::InputError("raw image", ...) when the image's data is shorter
// than its geometry needs, std::runtime_error when OpenCV fails.
std::vector<std::uint8_t> encode_raw_to_jpeg(const RawImage& image, int quality = 90);
FrameEncoder make_jpeg_encoder(int quality = 90);

// True when `data` looks like one complete JPEG: starts with SOI (FF D8) and ends with EOI
// (FF D9), allowing zero padding after EOI (some UVC drivers pad to the buffer size).
bool jpeg_is_complete(std::span<const std::uint8_t> data);

// Host CLOCK_MONOTONIC in ns.
std::int64_t host_monotonic_ns();

// A device id cut to max_device_id_bytes (on a UTF-8 boundary).
std::string bounded_device_id(std::string id);

} // namespace ave::devices::rig
