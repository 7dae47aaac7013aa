// V4l2Camera against the scripted driver: negotiation, streaming, timestamps, drops, bad buffers.
#include "ave/base/core/error.hpp"
#include "devices/rig/v4l2_camera.hpp"
#include "fake_v4l2.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <cmath>
#include <mutex>
#include <thread>

namespace ave::devices {
namespace {

using test::FakeDriverState;
using test::fake_frame;

std::vector<std::uint8_t> test_jpeg(int w, int h, int shade) {
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(shade, 255 - shade, 128));
  std::vector<std::uint8_t> out;
  cv::imencode(".jpg", img, out);
  return out;
}

// A smooth colour pattern (so 4:2:2 subsampling loses little) as BGR, and as YUYV.
cv::Mat test_pattern(int w, int h) {
  cv::Mat bgr(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<std::uint8_t>(40 + 160 * x / w),
                                          static_cast<std::uint8_t>(200 - 150 * y / h),
                                          static_cast<std::uint8_t>(60 + 100 * (x + y) / (w + h)));
    }
  }
  return bgr;
}

// BT.601 limited range ("video" levels), what V4L2 YUYV cameras send by default.
std::vector<std::uint8_t> to_yuyv(const cv::Mat& bgr) {
  auto clamp8 = [](double v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L)); };
  std::vector<std::uint8_t> out;
  out.reserve(static_cast<std::size_t>(bgr.total()) * 2);
  for (int y = 0; y < bgr.rows; ++y) {
    for (int x = 0; x < bgr.cols; x += 2) {
      double Y[2], U = 0, V = 0;
      for (int k = 0; k < 2; ++k) {
        const auto p = bgr.at<cv::Vec3b>(y, x + k);
        const double b = p[0], g = p[1], r = p[2];
        Y[k] = 16 + (65.738 * r + 129.057 * g + 25.064 * b) / 256;
        U += 0.5 * (128 + (-37.945 * r - 74.494 * g + 112.439 * b) / 256);
        V += 0.5 * (128 + (112.439 * r - 94.154 * g - 18.285 * b) / 256);
      }
      out.push_back(clamp8(Y[0]));
      out.push_back(clamp8(U));
      out.push_back(clamp8(Y[1]));
      out.push_back(clamp8(V));
    }
  }
  return out;
}

struct Collector {
  std::mutex m;
  std::vector<base::core::DeviceMessage> messages;
  rig::MessageSink sink() {
    return [this](base::core::DeviceMessage&& msg) {
      std::lock_guard lock(m);
      messages.push_back(std::move(msg));
    };
  }
  std::vector<base::core::CameraFrame> frames() {
    std::lock_guard lock(m);
    std::vector<base::core::CameraFrame> out;
    for (const auto& msg : messages) {
      if (const auto* f = std::get_if<base::core::CameraFrame>(&msg.payload)) out.push_back(*f);
    }
    return out;
  }
};

rig::V4l2CameraConfig config(int w = 1280, int h = 720, double fps = 30) {
  rig::V4l2CameraConfig c;
  c.path = "/dev/video-fake";
  c.width_px = w;
  c.height_px = h;
  c.fps = fps;
  return c;
}

std::shared_ptr<FakeDriverState> driver() { return std::make_shared<FakeDriverState>(); }

rig::V4l2Camera make(const std::shared_ptr<FakeDriverState>& d, rig::V4l2CameraConfig c = config()) {
  return rig::V4l2Camera(std::move(c), std::make_unique<test::FakeV4l2>(d));
}

TEST(V4l2Negotiation, PrefersMjpegAtTheRequestedSizeAndRate) {
  auto d = driver();
  rig::V4l2Camera cam(config(1280, 720, 15), std::make_unique<test::FakeV4l2>(d));
  EXPECT_EQ(cam.negotiated().fourcc, rig::fourcc_mjpeg);
  EXPECT_EQ(cam.negotiated().width_px, 1280);
  EXPECT_EQ(cam.negotiated().height_px, 720);
  EXPECT_DOUBLE_EQ(cam.negotiated().fps, 15.0);
  EXPECT_TRUE(cam.negotiated().fps_settable);
  EXPECT_EQ(cam.negotiated().buffer_count, 4);
  EXPECT_EQ(cam.device_id(), "Fake Camera @ usb-0000:00:14.0-3");
  EXPECT_EQ(d->opened_path, "/dev/video-fake");
  EXPECT_EQ(d->maps, 4);
}

