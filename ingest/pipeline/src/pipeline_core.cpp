#include "ingest/pipeline/pipeline_core.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/image_header.hpp"
#include "ave/base/geo/geoid.hpp"
#include "ave/base/geo/magnetic_model.hpp"
#include "ave/base/geo/world_frame.hpp"

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <stdexcept>
#include <variant>

namespace ave::ingest::pipeline {

struct PipelineCore::Device {
  std::string id;
  std::int64_t store_id = 0;
  std::string group;
  DeviceSettings settings;
  std::string platform = "android";
};

struct PipelineCore::Group {
  std::string name;
  std::unique_ptr<fusion::navigation::PoseEstimator> estimator;
  std::int64_t last_host_ns = 0;  // of its last message (which group is idlest)
};

struct PipelineCore::PendingFrame {
  PosedFrameEvent event;  // everything but the pose
};

namespace {

bool finite(const Eigen::Vector3d& v) { return v.allFinite(); }

// "" when the frame's bytes are a whole image of its encoding and of the size it claims.
std::string image_problem(const base::core::CameraFrame& f) {
  if (f.encoding != "jpeg" && f.encoding != "png") return "encoding '" + f.encoding.substr(0, 16) + "' is not jpeg or png";
  const auto h = base::core::read_image_header(f.data, f.encoding == "png" ? base::core::ImageFormat::png : base::core::ImageFormat::jpeg);
  if (!h) return h.problem;
  if (static_cast<int>(h.width_px) != f.width_px || static_cast<int>(h.height_px) != f.height_px)
    return fmt::format("the image is {}x{}", h.width_px, h.height_px);
  return "";
}

// Times a frame row is made of: within [0, max_device_time_ns], so that sums cannot overflow.
bool frame_times_ok(const base::core::FrameTiming& t) {
  const auto in_range = [](std::int64_t ns) { return ns >= 0 && ns <= base::core::max_device_time_ns; };
  return in_range(t.exposure_start.device_ns) && in_range(t.exposure_start.host_ns) && t.exposure_ns >= 0 &&
         t.exposure_ns <= 60'000'000'000LL;
}

// Decimal year of a UTC time (for the World Magnetic Model): 365.25-day years from 2000.0 are
// within minutes of the calendar, far below the model's time resolution.
double decimal_year(std::int64_t utc_ns) {
  constexpr double ns_2000 = 946'684'800e9;
  return 2000.0 + (static_cast<double>(utc_ns) - ns_2000) / (365.25 * 86400e9);
}

} // namespace

PipelineCore::PipelineCore(PipelineOptions options, ingest::store::Store& store, std::shared_ptr<const base::geo::Egm96Geoid> geoid)
    : options_(std::move(options)), store_(store), geoid_(std::move(geoid)) {
  if (options_.world.id <= 0) throw std::invalid_argument("pipeline: the world record has no store id");
  if (!geoid_) throw std::invalid_argument("pipeline: no geoid");
  ingest::store::Transaction tx(store_);
  ingest::store::SessionRecord s;
  s.kind = options_.session_kind;
  s.label = options_.session_label;
  s.started_utc_ns = options_.clock_anchor.utc_ns;
  s.meta = {{"clock_anchor", {{"utc_ns", options_.clock_anchor.utc_ns}, {"host_ns", options_.clock_anchor.host_ns}}},
            {"world_id", options_.world.id}};
  if (!options_.recording_path.empty()) s.meta["recording"] = options_.recording_path;
  session_id_ = store_.add_session(s);
  tx.commit();
}

PipelineCore::~PipelineCore() = default;

void PipelineCore::add_subscriber(PosedFrameSubscriber* subscriber) {
  if (subscriber) subscribers_.push_back(subscriber);
}

const fusion::navigation::PoseEstimator* PipelineCore::estimator(std::string_view group) const {
  const auto it = groups_.find(group);
  return it == groups_.end() ? nullptr : it->second->estimator.get();
}

PipelineCore::Device& PipelineCore::device_for(const base::core::DeviceMessage& message) {
  if (auto it = devices_.find(message.device); it != devices_.end()) return *it->second;
  auto d = std::make_unique<Device>();
  d->id = message.device;
  if (const auto it = options_.devices.find(message.device); it != options_.devices.end()) d->settings = it->second;
  d->group = d->settings.fusion_group.empty() ? d->id : d->settings.fusion_group;
  ingest::store::DeviceRecord rec;
  rec.kind = d->settings.kind;
  rec.serial = d->id;
  if (const auto* hello = std::get_if<base::core::DeviceHello>(&message.payload)) {
    rec.make = hello->make;
    rec.model = hello->model;
    d->platform = hello->platform;
    if (hello->kind == "rig") rec.kind = ingest::store::DeviceKind::rig;
    else if (hello->kind == "imu") rec.kind = ingest::store::DeviceKind::imu;
    else if (hello->kind == "camera") rec.kind = ingest::store::DeviceKind::camera;
    else if (hello->kind == "gnss") rec.kind = ingest::store::DeviceKind::other;
    else rec.kind = ingest::store::DeviceKind::phone;
    rec.config = {{"platform", hello->platform}};
    try {
      const auto cfg = nlohmann::json::parse(hello->config_json);
      if (cfg.is_object()) rec.config["device_config"] = cfg;
    } catch (const nlohmann::json::exception&) {
      spdlog::warn("device {}: HELLO carries configuration that is not JSON; ignored", d->id);
    }
  }
  d->store_id = store_.upsert_device(rec);
  spdlog::info("device {}: registered (store device {}, fusion group {})", d->id, d->store_id, d->group);
  auto& ref = *d;
  devices_.emplace(d->id, std::move(d));
  return ref;
}

void PipelineCore::evict_idlest_group(const std::string& keep) {
  auto idlest = groups_.end();
  for (auto it = groups_.begin(); it != groups_.end(); ++it)
    if (it->first != keep && (idlest == groups_.end() || it->second->last_host_ns < idlest->second->last_host_ns)) idlest = it;
  if (idlest == groups_.end()) return;
  spdlog::warn("fusion group {}: forgotten ({} pose estimators at once, the limit); its device starts afresh if it returns",
               idlest->first, groups_.size());
  std::vector<PosedFrameEvent> scratch;
  collect_poses(idlest->second->estimator->finish(), published_ ? *published_ : scratch);
  for (auto it = devices_.begin(); it != devices_.end();) {
    if (it->second->group == idlest->first) it = devices_.erase(it);
    else ++it;
  }
  groups_.erase(idlest);
}

PipelineCore::Group& PipelineCore::group_for(Device& device) {
  if (auto it = groups_.find(device.group); it != groups_.end()) return *it->second;
  if (groups_.size() >= std::max<std::size_t>(options_.max_groups, 1)) evict_idlest_group(device.group);
  auto g = std::make_unique<Group>();
  g->name = device.group;
  fusion::navigation::PoseEstimatorOptions po = options_.estimator;
  po.offline = false;
  // The group's IMU: the configured member that drives it, else the device that opened the group.
  po.imu_device = device.id;
  const DeviceSettings* camera_settings = &device.settings;
  for (const auto& [id, s] : options_.devices) {
    const std::string group = s.fusion_group.empty() ? id : s.fusion_group;
    if (group != device.group) continue;
    if (s.drives_imu && s.kind != ingest::store::DeviceKind::camera) po.imu_device = id;
    if (s.kind == ingest::store::DeviceKind::camera || s.extrinsics) camera_settings = &s;
  }
  if (camera_settings->extrinsics) {
    po.extrinsics = *camera_settings->extrinsics;
  } else {
    po.extrinsics = device.platform == "ios"
                        ? fusion::navigation::CameraExtrinsics::ios(fusion::navigation::CameraFacing::back, fusion::navigation::IosDeviceOrientation::portrait)
                        : fusion::navigation::CameraExtrinsics::android(fusion::navigation::CameraFacing::back, fusion::navigation::ScreenRotation::rotation_0);
  }
  po.clock = camera_settings->clock;
  const auto& w = options_.world;
  const base::geo::WorldFrame frame(base::geo::Geodetic{w.anchor_lat_deg, w.anchor_lon_deg}, base::geo::UtmZone{w.utm_zone, w.northern});
  g->estimator = std::make_unique<fusion::navigation::PoseEstimator>(po, frame, geoid_);
  const double h_ellipsoid_m = geoid_->ellipsoid_from_msl_m(w.anchor_h_msl_m, w.anchor_lat_deg, w.anchor_lon_deg);
  double year = decimal_year(options_.clock_anchor.utc_ns);
  const auto wmm = base::geo::MagneticModel::wmm2025();
  if (year < wmm.start_year() || year > wmm.end_year()) {
    spdlog::warn("fusion group {}: session date {:.2f} is outside WMM2025's validity; using {:.1f}", g->name, year,
                 wmm.epoch_year());
    year = wmm.epoch_year();
  }
  const auto field = wmm.field(w.anchor_lat_deg, w.anchor_lon_deg, h_ellipsoid_m, year);
  g->estimator->set_magnetic_reference({field.total_uT, field.inclination_rad, field.declination_rad});
  spdlog::info("fusion group {}: pose estimator with IMU device {}", g->name, po.imu_device);
  auto& ref = *g;
  groups_.emplace(g->name, std::move(g));
  return ref;
}

void PipelineCore::store_frame(Device& device, const base::core::CameraFrame& frame) {
  auto& dc = counters_.devices[device.id];
  const bool dims_ok = frame.width_px > 0 && frame.height_px > 0 && frame.width_px <= base::core::max_frame_dimension_px &&
                       frame.height_px <= base::core::max_frame_dimension_px;
  std::string problem;
  if (frame.data.empty() || frame.data.size() > base::core::max_frame_bytes || !dims_ok) problem = "size or dimensions out of range";
  else if (!frame_times_ok(frame.timing)) problem = "exposure times out of range";
  else problem = image_problem(frame);
  if (!problem.empty()) {
    ++dc.frames_rejected;
    spdlog::warn("device {}: frame {} rejected ({} bytes, {}x{}, encoding '{}'): {}", device.id, frame.timing.frame_id,
                 frame.data.size(), frame.width_px, frame.height_px, frame.encoding.substr(0, 16), problem);
    return;
  }
  std::array<double, 4> k{frame.fx_px, frame.fy_px, frame.cx_px, frame.cy_px};
  const bool have_k = k[0] > 0 && k[1] > 0 && std::isfinite(k[0]) && std::isfinite(k[1]) && std::isfinite(k[2]) && std::isfinite(k[3]);
  if (!have_k && device.settings.intrinsics_fx_fy_cx_cy_px) k = *device.settings.intrinsics_fx_fy_cx_cy_px;
  const bool intrinsics_known = k[0] > 0 && k[1] > 0;

  const std::string ext = frame.encoding == "png" ? "png" : "jpg";
  const auto put = store_.put_image(frame.data, ext);
  const std::int64_t host_ns = frame.timing.exposure_start.host_ns;
  ingest::store::FrameRecord f;
  f.session_id = session_id_;
  f.device_id = device.store_id;
  f.source = options_.session_kind == ingest::store::SessionKind::replay ? ingest::store::FrameSource::replay : ingest::store::FrameSource::camera;
  if (host_ns > 0) f.host_ns = host_ns;
  if (frame.timing.exposure_start.device_ns != 0) f.device_ns = frame.timing.mid_exposure_device_ns();
  const std::int64_t mid_host_ns = host_ns + frame.timing.exposure_ns / 2;
  f.utc_ns = options_.clock_anchor.utc_of(mid_host_ns);
  f.image_sha256 = put.sha256;
  f.image_ext = put.ext;
  f.image_bytes = put.bytes;
  f.source_path = fmt::format("{}/frame{}", device.id, frame.timing.frame_id);
  f.width_px = frame.width_px;
  f.height_px = frame.height_px;
  if (intrinsics_known) f.intrinsics = ingest::store::FrameIntrinsics{k[0], k[1], k[2], k[3], have_k ? "device" : "configuration"};
  f.meta = {{"device_frame_number", frame.timing.frame_id}, {"exposure_ns", frame.timing.exposure_ns}};
  f.created_utc_ns = options_.clock_anchor.utc_of(host_ns);
  const auto inserted = store_.add_frame(f);
  if (!inserted.inserted) {
    // The store holds one frame per image: identical bytes are the same picture.
    spdlog::debug("device {}: frame {} is byte-identical to stored frame {}; not stored again", device.id,
                  frame.timing.frame_id, inserted.frame_id);
    return;
  }
  ++dc.frames_stored;
  ++counters_.frames_stored;

  PendingFrame pending;
  auto& e = pending.event;
  e.frame_id = inserted.frame_id;
  e.session_id = session_id_;
  e.world_id = options_.world.id;
  e.device = device.id;
  e.host_ns = host_ns;
  e.device_ns = f.device_ns.value_or(0);
  e.utc_ns = *f.utc_ns;
  e.image_path = store_.image_path(put.sha256, put.ext);
  e.image_sha256 = put.sha256;
  e.encoding = frame.encoding;
  e.width_px = frame.width_px;
  e.height_px = frame.height_px;
  e.fx_px = k[0];
  e.fy_px = k[1];
  e.cx_px = k[2];
  e.cy_px = k[3];
  if (!intrinsics_known) return;  // a pose without intrinsics cannot be projected: stored, not posed
  pending_frames_.emplace(inserted.frame_id, std::move(pending));
  batch_frames_.push_back(inserted.frame_id);
  // Bound what waits for a pose: the estimator drops frames it cannot pose (too old, queue full).
  while (pending_frames_.size() > 4 * options_.estimator.max_pending_frames + 16) pending_frames_.erase(pending_frames_.begin());

  base::core::FrameTiming timing = frame.timing;
  timing.frame_id = static_cast<std::uint64_t>(inserted.frame_id);
  group_for(device).estimator->add_frame(device.id, timing);
}

void PipelineCore::collect_poses(const std::vector<fusion::navigation::FramePose>& poses, std::vector<PosedFrameEvent>& published) {
  for (const fusion::navigation::FramePose& pose : poses) {
    const auto it = pending_frames_.find(static_cast<std::int64_t>(pose.frame_id));
    if (it == pending_frames_.end()) continue;
    PosedFrameEvent e = std::move(it->second.event);
    pending_frames_.erase(it);
    const Eigen::Quaterniond q(pose.T_W_C.linear());
    const Eigen::Vector3d p = pose.T_W_C.translation();
    ingest::store::PoseRecord r;
    r.world_id = options_.world.id;
    r.frame_id = e.frame_id;
    r.session_id = session_id_;
    r.source = ingest::store::PoseSource::ekf;
    if (e.host_ns > 0) r.host_ns = e.host_ns;
    r.utc_ns = e.utc_ns;
    r.p_W_m = {p.x(), p.y(), p.z()};
    r.q_W_C = {q.w(), q.x(), q.y(), q.z()};
    std::array<double, 36> cov{};
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j) cov[static_cast<std::size_t>(i * 6 + j)] = pose.covariance(i, j);
    r.covariance = cov;
    r.created_utc_ns = options_.clock_anchor.utc_of(last_host_ns_.value_or(e.host_ns));
    e.pose_id = store_.add_pose(r);
    e.p_W_m = r.p_W_m;
    e.q_W_C = r.q_W_C;
    e.covariance = cov;
    ++counters_.poses_stored;
    ++counters_.devices[e.device].poses;
    published.push_back(std::move(e));
  }
}

