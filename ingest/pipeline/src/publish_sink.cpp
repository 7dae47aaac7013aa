#include "ingest/pipeline/publish_sink.hpp"

namespace ave::ingest::pipeline {

ingest::publish::PublishedFrame to_published(const PosedFrameEvent& e) {
  ingest::publish::PublishedFrame f;
  f.frame_id = e.frame_id;
  f.session_id = e.session_id;
  f.device = e.device;
  f.host_ns = e.host_ns;
  if (e.device_ns != 0) f.device_ns = e.device_ns;
  f.utc_ns = e.utc_ns;
  f.image_path = std::filesystem::absolute(e.image_path).lexically_normal().string();
  f.image_sha256 = e.image_sha256;
  f.width_px = e.width_px;
  f.height_px = e.height_px;
  f.encoding = e.encoding;
  f.fx_px = e.fx_px;
  f.fy_px = e.fy_px;
  f.cx_px = e.cx_px;
  f.cy_px = e.cy_px;
  f.p_W_m = e.p_W_m;
  f.q_W_C = e.q_W_C;
  f.covariance = e.covariance;
  f.pose_source = e.pose_source;
  return f;
}

void PublisherSink::publish_stats(const PipelineCounters& counters) {
  std::vector<ingest::publish::DeviceCounters> devices;
  for (const auto& [id, c] : counters.devices) {
    ingest::publish::DeviceCounters d;
    d.device = id;
    d.received = c.messages;
    d.accepted = c.messages - c.frames_rejected - c.samples_rejected;
    d.dropped = c.frames_rejected + c.samples_rejected;
    devices.push_back(d);
  }
  publisher_.publish_stats(devices);
}

} // namespace ave::ingest::pipeline