TEST(V4l2Negotiation, DriverOffersOnlyYuyv) {
  auto d = driver();
  d->formats = {rig::fourcc_yuyv};
  rig::V4l2Camera cam(config(), std::make_unique<test::FakeV4l2>(d));
  EXPECT_EQ(cam.negotiated().fourcc, rig::fourcc_yuyv);
  EXPECT_EQ(cam.negotiated().bytes_per_line, 1280u * 2);
}

TEST(V4l2Negotiation, DriverOffersADifferentSize) {
  auto d = driver();
  rig::V4l2Camera cam(config(800, 500, 30), std::make_unique<test::FakeV4l2>(d));
  EXPECT_EQ(cam.negotiated().width_px, 640);  // the driver's nearest; taken, and logged
  EXPECT_EQ(cam.negotiated().height_px, 480);
}

TEST(V4l2Negotiation, DriverRefusesOrAdjustsTheFrameRate) {
  {
    auto d = driver();
    d->timeperframe = false;  // no V4L2_CAP_TIMEPERFRAME
    rig::V4l2Camera cam(config(1280, 720, 60), std::make_unique<test::FakeV4l2>(d));
    EXPECT_FALSE(cam.negotiated().fps_settable);
    EXPECT_DOUBLE_EQ(cam.negotiated().fps, 30.0);
  }
  {
    auto d = driver();
    d->refuse_parm = true;  // S_PARM fails
    rig::V4l2Camera cam(config(1280, 720, 60), std::make_unique<test::FakeV4l2>(d));
    EXPECT_DOUBLE_EQ(cam.negotiated().fps, 30.0);
  }
  {
    auto d = driver();
    rig::V4l2Camera cam(config(1280, 720, 20), std::make_unique<test::FakeV4l2>(d));
    EXPECT_DOUBLE_EQ(cam.negotiated().fps, 15.0);  // nearest the driver has
  }
}

TEST(V4l2Negotiation, ErrorsNameTheDevice) {
  auto expect_input_error = [](const std::shared_ptr<FakeDriverState>& d, rig::V4l2CameraConfig c, const char* text) {
    try {
      rig::V4l2Camera cam(std::move(c), std::make_unique<test::FakeV4l2>(d));
      ADD_FAILURE() << "no error; expected " << text;
    } catch (const base::core::InputError& e) {
      EXPECT_EQ(e.input(), "/dev/video-fake");
      EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
    }
  };
  auto d = driver();
  d->formats = {rig::make_fourcc('G', 'R', 'E', 'Y')};
  expect_input_error(d, config(), "offers GREY");
  d = driver();
  d->formats = {rig::fourcc_yuyv};
  auto c = config();
  c.format = rig::V4l2FormatPreference::mjpeg;
  expect_input_error(d, c, "not MJPEG");
  d = driver();
  d->open_error = ENOENT;
  expect_input_error(d, config(), "cannot open");
  d = driver();
  d->querycap_error = ENOTTY;
  expect_input_error(d, config(), "not a V4L2 device");
  d = driver();
  d->caps = V4L2_CAP_META_CAPTURE | V4L2_CAP_STREAMING;
  expect_input_error(d, config(), "no video capture");
  d = driver();
  d->caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_READWRITE;
  expect_input_error(d, config(), "streaming");

  auto bad = config();
  bad.buffer_count = 1;
  EXPECT_THROW(make(driver(), bad), std::invalid_argument);
  bad = config(0, 720);
  EXPECT_THROW(make(driver(), bad), std::invalid_argument);
}