void PipelineCore::handle(const base::core::DeviceMessage& message, std::vector<PosedFrameEvent>& published) {
  ++counters_.messages;
  if (message.device.empty() || message.device.size() > base::core::max_device_id_bytes) {
    spdlog::warn("pipeline: a message with an invalid device id ({} bytes) was recorded and skipped", message.device.size());
    return;
  }
  Device& device = device_for(message);
  // `device` stays valid below: evicting a group for a new one never evicts the device's own.
  const std::string& device_id = device.id;
  auto& dc = counters_.devices[device_id];
  ++dc.messages;
  const std::int64_t host_ns = base::core::host_time_ns(message.payload);
  if (host_ns > 0 && (!last_host_ns_ || host_ns > *last_host_ns_)) last_host_ns_ = host_ns;
  // The group's estimator is made when something is given to it, not for a HELLO or rejected data.
  const std::string& group_name = device.group;
  const auto estimator = [&]() -> fusion::navigation::PoseEstimator& { return *group_for(device).estimator; };
  std::visit(
      [&](const auto& p) {
        using T = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<T, base::core::DeviceHello>) {
          ++dc.hellos;
        } else if constexpr (std::is_same_v<T, base::core::GyroSample>) {
          ++dc.gyro;
          if (!finite(p.omega_B_rad_s)) { ++dc.samples_rejected; return; }
          estimator().add_gyro(device_id, p);
        } else if constexpr (std::is_same_v<T, base::core::AccelSample>) {
          ++dc.accel;
          if (!finite(p.f_B_m_s2)) { ++dc.samples_rejected; return; }
          estimator().add_accel(device_id, p);
        } else if constexpr (std::is_same_v<T, base::core::MagSample>) {
          ++dc.mag;
          if (!finite(p.m_B_uT)) { ++dc.samples_rejected; return; }
          estimator().add_mag(device_id, p);
        } else if constexpr (std::is_same_v<T, base::core::GnssFix>) {
          ++dc.gnss;
          if (!std::isfinite(p.lat_deg) || !std::isfinite(p.lon_deg) || !std::isfinite(p.h_ellipsoid_m) ||
              std::abs(p.lat_deg) > 90 || std::abs(p.lon_deg) > 180 || !(p.horizontal_accuracy_m > 0) ||
              !(p.vertical_accuracy_m > 0)) {
            ++dc.samples_rejected;
            return;
          }
          estimator().add_gnss(device_id, p);
        } else {
          ++dc.frames;
          store_frame(device, p);
        }
      },
      message.payload);
  if (const auto it = groups_.find(group_name); it != groups_.end()) {
    it->second->last_host_ns = std::max(it->second->last_host_ns, host_ns);
    collect_poses(it->second->estimator->take_poses(), published);
  }
}

