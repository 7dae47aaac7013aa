#include "fake_v4l2.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <thread>

namespace ave::test {

int FakeV4l2::open(const std::string& path) {
  s_->opened_path = path;
  return s_->open_error;
}

int FakeV4l2::query_capability(v4l2_capability& cap) {
  if (s_->querycap_error != 0) return s_->querycap_error;
  cap = {};
  std::strncpy(reinterpret_cast<char*>(cap.driver), "fakecam", sizeof cap.driver);
  std::strncpy(reinterpret_cast<char*>(cap.card), "Fake Camera", sizeof cap.card);
  std::strncpy(reinterpret_cast<char*>(cap.bus_info), "usb-0000:00:14.0-3", sizeof cap.bus_info);
  cap.capabilities = s_->caps | V4L2_CAP_DEVICE_CAPS;
  cap.device_caps = s_->caps;
  return 0;
}

int FakeV4l2::enum_format(v4l2_fmtdesc& desc) {
  if (desc.index >= s_->formats.size()) return EINVAL;
  desc.pixelformat = s_->formats[desc.index];
  return 0;
}

int FakeV4l2::try_format(v4l2_format& fmt) {
  auto& pix = fmt.fmt.pix;
  if (std::find(s_->formats.begin(), s_->formats.end(), pix.pixelformat) == s_->formats.end()) {
    pix.pixelformat = s_->formats.front();
  }
  auto best = s_->sizes.front();
  for (const auto& sz : s_->sizes) {
    const auto d = [&](std::pair<int, int> a) {
      return std::abs(a.first - static_cast<int>(pix.width)) + std::abs(a.second - static_cast<int>(pix.height));
    };
    if (d(sz) < d(best)) best = sz;
  }
  pix.width = static_cast<std::uint32_t>(best.first);
  pix.height = static_cast<std::uint32_t>(best.second);
  const bool yuyv = pix.pixelformat == devices::rig::fourcc_yuyv;
  pix.bytesperline = yuyv ? pix.width * 2 : 0;
  pix.sizeimage = pix.width * pix.height * 2;
  return 0;
}

int FakeV4l2::set_format(v4l2_format& fmt) {
  try_format(fmt);
  s_->current = fmt.fmt.pix;
  return 0;
}

int FakeV4l2::get_parm(v4l2_streamparm& parm) {
  parm.parm.capture.capability = s_->timeperframe ? V4L2_CAP_TIMEPERFRAME : 0;
  parm.parm.capture.timeperframe.numerator = 1000;
  parm.parm.capture.timeperframe.denominator = static_cast<std::uint32_t>(std::lround(s_->current_rate * 1000));
  return 0;
}

int FakeV4l2::set_parm(v4l2_streamparm& parm) {
  if (s_->refuse_parm || !s_->timeperframe) return EINVAL;
  const auto& tpf = parm.parm.capture.timeperframe;
  const double want = static_cast<double>(tpf.denominator) / tpf.numerator;
  double best = s_->rates.front();
  for (const double r : s_->rates) {
    if (std::abs(r - want) < std::abs(best - want)) best = r;
  }
  s_->current_rate = best;
  return get_parm(parm);
}

int FakeV4l2::request_buffers(v4l2_requestbuffers& req) {
  s_->buffers.assign(req.count, std::vector<std::uint8_t>(s_->current.sizeimage));
  s_->queued.clear();
  return 0;
}

int FakeV4l2::query_buffer(v4l2_buffer& buf) {
  if (buf.index >= s_->buffers.size()) return EINVAL;
  buf.length = static_cast<std::uint32_t>(s_->buffers[buf.index].size());
  buf.m.offset = buf.index * 4096;
  return 0;
}

int FakeV4l2::queue_buffer(v4l2_buffer& buf) {
  if (buf.index >= s_->buffers.size()) return EINVAL;
  s_->queued.insert(buf.index);
  return 0;
}

int FakeV4l2::dequeue_buffer(v4l2_buffer& buf) {
  if (!s_->streaming) return EINVAL;
  if (s_->next_frame >= s_->frames.size() || s_->queued.empty()) return EAGAIN;
  const FakeFrame& f = s_->frames[s_->next_frame++];
  if (f.dq_error != 0) return f.dq_error;
  const std::uint32_t index = *s_->queued.begin();
  s_->queued.erase(s_->queued.begin());
  auto& mem = s_->buffers[index];
  std::fill(mem.begin(), mem.end(), std::uint8_t{0});
  std::copy_n(f.data.begin(), std::min(f.data.size(), mem.size()), mem.begin());
  buf.index = f.index.value_or(index);
  buf.bytesused = f.bytesused.value_or(static_cast<std::uint32_t>(std::min(f.data.size(), mem.size())));
  buf.flags = f.flags;
  buf.sequence = f.sequence;
  buf.timestamp.tv_sec = f.timestamp_ns / 1'000'000'000;
  buf.timestamp.tv_usec = (f.timestamp_ns % 1'000'000'000) / 1000;
  return 0;
}

int FakeV4l2::stream_on(std::uint32_t) {
  s_->streaming = true;
  return 0;
}

int FakeV4l2::stream_off(std::uint32_t) {
  s_->streaming = false;
  ++s_->stream_offs;
  return 0;
}

int FakeV4l2::map(std::size_t length, std::int64_t offset, void** addr) {
  const auto index = static_cast<std::size_t>(offset / 4096);
  if (index >= s_->buffers.size() || length != s_->buffers[index].size()) return EINVAL;
  *addr = s_->buffers[index].data();
  ++s_->maps;
  return 0;
}

void FakeV4l2::unmap(void*, std::size_t) { ++s_->unmaps; }

int FakeV4l2::poll(int timeout_ms) {
  if (s_->next_frame < s_->frames.size()) return 0;
  if (s_->end_error == ETIMEDOUT) std::this_thread::sleep_for(std::chrono::milliseconds(std::min(timeout_ms, 5)));
  return s_->end_error;
}

} // namespace ave::test