TEST(V4l2Streaming, DeliversMjpegFramesWithMonotonicTimestamps) {
  auto d = driver();
  std::vector<std::vector<std::uint8_t>> jpegs;
  for (int i = 0; i < 6; ++i) {
    jpegs.push_back(test_jpeg(64, 48, 20 * i));
    d->frames.push_back(fake_frame(jpegs.back(), static_cast<std::uint32_t>(i), 5'000'000'000 + i * 33'333'000));
  }
  auto cam = make(d);
  Collector out;
  EXPECT_EQ(cam.run(std::stop_token{}, out.sink()), rig::V4l2StopReason::device_gone);  // the script ends with ENODEV
  ASSERT_FALSE(out.messages.empty());
  const auto* hello = std::get_if<base::core::DeviceHello>(&out.messages.front().payload);
  ASSERT_NE(hello, nullptr);
  EXPECT_EQ(hello->kind, "camera");
  EXPECT_EQ(hello->model, "Fake Camera");
  EXPECT_EQ(hello->serial, "usb-0000:00:14.0-3");
  const auto frames = out.frames();
  ASSERT_EQ(frames.size(), 6u);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(out.messages[i + 1].device, cam.device_id());
    EXPECT_EQ(frames[i].timing.frame_id, i);
    const std::int64_t t = 5'000'000'000 + static_cast<std::int64_t>(i) * 33'333'000;
    EXPECT_EQ(frames[i].timing.exposure_start.host_ns, t);
    EXPECT_EQ(frames[i].timing.exposure_start.device_ns, t);
    EXPECT_EQ(frames[i].encoding, "jpeg");
    EXPECT_EQ(frames[i].data, jpegs[i]);  // MJPEG passes through untouched
    EXPECT_EQ(frames[i].width_px, 1280);
  }
  const auto st = cam.stats();
  EXPECT_EQ(st.frames_delivered, 6u);
  EXPECT_EQ(st.frames_dropped, 0u);
  EXPECT_EQ(st.timestamps_replaced, 0u);
}

TEST(V4l2Streaming, YuyvIsEncodedToJpegThatDecodesBackToThePixels) {
  auto d = driver();
  d->formats = {rig::fourcc_yuyv};
  d->sizes = {{320, 240}};
  const cv::Mat pattern = test_pattern(320, 240);
  const auto yuyv = to_yuyv(pattern);
  d->frames.push_back(fake_frame(yuyv, 7, 1'000'000'000));
  auto c = config(320, 240);
  c.encoder = rig::make_jpeg_encoder(95);
  auto cam = make(d, c);
  Collector out;
  cam.run(std::stop_token{}, out.sink());
  const auto frames = out.frames();
  ASSERT_EQ(frames.size(), 1u);
  const cv::Mat decoded = cv::imdecode(frames[0].data, cv::IMREAD_COLOR);
  ASSERT_EQ(decoded.cols, 320);
  ASSERT_EQ(decoded.rows, 240);
  cv::Mat reference;
  cv::cvtColor(cv::Mat(240, 320, CV_8UC2, const_cast<std::uint8_t*>(yuyv.data())), reference, cv::COLOR_YUV2BGR_YUYV);
  const cv::Scalar vs_reference = cv::mean(cv::abs(decoded - reference) + cv::abs(reference - decoded));
  const cv::Scalar vs_pattern = cv::mean(cv::abs(decoded - pattern) + cv::abs(pattern - decoded));
  std::cout << "mean |JPEG - cvtColor(YUYV)| per channel: " << vs_reference[0] << " " << vs_reference[1] << " "
            << vs_reference[2] << "; vs the original BGR: " << vs_pattern[0] << " " << vs_pattern[1] << " "
            << vs_pattern[2] << "\n";
  for (int ch = 0; ch < 3; ++ch) {
    EXPECT_LT(vs_reference[ch], 2.0) << "channel " << ch;  // JPEG q95 of the converted image
    EXPECT_LT(vs_pattern[ch], 4.0) << "channel " << ch;    // plus 4:2:2 and YUV rounding
  }
}

TEST(V4l2Streaming, CountsDropsAndSkipsBadBuffers) {
  auto d = driver();
  const auto good = test_jpeg(32, 32, 100);
  auto truncated = good;
  truncated.resize(truncated.size() / 2);  // no EOI
  d->frames = {
      fake_frame(good, 0, 1'000'000'000),
      fake_frame(good, 3, 1'100'000'000),                                     // 2 dropped
      fake_frame(truncated, 4, 1'133'000'000),                                // truncated MJPEG
      fake_frame(good, 5, 1'166'000'000, V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC, 0u),  // bytesused 0
      fake_frame(good, 6, 1'200'000'000, V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC, std::nullopt, 99u),  // bad index
      fake_frame(good, 7, 1'233'000'000, V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_ERROR),
      fake_frame(std::vector<std::uint8_t>{}, 8, 0, 0, std::nullopt, std::nullopt, EIO),                // transient DQBUF error
      fake_frame(good, 9, 1'300'000'000),
  };
  auto cam = make(d);
  Collector out;
  EXPECT_EQ(cam.run(std::stop_token{}, out.sink()), rig::V4l2StopReason::device_gone);
  const auto frames = out.frames();
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].timing.frame_id, 0u);
  EXPECT_EQ(frames[1].timing.frame_id, 3u);
  EXPECT_EQ(frames[2].timing.frame_id, 9u);
  const auto st = cam.stats();
  // Sequence gaps: 1..2; 6 (its buffer came back under a bad index, so 7 follows 5); 8 (DQBUF failed).
  EXPECT_EQ(st.frames_dropped, 4u);
  EXPECT_EQ(st.frames_truncated, 2u);
  EXPECT_EQ(st.bad_buffer_index, 1u);
  EXPECT_EQ(st.frames_errored, 2u);
  EXPECT_EQ(st.frames_delivered, 3u);
}

TEST(V4l2Streaming, NonMonotonicTimestampsBecomeTheDequeueTime) {
  auto d = driver();
  const auto good = test_jpeg(32, 32, 50);
  d->frames = {fake_frame(good, 0, 123, V4L2_BUF_FLAG_TIMESTAMP_COPY),
               fake_frame(good, 1, 0, V4L2_BUF_FLAG_TIMESTAMP_UNKNOWN)};
  auto cam = make(d);
  Collector out;
  const std::int64_t before = rig::host_monotonic_ns();
  cam.run(std::stop_token{}, out.sink());
  const std::int64_t after = rig::host_monotonic_ns();
  const auto frames = out.frames();
  ASSERT_EQ(frames.size(), 2u);
  for (const auto& f : frames) {
    EXPECT_GE(f.timing.exposure_start.host_ns, before);
    EXPECT_LE(f.timing.exposure_start.host_ns, after);
    EXPECT_EQ(f.timing.exposure_start.device_ns, f.timing.exposure_start.host_ns);
  }
  EXPECT_EQ(cam.stats().timestamps_replaced, 2u);
}

TEST(V4l2Streaming, DeviceGoneMidStreamEndsTheLoop) {
  auto d = driver();
  const auto good = test_jpeg(32, 32, 50);
  d->frames = {fake_frame(good, 0, 1'000'000), fake_frame(std::vector<std::uint8_t>{}, 1, 0, 0, std::nullopt, std::nullopt, ENODEV),
               fake_frame(good, 2, 3'000'000)};
  auto cam = make(d);
  Collector out;
  EXPECT_EQ(cam.run(std::stop_token{}, out.sink()), rig::V4l2StopReason::device_gone);
  EXPECT_EQ(out.frames().size(), 1u);
  EXPECT_EQ(d->stream_offs, 0);  // nothing to stream off on a vanished device
}

TEST(V4l2Streaming, StartStopOnItsOwnThreadAndTimeoutLimit) {
  auto d = driver();
  d->frames = {fake_frame(test_jpeg(32, 32, 10), 0, 1'000'000)};
  d->end_error = ETIMEDOUT;  // then silence
  auto c = config();
  c.poll_timeout_ms = 5;
  auto cam = make(d, c);
  Collector out;
  cam.start(out.sink());
  EXPECT_THROW(cam.start(out.sink()), std::logic_error);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  // The frame, then at least one timed-out wait (a slow machine may take a while for either).
  while ((out.frames().empty() || cam.stats().poll_timeouts == 0) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  cam.stop();
  EXPECT_EQ(cam.stop_reason(), rig::V4l2StopReason::stopped);
  EXPECT_EQ(out.frames().size(), 1u);
  EXPECT_GT(cam.stats().poll_timeouts, 0u);
  EXPECT_EQ(d->stream_offs, 1);

  auto d2 = driver();
  d2->end_error = ETIMEDOUT;
  c.max_consecutive_timeouts = 3;
  auto cam2 = make(d2, c);
  EXPECT_EQ(cam2.run(std::stop_token{}, out.sink()), rig::V4l2StopReason::too_many_timeouts);
  EXPECT_EQ(cam2.stats().poll_timeouts, 3u);
}

TEST(V4l2Streaming, ShortYuyvBufferIsCountedNotEncoded) {
  auto d = driver();
  d->formats = {rig::fourcc_yuyv};
  d->sizes = {{64, 48}};
  const auto yuyv = to_yuyv(test_pattern(64, 48));
  d->frames = {fake_frame(std::vector<std::uint8_t>(yuyv.begin(), yuyv.begin() + 1000), 0, 1'000),
               fake_frame(yuyv, 1, 2'000)};
  auto cam = make(d, config(64, 48));
  Collector out;
  cam.run(std::stop_token{}, out.sink());
  EXPECT_EQ(out.frames().size(), 1u);
  EXPECT_EQ(cam.stats().frames_truncated, 1u);
}

TEST(V4l2Streaming, EncoderFailureIsCountedAndSkipped) {
  auto d = driver();
  d->formats = {rig::fourcc_yuyv};
  d->sizes = {{64, 48}};
  d->frames = {fake_frame(to_yuyv(test_pattern(64, 48)), 0, 1'000)};
  auto c = config(64, 48);
  c.encoder = [](const rig::RawImage&) -> std::vector<std::uint8_t> { throw std::runtime_error("encoder broke"); };
  auto cam = make(d, c);
  Collector out;
  cam.run(std::stop_token{}, out.sink());
  EXPECT_TRUE(out.frames().empty());
  EXPECT_EQ(cam.stats().encode_failures, 1u);
}

} // namespace
} // namespace ave::devices