void PipelineCore::handle_or_reject(const base::core::DeviceMessage& message, std::vector<PosedFrameEvent>& published) {
  try {
    handle(message, published);
  } catch (const base::core::OutputError&) {
    throw;  // the store cannot be written at all: the whole batch fails
  } catch (const std::exception& e) {
    // A failed statement undoes only itself; the transaction goes on unless SQLite ended it.
    if (!store_.in_transaction()) throw base::core::OutputError(store_.database_path().string(), e.what());
    ++counters_.messages_rejected;
    const bool valid_id = !message.device.empty() && message.device.size() <= base::core::max_device_id_bytes;
    const std::uint64_t n = valid_id ? ++counters_.devices[message.device].messages_rejected : counters_.messages_rejected;
    if (n <= 3 || n % 1000 == 0)
      spdlog::warn("device {}: message rejected ({} so far): {}", valid_id ? message.device.substr(0, 64) : "?", n, e.what());
  }
}

void PipelineCore::process_batch(std::span<const base::core::DeviceMessage> batch) {
  if (finished_) throw std::logic_error("pipeline: process after finish()");
  if (recorder_) {
    for (const auto& m : batch) recorder_->record(m);
  }
  std::vector<PosedFrameEvent> published;
  const PipelineCounters before = counters_;
  batch_frames_.clear();
  published_ = &published;
  try {
    ingest::store::Transaction tx(store_);
    for (const auto& m : batch) handle_or_reject(m, published);
    tx.commit();
    published_ = nullptr;
  } catch (...) {
    published_ = nullptr;
    // Rolled back: the counters and the frames waiting for a pose must not name rows that are not there.
    counters_ = before;
    for (const std::int64_t id : batch_frames_) pending_frames_.erase(id);
    throw;
  }
  ++counters_.batches;
  for (const auto& e : published)
    for (auto* s : subscribers_) s->on_posed_frame(e);
}

void PipelineCore::finish() {
  if (finished_) return;
  finished_ = true;
  std::vector<PosedFrameEvent> published;
  {
    ingest::store::Transaction tx(store_);
    for (auto& [name, g] : groups_) {
      collect_poses(g->estimator->finish(), published);
    }
    store_.end_session(session_id_, options_.clock_anchor.utc_of(last_host_ns_.value_or(options_.clock_anchor.host_ns)));
    tx.commit();
  }
  if (recorder_) recorder_->flush();
  for (const auto& e : published)
    for (auto* s : subscribers_) s->on_posed_frame(e);
}

} // namespace ave::ingest::pipeline
