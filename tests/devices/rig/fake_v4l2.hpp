#pragma once
// A scripted V4L2 driver behind the V4l2Io boundary: it negotiates like a real driver (snaps to
// its own sizes and rates, falls back to its first format) and delivers the frames a test gives.
#include "devices/rig/v4l2_io.hpp"

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace ave::test {

struct FakeFrame {
  std::vector<std::uint8_t> data;
  std::uint32_t sequence = 0;
  std::int64_t timestamp_ns = 0;
  std::uint32_t flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
  std::optional<std::uint32_t> bytesused;  // default: data.size()
  std::optional<std::uint32_t> index;      // a driver bug: report this index instead
  int dq_error = 0;                        // DQBUF fails with this instead (frame consumed)
};

inline FakeFrame fake_frame(std::vector<std::uint8_t> data, std::uint32_t sequence, std::int64_t timestamp_ns,
                            std::uint32_t flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC,
                            std::optional<std::uint32_t> bytesused = std::nullopt,
                            std::optional<std::uint32_t> index = std::nullopt, int dq_error = 0) {
  FakeFrame f;
  f.data = std::move(data);
  f.sequence = sequence;
  f.timestamp_ns = timestamp_ns;
  f.flags = flags;
  f.bytesused = bytesused;
  f.index = index;
  f.dq_error = dq_error;
  return f;
}

struct FakeDriverState {
  // What the driver offers.
  std::vector<std::uint32_t> formats{devices::rig::fourcc_mjpeg, devices::rig::fourcc_yuyv};
  std::vector<std::pair<int, int>> sizes{{640, 480}, {1280, 720}};
  std::vector<double> rates{30.0, 15.0};
  bool timeperframe = true;   // V4L2_CAP_TIMEPERFRAME
  bool refuse_parm = false;   // S_PARM fails EINVAL
  int open_error = 0;
  int querycap_error = 0;
  std::uint32_t caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
  std::vector<FakeFrame> frames;
  int end_error = ENODEV;     // poll result once the script is spent (ETIMEDOUT: a silent camera)

  // What happened.
  std::string opened_path;
  v4l2_pix_format current{};
  double current_rate = 30.0;
  std::vector<std::vector<std::uint8_t>> buffers;
  std::set<std::uint32_t> queued;
  std::size_t next_frame = 0;
  bool streaming = false;
  int stream_offs = 0;
  int maps = 0, unmaps = 0;
};

class FakeV4l2 final : public devices::rig::V4l2Io {
public:
  explicit FakeV4l2(std::shared_ptr<FakeDriverState> state) : s_(std::move(state)) {}
  int open(const std::string& path) override;
  void close() override {}
  int query_capability(v4l2_capability& cap) override;
  int enum_format(v4l2_fmtdesc& desc) override;
  int try_format(v4l2_format& fmt) override;
  int set_format(v4l2_format& fmt) override;
  int get_parm(v4l2_streamparm& parm) override;
  int set_parm(v4l2_streamparm& parm) override;
  int request_buffers(v4l2_requestbuffers& req) override;
  int query_buffer(v4l2_buffer& buf) override;
  int queue_buffer(v4l2_buffer& buf) override;
  int dequeue_buffer(v4l2_buffer& buf) override;
  int stream_on(std::uint32_t type) override;
  int stream_off(std::uint32_t type) override;
  int map(std::size_t length, std::int64_t offset, void** addr) override;
  void unmap(void* addr, std::size_t length) override;
  int poll(int timeout_ms) override;

private:
  std::shared_ptr<FakeDriverState> s_;
};

} // namespace ave::test
