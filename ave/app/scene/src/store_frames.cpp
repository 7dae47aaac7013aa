#include "ave/app/scene/store_frames.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/geo/magnetic_model.hpp"
#include "ave/base/geo/world_frame.hpp"
#include "ingest/store/store.hpp"
#include "ingest/store/world_records.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <set>

namespace ave::app::scene {
namespace {

constexpr double deg = std::numbers::pi / 180.0;

base::geo::WorldFrame frame_of(const world::model::WorldModel& world) {
  return base::geo::WorldFrame(base::geo::Geodetic{world.anchor.lat_deg, world.anchor.lon_deg},
                         base::geo::UtmZone{world.anchor.utm_zone, world.anchor.northern_hemisphere});
}

int pose_rank(ingest::store::PoseSource s) {
  switch (s) {
    case ingest::store::PoseSource::manual: return 3;
    case ingest::store::PoseSource::ekf: return 2;
    case ingest::store::PoseSource::exif: return 1;
  }
  return 0;
}

PoseKind kind_of(ingest::store::PoseSource s) {
  switch (s) {
    case ingest::store::PoseSource::manual: return PoseKind::manual;
    case ingest::store::PoseSource::ekf: return PoseKind::ekf;
    case ingest::store::PoseSource::exif: return PoseKind::exif;
  }
  return PoseKind::exif;
}

double decimal_year(std::int64_t utc_ns) {
  // Good to a day, which is all the secular variation needs.
  return 1970.0 + static_cast<double>(utc_ns) / 1e9 / (365.2425 * 86400.0);
}

// The camera pose an EXIF geo pose implies: position from GPS, heading from the compass (magnetic
// headings turned to true north with WMM2025), tilt from the EXIF attitude when recorded.
std::optional<std::pair<world::camera::CameraPose, bool>> pose_from_geo(const ingest::store::GeoPoseRecord& g, const base::geo::WorldFrame& frame,
                                                                std::optional<std::int64_t> utc_ns) {
  const base::geo::Geodetic where{g.lat_deg, g.lon_deg};
  Eigen::Vector2d xy;
  try {
    xy = frame.to_local_m(where);
  } catch (const std::invalid_argument&) {
    return std::nullopt;  // outside the world's projection: not a pose in this world
  }
  bool partial = !g.pitch_deg || !g.roll_deg || !g.heading_deg || !g.h_msl_m;
  world::camera::PeopleAngles angles;
  if (g.heading_deg) {
    angles.yaw_deg = *g.heading_deg;
    if (!g.heading_true_north.value_or(false)) {
      const auto model = base::geo::MagneticModel::wmm2025();
      const double year = std::clamp(utc_ns ? decimal_year(*utc_ns) : model.epoch_year(), model.start_year(), model.end_year());
      angles.yaw_deg += model.field(g.lat_deg, g.lon_deg, g.h_ellipsoid_m.value_or(g.h_msl_m.value_or(0.0)), year).declination_rad / deg;
      partial = true;  // declination of a date outside the model, or an uncalibrated compass
    }
  }
  angles.pitch_deg = g.pitch_deg.value_or(0.0);
  angles.roll_deg = g.roll_deg.value_or(0.0);
  world::camera::CameraPose pose;
  pose.q_W_C = world::camera::rotation_from_people_angles(angles, frame.grid_convergence_rad(where));
  pose.p_W_m = Eigen::Vector3d(xy.x(), xy.y(), g.h_msl_m.value_or(0.0));
  return std::make_pair(pose, partial);
}

} // namespace

std::optional<PosedFrame> load_posed_frame(const ingest::store::Store& store, const world::model::WorldModel& world, std::int64_t frame_id) {
  const auto frame = store.frame(frame_id);
  if (!frame) throw base::core::InputError(store.database_path().string(), fmt::format("there is no frame {}", frame_id));
  if (!frame->intrinsics || !frame->width_px || !frame->height_px || *frame->width_px <= 0 || *frame->height_px <= 0)
    return std::nullopt;

  PosedFrame out;
  out.frame_id = frame->id;
  out.time_ns = frame->utc_ns.value_or(frame->host_ns.value_or(frame->local_ns.value_or(0)));
  if (frame->image_sha256) out.image_path = store.image_path(*frame->image_sha256, frame->image_ext);
  out.intrinsics.width_px = *frame->width_px;
  out.intrinsics.height_px = *frame->height_px;
  out.intrinsics.fx_px = frame->intrinsics->fx_px;
  out.intrinsics.fy_px = frame->intrinsics->fy_px;
  out.intrinsics.cx_px = frame->intrinsics->cx_px;
  out.intrinsics.cy_px = frame->intrinsics->cy_px;
  if (frame->meta.contains("distortion")) {
    const auto& d = frame->meta["distortion"];
    if (d.is_object()) {
      out.intrinsics.k1 = d.value("k1", 0.0);
      out.intrinsics.k2 = d.value("k2", 0.0);
    }
  }
  out.label = frame->source_path.empty() ? fmt::format("frame {}", frame->id)
                                         : std::filesystem::path(frame->source_path).filename().string();

  const auto ids = ingest::store::world_record_ids(store, world.anchor);
  const std::set<std::int64_t> worlds(ids.begin(), ids.end());
  std::optional<ingest::store::PoseRecord> best;
  for (const auto& p : store.poses_of_frame(frame_id)) {
    if (!worlds.contains(p.world_id)) continue;
    if (!best || pose_rank(p.source) > pose_rank(best->source) ||
        (pose_rank(p.source) == pose_rank(best->source) && p.id > best->id))
      best = p;
  }
  if (best) {
    out.pose.q_W_C = Eigen::Quaterniond(best->q_W_C[0], best->q_W_C[1], best->q_W_C[2], best->q_W_C[3]).normalized();
    out.pose.p_W_m = Eigen::Vector3d(best->p_W_m[0], best->p_W_m[1], best->p_W_m[2]);
    out.pose_kind = kind_of(best->source);
    out.covariance = best->covariance;
    out.pose_partial = false;
    if (best->intrinsics) {
      out.intrinsics.fx_px = best->intrinsics->fx_px;
      out.intrinsics.fy_px = best->intrinsics->fy_px;
      out.intrinsics.cx_px = best->intrinsics->cx_px;
      out.intrinsics.cy_px = best->intrinsics->cy_px;
    }
    return out;
  }
  const auto frame_W = frame_of(world);
  for (const auto& g : store.geo_poses_of_frame(frame_id)) {
    const auto derived = pose_from_geo(g, frame_W, frame->utc_ns);
    if (!derived) continue;
    out.pose = derived->first;
    out.pose_partial = derived->second;
    out.pose_kind = PoseKind::exif;
    return out;
  }
  return std::nullopt;
}

std::int64_t save_manual_pose(ingest::store::Store& store, std::int64_t world_id, std::int64_t frame_id, const world::camera::CameraPose& pose,
                              const std::optional<world::camera::CameraIntrinsics>& intrinsics) {
  const auto frame = store.frame(frame_id);
  if (!frame) throw base::core::InputError(store.database_path().string(), fmt::format("there is no frame {}", frame_id));
  if (intrinsics) {
    if (intrinsics->width_px != frame->width_px.value_or(0) || intrinsics->height_px != frame->height_px.value_or(0))
      throw std::invalid_argument(fmt::format("manual pose of frame {}: intrinsics for {}x{}, the frame is {}x{}", frame_id,
                                              intrinsics->width_px, intrinsics->height_px, frame->width_px.value_or(0),
                                              frame->height_px.value_or(0)));
    if (!(intrinsics->fx_px > 0 && intrinsics->fy_px > 0))
      throw std::invalid_argument(fmt::format("manual pose of frame {}: focal lengths must be positive", frame_id));
  }
  ingest::store::PoseRecord record;
  record.world_id = world_id;
  record.frame_id = frame_id;
  record.session_id = frame->session_id;
  record.source = ingest::store::PoseSource::manual;
  record.utc_ns = frame->utc_ns;
  record.host_ns = frame->host_ns;
  const Eigen::Quaterniond q = pose.q_W_C.normalized();
  record.q_W_C = {q.w(), q.x(), q.y(), q.z()};
  record.p_W_m = {pose.p_W_m.x(), pose.p_W_m.y(), pose.p_W_m.z()};
  if (intrinsics)
    record.intrinsics = ingest::store::FrameIntrinsics{intrinsics->fx_px, intrinsics->fy_px, intrinsics->cx_px, intrinsics->cy_px, "pose"};
  ingest::store::Transaction tx(store);
  const auto id = store.add_pose(record);
  tx.commit();
  spdlog::info("{}: saved manual pose {} of frame {}", store.database_path().string(), id, frame_id);
  return id;
}

struct StoreFrameSource::Impl {
  ingest::store::Store store;
  world::model::WorldModel world;  // the anchor is what matters; meshes are not kept
  std::int64_t last_frame_id = 0;
  std::int64_t last_pose_id = 0;
  std::size_t without_pose = 0;
  std::set<std::int64_t> delivered;
};

StoreFrameSource::StoreFrameSource(const std::filesystem::path& database, const world::model::WorldModel& world) {
  ingest::store::OpenOptions options;
  options.mode = ingest::store::OpenMode::read_only;
  world::model::WorldModel anchor_only;
  anchor_only.anchor = world.anchor;
  impl_ = std::make_unique<Impl>(Impl{ingest::store::Store::open(database, options), std::move(anchor_only), 0, 0, 0, {}});
}

StoreFrameSource::~StoreFrameSource() = default;

std::vector<PosedFrame> StoreFrameSource::poll() {
  std::set<std::int64_t> to_load;
  for (const auto& f : impl_->store.frames_after(impl_->last_frame_id)) {
    to_load.insert(f.id);
    impl_->last_frame_id = std::max(impl_->last_frame_id, f.id);
  }
  for (const auto& p : impl_->store.poses_after(impl_->last_pose_id)) {
    if (p.frame_id && *p.frame_id <= impl_->last_frame_id) to_load.insert(*p.frame_id);
    impl_->last_pose_id = std::max(impl_->last_pose_id, p.id);
  }
  std::vector<PosedFrame> out;
  for (const auto id : to_load) {
    auto posed = load_posed_frame(impl_->store, impl_->world, id);
    if (!posed) {
      if (!impl_->delivered.contains(id)) ++impl_->without_pose;
      continue;
    }
    impl_->delivered.insert(id);
    out.push_back(std::move(*posed));
  }
  std::stable_sort(out.begin(), out.end(), [](const PosedFrame& a, const PosedFrame& b) {
    return a.time_ns != b.time_ns ? a.time_ns < b.time_ns : a.frame_id < b.frame_id;
  });
  return out;
}

std::string StoreFrameSource::describe() const {
  return fmt::format("store {} (world anchor {:.6f}, {:.6f})", impl_->store.database_path().string(), impl_->world.anchor.lat_deg,
                     impl_->world.anchor.lon_deg);
}

std::size_t StoreFrameSource::frames_without_pose() const { return impl_->without_pose; }

} // namespace ave::app::scene
