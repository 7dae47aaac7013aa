#include "ave/app/synthetic/synthetic_session.hpp"

#include "ave/base/core/error.hpp"
#include "fusion/navigation/pose_estimator.hpp"
#include "fusion/sim/simulator.hpp"
#include "ave/base/geo/geoid.hpp"
#include "ave/base/geo/magnetic_model.hpp"
#include "ave/app/render/scene_renderer.hpp"
#include "ingest/store/store.hpp"
#include "ingest/store/world_records.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <variant>

namespace ave::app::synthetic {
namespace {

constexpr double deg = std::numbers::pi / 180.0;

void check(const SyntheticSessionOptions& o) {
  if (!(o.duration_s > 0 && o.duration_s <= 3600)) throw std::invalid_argument("synthetic session: duration_s must be in (0, 3600]");
  if (!(o.photo_interval_s > 0)) throw std::invalid_argument("synthetic session: photo_interval_s must be > 0");
  if (!(o.convergence_s >= 0 && o.convergence_s < o.duration_s))
    throw std::invalid_argument("synthetic session: convergence_s must be in [0, duration_s)");
  if (o.photo_width_px <= 0 || o.photo_height_px <= 0 || o.photo_width_px > 8192 || o.photo_height_px > 8192)
    throw std::invalid_argument("synthetic session: photo size must be in 1..8192");
  if (!(o.photo_hfov_deg > 0 && o.photo_hfov_deg <= 179)) throw std::invalid_argument("synthetic session: photo_hfov_deg must be in (0, 179]");
}

// The open ground point nearest the centre: building bounding boxes, grown by the clearance, are
// rasterised on a 1 m grid and the nearest free cell is taken. Boxes rather than footprints keep
// it simple and only err on the safe side (a courtyard is never chosen).
Eigen::Vector2d open_ground(const world::model::WorldModel& w, const Eigen::AlignedBox3d& bounds) {
  constexpr double clearance_m = 4.0;
  const Eigen::Vector2d lo = bounds.min().head<2>(), hi = bounds.max().head<2>();
  const int nx = std::clamp(static_cast<int>(std::ceil(hi.x() - lo.x())), 1, 6000);
  const int ny = std::clamp(static_cast<int>(std::ceil(hi.y() - lo.y())), 1, 6000);
  const double sx = (hi.x() - lo.x()) / nx, sy = (hi.y() - lo.y()) / ny;
  std::vector<std::uint8_t> blocked(static_cast<std::size_t>(nx) * ny, 0);
  for (const auto& b : w.buildings)
    for (const auto& v : b.volumes) {
      if (v.mesh.positions_m.empty()) continue;
      Eigen::AlignedBox2d box;
      for (const auto& p : v.mesh.positions_m) box.extend(p.head<2>());
      const int x0 = std::max(0, static_cast<int>(std::floor((box.min().x() - clearance_m - lo.x()) / sx)));
      const int x1 = std::min(nx - 1, static_cast<int>(std::ceil((box.max().x() + clearance_m - lo.x()) / sx)));
      const int y0 = std::max(0, static_cast<int>(std::floor((box.min().y() - clearance_m - lo.y()) / sy)));
      const int y1 = std::min(ny - 1, static_cast<int>(std::ceil((box.max().y() + clearance_m - lo.y()) / sy)));
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) blocked[static_cast<std::size_t>(y) * nx + x] = 1;
    }
  const Eigen::Vector2d centre = 0.5 * (lo + hi);
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector2d chosen = centre;
  // Stay a little inside the bounds so the view has the world around it.
  const int margin = std::min({10, nx / 4, ny / 4});
  for (int y = margin; y < ny - margin; ++y)
    for (int x = margin; x < nx - margin; ++x) {
      if (blocked[static_cast<std::size_t>(y) * nx + x]) continue;
      const Eigen::Vector2d p(lo.x() + (x + 0.5) * sx, lo.y() + (y + 0.5) * sy);
      const double d = (p - centre).squaredNorm();
      if (d < best) {
        best = d;
        chosen = p;
      }
    }
  if (!std::isfinite(best)) throw base::core::InputError("world", "has no open ground at least 4 m from every building to stand on");
  return chosen;
}

// Ground height under a point: the depth straight down from above the world.
double ground_z(app::render::SceneRenderer& r, const Eigen::AlignedBox3d& bounds, const Eigen::Vector2d& xy) {
  app::render::ViewCamera down;
  down.intrinsics = world::camera::CameraIntrinsics::from_hfov(4, 4, 0.5);
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d::UnitX();
  R.col(1) = -Eigen::Vector3d::UnitY();
  R.col(2) = -Eigen::Vector3d::UnitZ();
  down.pose.q_W_C = Eigen::Quaterniond(R);
  const double top = bounds.max().z() + 50.0;
  down.pose.p_W_m = Eigen::Vector3d(xy.x(), xy.y(), top);
  down.near_m = 1.0;
  down.far_m = top - bounds.min().z() + 100.0;
  const auto depth = r.render_depth_m(down);
  double d = std::numeric_limits<double>::infinity();
  for (const float v : depth) d = std::min(d, static_cast<double>(v));
  return std::isfinite(d) ? top - d : 0.0;
}

struct Arrival {
  std::int64_t host_ns;
  int stream;
  std::size_t index;
};

} // namespace

