#include "ave/app/scene/live_source.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <mutex>

namespace ave::app::scene {

PosedFrame to_posed_frame(const ingest::publish::PublishedFrame& f) {
  if (const auto problem = ingest::publish::frame_problem(f))
    throw base::core::InputError(fmt::format("published frame {} of device '{}'", f.frame_id, f.device), *problem);
  PosedFrame out;
  out.frame_id = f.frame_id;
  out.time_ns = f.utc_ns.value_or(f.host_ns);
  out.image_path = f.image_path;
  out.intrinsics.width_px = f.width_px;
  out.intrinsics.height_px = f.height_px;
  out.intrinsics.fx_px = f.fx_px;
  out.intrinsics.fy_px = f.fy_px;
  out.intrinsics.cx_px = f.cx_px;
  out.intrinsics.cy_px = f.cy_px;
  out.intrinsics.k1 = f.k1;
  out.intrinsics.k2 = f.k2;
  out.pose.p_W_m = Eigen::Vector3d(f.p_W_m[0], f.p_W_m[1], f.p_W_m[2]);
  // frame_problem allows |q| within 1e-6 of 1; the renderer wants it exact.
  out.pose.q_W_C = Eigen::Quaterniond(f.q_W_C[0], f.q_W_C[1], f.q_W_C[2], f.q_W_C[3]).normalized();
  const std::string& s = f.pose_source;
  out.pose_kind = s == "manual"           ? PoseKind::manual
                  : s == "exif"           ? PoseKind::exif
                  : s == "synthetic"      ? PoseKind::synthetic
                  : s == "reconstruction" ? PoseKind::reconstruction
                                          : PoseKind::ekf;
  out.covariance = f.covariance;
  out.pose_partial = f.pose_partial;
  out.label = f.device + " " + std::filesystem::path(f.image_path).filename().string();
  return out;
}

bool same_world(const ingest::publish::WorldInfo& stream, const world::model::WorldAnchor& viewer) {
  return std::abs(stream.anchor_lat_deg - viewer.lat_deg) < 1e-9 && std::abs(stream.anchor_lon_deg - viewer.lon_deg) < 1e-9 &&
         stream.utm_zone == viewer.utm_zone && stream.northern == viewer.northern_hemisphere;
}

// What the subscriber's thread and the viewer's thread share; the subscriber holds it by
// shared_ptr so it outlives neither.
struct LiveFrameSource::Shared {
  explicit Shared(const std::string& description, std::size_t capacity) : queue(description, capacity) {}
  QueueFrameSource queue;
  mutable std::mutex mutex;  // the members below
  LiveSourceCounters counters;
  std::optional<ingest::publish::Hello> hello;
  bool world_ok = true;
};

LiveFrameSource::LiveFrameSource(LiveSourceOptions options) {
  ingest::publish::SubscriberOptions so;
  so.endpoint = ingest::publish::parse_endpoint(options.endpoint);
  const std::string name = so.endpoint.to_string();
  shared_ = std::make_shared<Shared>("live " + name, options.capacity);
  so.token = options.token;
  so.devices = options.devices;
  so.stats = false;
  const std::optional<world::model::WorldAnchor> world = options.world;
  so.on_hello = [s = shared_, world, name](const ingest::publish::Hello& h) {
    std::lock_guard lock(s->mutex);
    s->hello = h;
    s->world_ok = true;
    if (world && h.world && !same_world(*h.world, *world)) {
      s->world_ok = false;
      spdlog::error("live {}: the stream's world '{}' (anchor {:.7f}, {:.7f}, zone {}) is not the viewer's "
                    "(anchor {:.7f}, {:.7f}, zone {}): its frames are not shown",
                    name, h.world->name, h.world->anchor_lat_deg, h.world->anchor_lon_deg, h.world->utm_zone,
                    world->lat_deg, world->lon_deg, world->utm_zone);
    }
  };
  so.on_frame = [s = shared_, name](const ingest::publish::PublishedFrame& f) {
    {
      std::lock_guard lock(s->mutex);
      ++s->counters.received;
      if (!s->world_ok) {
        ++s->counters.other_world;
        return;
      }
    }
    try {
      s->queue.push(to_posed_frame(f));
      std::lock_guard lock(s->mutex);
      ++s->counters.accepted;
    } catch (const base::core::InputError& e) {
      std::lock_guard lock(s->mutex);
      const std::uint64_t n = ++s->counters.invalid;
      if (n == 1 || n % 1000 == 0) spdlog::warn("live {}: {}: {} ({} refused so far)", name, e.input(), e.what(), n);
    }
  };
  subscriber_ = std::make_unique<ingest::publish::Subscriber>(std::move(so));
}

LiveFrameSource::~LiveFrameSource() {
  if (subscriber_) subscriber_->stop();
}

std::vector<PosedFrame> LiveFrameSource::poll() { return shared_->queue.poll(); }

std::string LiveFrameSource::describe() const { return shared_->queue.describe(); }

LiveSourceCounters LiveFrameSource::counters() const {
  std::lock_guard lock(shared_->mutex);
  LiveSourceCounters c = shared_->counters;
  c.queue_dropped = shared_->queue.dropped();
  return c;
}

ingest::publish::LinkState LiveFrameSource::state() const { return subscriber_->state(); }
ingest::publish::ClientCounters LiveFrameSource::link_counters() const { return subscriber_->counters(); }

std::optional<ingest::publish::Hello> LiveFrameSource::hello() const {
  std::lock_guard lock(shared_->mutex);
  return shared_->hello;
}

ChainedFrameSource::ChainedFrameSource(std::vector<std::unique_ptr<FrameSource>> sources) : sources_(std::move(sources)) {
  sources_.erase(std::remove(sources_.begin(), sources_.end(), nullptr), sources_.end());
}

std::vector<PosedFrame> ChainedFrameSource::poll() {
  std::vector<PosedFrame> out;
  for (const auto& s : sources_) {
    std::vector<PosedFrame> part = s->poll();
    out.insert(out.end(), std::make_move_iterator(part.begin()), std::make_move_iterator(part.end()));
  }
  std::stable_sort(out.begin(), out.end(), [](const PosedFrame& a, const PosedFrame& b) { return a.time_ns < b.time_ns; });
  return out;
}

std::string ChainedFrameSource::describe() const {
  std::string d;
  for (const auto& s : sources_) d += (d.empty() ? "" : " + ") + s->describe();
  return d;
}

} // namespace ave::app::scene