std::vector<std::uint8_t> render_synthetic_photo_jpeg(app::render::SceneRenderer& facades, const world::camera::CameraPose& pose,
                                                      const world::camera::CameraIntrinsics& intrinsics, int jpeg_quality) {
  app::render::ViewCamera cam;
  cam.intrinsics = intrinsics;
  cam.pose = pose;
  cam.near_m = 0.3;
  app::render::DrawOptions draw;
  draw.style = app::render::SurfaceStyle::procedural_facades;
  draw.projectors = false;
  draw.baked_textures = false;
  const app::render::Rgba8Image image = facades.render_image(cam, draw);
  cv::Mat rgba(image.height_px, image.width_px, CV_8UC4, const_cast<std::uint8_t*>(image.rgba.data()));
  cv::Mat bgr;
  cv::cvtColor(rgba, bgr, cv::COLOR_RGBA2BGR);
  std::vector<std::uint8_t> jpeg;
  if (!cv::imencode(".jpg", bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, std::clamp(jpeg_quality, 1, 100)}))
    throw std::runtime_error("synthetic camera: cannot encode a frame as JPEG");
  return jpeg;
}

Eigen::Vector3d synthetic_standing_point(const world::model::WorldModel& w, app::render::SceneRenderer& facades) {
  const Eigen::AlignedBox3d bounds = facades.world_bounds_W();
  const Eigen::Vector2d xy = open_ground(w, bounds);
  return Eigen::Vector3d(xy.x(), xy.y(), ground_z(facades, bounds, xy));
}

SyntheticSessionResult write_synthetic_session(ingest::store::Store& store, const world::model::WorldModel& w, app::render::SceneRenderer& facades,
                                               const SyntheticSessionOptions& o) {
  check(o);
  const Eigen::AlignedBox3d bounds = facades.world_bounds_W();
  const Eigen::Vector2d xy = o.start_xy_W_m ? *o.start_xy_W_m : open_ground(w, bounds);
  SyntheticSessionResult result;
  result.start_W_m = Eigen::Vector3d(xy.x(), xy.y(), ground_z(facades, bounds, xy));

  fusion::sim::SimOptions so;
  so.scenario = o.scenario;
  so.duration_s = o.duration_s;
  so.seed = o.seed;
  so.anchor = base::geo::Geodetic{w.anchor.lat_deg, w.anchor.lon_deg};
  so.start_W_m = result.start_W_m;
  // The phone OS's calibrated magnetometer (TYPE_MAGNETIC_FIELD), as a field app would use.
  so.mag.hard_iron_sigma_uT = 0.0;
  so.mag.soft_iron_diagonal_sigma = 0.0;
  so.mag.soft_iron_off_diagonal_sigma = 0.0;
  spdlog::info("synthetic session: simulating {} s of a {} scenario at W ({:.1f}, {:.1f}, {:.1f}) m", o.duration_s,
               o.scenario == fusion::sim::Scenario::pan ? "pan" : o.scenario == fusion::sim::Scenario::walk ? "walk" : "vehicle",
               result.start_W_m.x(), result.start_W_m.y(), result.start_W_m.z());
  const fusion::sim::SimLog log = fusion::sim::simulate(so);

  fusion::navigation::PoseEstimatorOptions po;
  po.imu_device = "phone";
  const base::geo::WorldFrame frame(so.anchor, base::geo::UtmZone{w.anchor.utm_zone, w.anchor.northern_hemisphere});
  fusion::navigation::PoseEstimator estimator(po, frame, std::make_shared<const base::geo::Egm96Geoid>(so.geoid_grid));
  const auto field = base::geo::MagneticModel::wmm2025().field(so.anchor.lat_deg, so.anchor.lon_deg,
                                                         so.start_W_m.z() + log.params.geoid_undulation_m, so.decimal_year);
  estimator.set_magnetic_reference({field.total_uT, field.inclination_rad, field.declination_rad});

  // Which frames become photos: the first frame at or after each photo time.
  std::map<std::uint64_t, std::size_t> photo_frames;  // sim frame id -> index in log.frames
  double next_photo_s = o.convergence_s;
  for (std::size_t i = 0; i < log.frames.size(); ++i) {
    const double t_s = static_cast<double>(log.frame_true_mid_ns[i]) / 1e9;
    if (t_s >= next_photo_s) {
      photo_frames.emplace(log.frames[i].frame_id, i);
      next_photo_s += o.photo_interval_s;
    }
  }

  // Every sample as the host receives it (arrival order, ties by stream), as a live run would.
  std::vector<Arrival> arrivals;
  for (std::size_t i = 0; i < log.gyro.size(); ++i) arrivals.push_back({log.gyro[i].t.host_ns, 0, i});
  for (std::size_t i = 0; i < log.accel.size(); ++i) arrivals.push_back({log.accel[i].t.host_ns, 1, i});
  for (std::size_t i = 0; i < log.mag.size(); ++i) arrivals.push_back({log.mag[i].t.host_ns, 2, i});
  for (std::size_t i = 0; i < log.gnss.size(); ++i) arrivals.push_back({log.gnss[i].t.host_ns, 3, i});
  for (std::size_t i = 0; i < log.frames.size(); ++i) arrivals.push_back({log.frames[i].exposure_start.host_ns, 4, i});
  std::stable_sort(arrivals.begin(), arrivals.end(), [](const Arrival& a, const Arrival& b) {
    return a.host_ns != b.host_ns ? a.host_ns < b.host_ns : a.stream < b.stream;
  });

  const std::int64_t world_id = ingest::store::ensure_world_record(store, w.anchor, o.world_name);
  result.world_id = world_id;
  std::int64_t device_id = 0;
  {
    ingest::store::Transaction tx(store);
    ingest::store::SessionRecord s;
    s.kind = ingest::store::SessionKind::replay;
    s.label = o.label;
    s.started_utc_ns = o.start_utc_ns;
    s.meta = {{"synthetic", true}, {"scenario", static_cast<int>(o.scenario)}, {"seed", o.seed}, {"duration_s", o.duration_s}};
    result.session_id = store.add_session(s);
    ingest::store::DeviceRecord d;
    d.kind = ingest::store::DeviceKind::phone;
    d.make = "AVE";
    d.model = "simulated phone";
    d.serial = fmt::format("sim-{}", o.seed);
    d.config = {{"platform", "android"}, {"camera", "back"}, {"screen_rotation", 0}};
    device_id = store.upsert_device(d);
    tx.commit();
  }

  const world::camera::CameraIntrinsics intrinsics =
      world::camera::CameraIntrinsics::from_hfov(o.photo_width_px, o.photo_height_px, o.photo_hfov_deg);
  const Eigen::Matrix3d R_B_C = po.extrinsics.R_B_C;
  double sum_p2 = 0, sum_r2 = 0;

  auto store_photo = [&](const fusion::navigation::FramePose& pose) {
    const auto it = photo_frames.find(pose.frame_id);
    if (it == photo_frames.end()) return;
    const std::size_t i = it->second;
    const fusion::sim::TruthSample truth = log.frame_truth(i);
    world::camera::CameraPose true_pose;
    true_pose.q_W_C = Eigen::Quaterniond(truth.q_W_B.toRotationMatrix() * R_B_C).normalized();
    true_pose.p_W_m = truth.p_W_m + truth.q_W_B * po.extrinsics.t_B_C_m;

    const std::vector<std::uint8_t> jpeg = render_synthetic_photo_jpeg(facades, true_pose, intrinsics, 93);
    const auto put = store.put_image(jpeg, "jpg");

    const Eigen::Quaterniond q_est(pose.T_W_C.linear());
    const Eigen::Vector3d p_est = pose.T_W_C.translation();
    sum_p2 += (p_est - true_pose.p_W_m).squaredNorm();
    const double angle = q_est.angularDistance(true_pose.q_W_C);
    sum_r2 += angle * angle;

    ingest::store::Transaction tx(store);
    ingest::store::FrameRecord f;
    f.session_id = result.session_id;
    f.device_id = device_id;
    f.source = ingest::store::FrameSource::synthetic;
    const auto& timing = log.frames[i];
    f.host_ns = timing.exposure_start.host_ns;
    f.device_ns = timing.mid_exposure_device_ns();
    f.utc_ns = o.start_utc_ns + log.frame_true_mid_ns[i];
    f.image_sha256 = put.sha256;
    f.image_ext = put.ext;
    f.image_bytes = put.bytes;
    f.source_path = fmt::format("synthetic/seed{}/frame{:06d}.jpg", o.seed, pose.frame_id);
    f.width_px = intrinsics.width_px;
    f.height_px = intrinsics.height_px;
    f.intrinsics = ingest::store::FrameIntrinsics{intrinsics.fx_px, intrinsics.fy_px, intrinsics.cx_px, intrinsics.cy_px, "synthetic"};
    const Eigen::Quaterniond qt = true_pose.q_W_C;
    f.meta = {{"truth", {{"p_W_m", {true_pose.p_W_m.x(), true_pose.p_W_m.y(), true_pose.p_W_m.z()}},
                         {"q_W_C", {qt.w(), qt.x(), qt.y(), qt.z()}}}},
              {"sim_frame_id", pose.frame_id}};
    const auto inserted = store.add_frame(f);
    ingest::store::PoseRecord p;
    p.world_id = world_id;
    p.frame_id = inserted.frame_id;
    p.session_id = result.session_id;
    p.source = ingest::store::PoseSource::ekf;
    p.host_ns = f.host_ns;
    p.utc_ns = f.utc_ns;
    p.p_W_m = {p_est.x(), p_est.y(), p_est.z()};
    p.q_W_C = {q_est.w(), q_est.x(), q_est.y(), q_est.z()};
    std::array<double, 36> cov{};
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) cov[static_cast<std::size_t>(r * 6 + c)] = pose.covariance(r, c);
    p.covariance = cov;
    store.add_pose(p);
    tx.commit();
    ++result.photos;
  };

  std::size_t done = 0;
  for (const Arrival& a : arrivals) {
    switch (a.stream) {
      case 0: estimator.add_gyro("phone", log.gyro[a.index]); break;
      case 1: estimator.add_accel("phone", log.accel[a.index]); break;
      case 2: estimator.add_mag("phone", log.mag[a.index]); break;
      case 3: estimator.add_gnss("phone", log.gnss[a.index]); break;
      default: estimator.add_frame("phone", log.frames[a.index]); break;
    }
    for (const auto& pose : estimator.take_poses()) store_photo(pose);
    if (++done % 20000 == 0) spdlog::debug("synthetic session: {} of {} samples, {} photos", done, arrivals.size(), result.photos);
  }
  for (const auto& pose : estimator.finish()) store_photo(pose);
  {
    ingest::store::Transaction tx(store);
    store.end_session(result.session_id, o.start_utc_ns + static_cast<std::int64_t>(o.duration_s * 1e9));
    tx.commit();
  }
  if (result.photos > 0) {
    result.rms_position_error_m = std::sqrt(sum_p2 / static_cast<double>(result.photos));
    result.rms_rotation_error_deg = std::sqrt(sum_r2 / static_cast<double>(result.photos)) / deg;
  }
  spdlog::info("synthetic session {}: {} photos, pose error RMS {:.2f} m / {:.2f} deg against the truth", result.session_id,
               result.photos, result.rms_position_error_m, result.rms_rotation_error_deg);
  return result;
}

} // namespace ave::app::synthetic
