#include "fusion/navigation/pose_estimator.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace ave::fusion::navigation {
std::uint64_t PoseEstimatorWarnings::total() const {
  return samples_from_other_devices + times_unmapped + fixes_unusable + accel_without_attitude + frames_too_old +
         frames_queue_full + frames_unfinished;
}

void PoseEstimatorOptions::visit(base::options::Fields& f) {
  f.add("imu_device", imu_device, {.doc = "the device whose gyro, accelerometer and magnetometer drive the filters"})
      .add("max_pending_frames", max_pending_frames,
           {.min = 1, .max = 100'000, .doc = "frames waiting for the filters; the oldest is dropped"})
      .add("offline", offline, {.doc = "keep the whole navigation history; finish() smooths"})
      .add("vehicle", vehicle, {.doc = "the device rides in a vehicle mount (non-holonomic constraint)"})
      .add_numbers(
          "extrinsics.R_B_C", 9,
          [this] {
            std::vector<double> v;
            for (int i = 0; i < 3; ++i)
              for (int j = 0; j < 3; ++j) v.push_back(extrinsics.R_B_C(i, j));
            return v;
          },
          [this](const std::vector<double>& v) {
            for (int i = 0; i < 3; ++i)
              for (int j = 0; j < 3; ++j) extrinsics.R_B_C(i, j) = v[static_cast<std::size_t>(3 * i + j)];
          },
          {.doc = "camera axes in body coordinates, row-major (a rotation)"})
      .add_numbers(
          "extrinsics.t_B_C_m", 3,
          [this] { return std::vector<double>{extrinsics.t_B_C_m.x(), extrinsics.t_B_C_m.y(), extrinsics.t_B_C_m.z()}; },
          [this](const std::vector<double>& v) { extrinsics.t_B_C_m = Eigen::Vector3d(v[0], v[1], v[2]); },
          {.unit = "m", .doc = "camera centre in body coordinates (lever arm)"})
      .nest("clock", clock)
      .nest("orientation", orientation)
      .nest("navigation", navigation);
}

void PoseEstimatorOptions::validate(const std::string& source) {
  if (imu_device.empty()) throw base::core::InputError(source, "imu_device is empty");
  if (const std::string problem = base::options::range_problem(*this); !problem.empty())
    throw base::core::InputError(source, problem);
  try {
    extrinsics = CameraExtrinsics::from_matrix(extrinsics.R_B_C, extrinsics.t_B_C_m);
    clock.validate();
    navigation.validate();
    orientation.validate();
  } catch (const std::invalid_argument& e) {
    throw base::core::InputError(source, e.what());
  }
}

std::string PoseEstimatorOptions::to_string() const { return base::options::to_text(*this); }

PoseEstimatorOptions PoseEstimatorOptions::parse(const std::string& text, const std::string& source) {
  auto o = base::options::from_text<PoseEstimatorOptions>(text, source);
  o.validate(source);
  return o;
}

// ---------------------------------------------------------------------------------------------

PoseEstimator::PoseEstimator(PoseEstimatorOptions options, base::geo::WorldFrame world,
                             std::shared_ptr<const base::geo::Egm96Geoid> geoid)
    : options_(std::move(options)),
      gnss_(std::move(world), std::move(geoid)),
      orientation_([&] {
        orientation::OrientationFilterOptions o = options_.orientation;
        if (options_.offline) o.keep_smoother_history = true;
        return o;
      }()),
      navigation_([&] {
        NavigationOptions n = options_.navigation;
        if (options_.offline) n.keep_full_history = true;
        return n;
      }()) {
  options_.clock.validate();
  if (options_.imu_device.empty()) throw std::invalid_argument("PoseEstimator: imu_device is empty");
  if (options_.max_pending_frames == 0) throw std::invalid_argument("PoseEstimator: max_pending_frames is 0");
  const double gamma = gnss_.frame().grid_convergence_rad(gnss_.frame().anchor());
  q_grid_true_ = Eigen::Quaterniond(Eigen::AngleAxisd(gamma, Eigen::Vector3d::UnitZ()));
}

void PoseEstimator::set_magnetic_reference(const orientation::MagneticReference& reference) {
  orientation_.set_magnetic_reference(reference);
}

clock::ClockModel& PoseEstimator::clock_for(std::string_view device) {
  auto it = clocks_.find(device);
  if (it == clocks_.end()) it = clocks_.emplace(std::string(device), clock::ClockModel(options_.clock)).first;
  return it->second;
}

const clock::ClockModel* PoseEstimator::clock(std::string_view device) const {
  const auto it = clocks_.find(device);
  return it == clocks_.end() ? nullptr : &it->second;
}

void PoseEstimator::observe(std::string_view device, const base::core::SampleTime& t) {
  // The IMU's device time is always real; another device's device_ns == 0 means "none" (see the
  // header), which says nothing about its clock.
  if (t.host_ns > 0 && (t.device_ns != 0 || device == options_.imu_device)) clock_for(device).observe(t);
}

base::core::SampleTime PoseEstimator::mid_exposure(std::string_view device, const base::core::FrameTiming& frame) const {
  base::core::SampleTime mid = frame.exposure_start;
  if (mid.device_ns != 0 || device == options_.imu_device) mid.device_ns = frame.mid_exposure_device_ns();
  else if (mid.host_ns > 0) mid.host_ns += frame.exposure_ns / 2;
  return mid;
}

std::optional<std::int64_t> PoseEstimator::to_imu_ns(std::string_view device, const base::core::SampleTime& t) const {
  if (device == options_.imu_device) return t.device_ns;
  std::optional<std::int64_t> host;
  if (t.device_ns != 0) {
    if (const clock::ClockModel* c = clock(device); c && c->valid()) host = c->to_host_ns(t.device_ns);
  } else if (t.host_ns > 0) {
    host = t.host_ns;
  }
  if (!host) return std::nullopt;
  const clock::ClockModel* imu = clock(options_.imu_device);
  if (!imu || !imu->valid()) return std::nullopt;
  return imu->to_device_ns(*host);
}

void PoseEstimator::add_gyro(std::string_view device, const base::core::GyroSample& s) {
  if (device != options_.imu_device) {
    ++warnings_.samples_from_other_devices;
    return;
  }
  observe(device, s.t);
  orientation_.add_gyro(s);
  pump();
}

void PoseEstimator::add_accel(std::string_view device, const base::core::AccelSample& s) {
  if (device != options_.imu_device) {
    ++warnings_.samples_from_other_devices;
    return;
  }
  observe(device, s.t);
  feed_linear_acceleration(s.t.device_ns);
  orientation_.add_accel(s);
  // Keep device-time order; the orientation filter tolerates (and the navigation filter drops)
  // reordering, so insert in place.
  const auto pos = std::upper_bound(accel_pending_.begin(), accel_pending_.end(), s.t.device_ns,
                                    [](std::int64_t t, const base::core::AccelSample& a) { return t < a.t.device_ns; });
  accel_pending_.insert(pos, s);
  pump();
}

void PoseEstimator::add_mag(std::string_view device, const base::core::MagSample& s) {
  if (device != options_.imu_device) {
    ++warnings_.samples_from_other_devices;
    return;
  }
  observe(device, s.t);
  orientation_.add_mag(s);
  pump();
}

void PoseEstimator::add_gnss(std::string_view device, const base::core::GnssFix& fix) {
  observe(device, fix.t);
  const auto t = to_imu_ns(device, fix.t);
  if (!t) {
    ++warnings_.times_unmapped;
    return;
  }
  const auto p = gnss_.convert(fix, *t);
  if (!p) {
    ++warnings_.fixes_unusable;
    return;
  }
  navigation_.add_fix(*p);
  on_fix_velocity(*p);
  pump();
}

// Linear-acceleration compensation. A vehicle's sustained accelerations (turns up to 3 m/s²,
// speed changes up to 2.5 m/s²) change |f| by only a²/2g, below the orientation filter's norm
// gate, and would tilt its gravity reference by a/g. The estimate of a_W avoids the accelerometer
// (tilt error -> a_W error -> tilt would be a feedback loop):
//  - across-track: ω_z e_z × v_h, the gyro's yaw rate (in W, insensitive to tilt) times the
//    GNSS-aided horizontal velocity of the navigation filter (its error from the tilt is bounded
//    by the 1 Hz fixes, and enters only multiplied by the yaw rate);
//  - along-track: the difference of consecutive GNSS Doppler speeds over their interval (σ from
//    the reported velocity accuracy), held until the next pair; in a GNSS outage it is unknown
//    (σ = ∞): the orientation filter then drops the tilt component it corrupts (the pitch about
//    the cross-track axis runs on the gyro, its variance growing) and keeps the other.
// The two directions have separate σ (set_linear_acceleration_W with along_W), so an unknown or
// lagging along-track acceleration does not weaken the roll correction.
// Only above kMinSpeed: slower (pedestrian, handheld) the device's yaw is not the path's and the
// GNSS acceleration is mostly noise, so those scenarios stay uncompensated, exactly as before.
namespace {
constexpr double kMinSpeed_m_s = 3.0;
constexpr double kMaxFixInterval_s = 3.0;
constexpr double kAlongAccelTimeout_s = 2.0;
constexpr double kUnknownAlongSigma_m_s2 = 1.0;
constexpr double kRelativeSigma = 0.1;  // model error (lever arm, yaw-rate/velocity timing)
constexpr std::uint64_t kMinForwardFixes = 3;  // vehicle: fixes before the mount's axis is used
} // namespace

void PoseEstimator::on_fix_velocity(const PositionFix& fix) {
  if (!fix.v_W_m_s || !fix.v_W_m_s->allFinite()) return;
  if (have_fix_speed_ && fix.t_ns <= fix_speed_ns_) return;  // out of order: ignored
  const double speed = fix.v_W_m_s->head<2>().norm();
  if (options_.vehicle && speed >= kMinSpeed_m_s) {
    // The mount's forward axis: the travel direction seen in B (grade and noise average out).
    if (const auto att = attitude_at(fix.t_ns)) {
      forward_sum_B_ += att->q_W_B.conjugate() * (*fix.v_W_m_s / fix.v_W_m_s->norm());
      ++forward_count_;
    }
  }
  if (have_fix_speed_) {
    const double dt_s = 1e-9 * static_cast<double>(fix.t_ns - fix_speed_ns_);
    const double var_v = 0.5 * (fix.cov_v_m2_s2(0, 0) + fix.cov_v_m2_s2(1, 1));
    have_along_accel_ = dt_s <= kMaxFixInterval_s && std::isfinite(var_v) && var_v >= 0.0;
    if (have_along_accel_) {
      along_accel_ns_ = fix.t_ns;
      along_accel_m_s2_ = (speed - fix_speed_m_s_) / dt_s;
      along_accel_sigma_m_s2_ = std::sqrt(2.0 * var_v) / dt_s;
    }
  }
  have_fix_speed_ = true;
  fix_speed_ns_ = fix.t_ns;
  fix_speed_m_s_ = speed;
}

void PoseEstimator::feed_linear_acceleration(std::int64_t device_ns) {
  if (!have_fix_speed_) return;  // no GNSS velocity yet
  const bool along_known =
      have_along_accel_ &&
      std::abs(1e-9 * static_cast<double>(device_ns - along_accel_ns_)) <= kAlongAccelTimeout_s;
  const double along = along_known ? along_accel_m_s2_ : 0.0;
  const double along_sigma = along_known ? along_accel_sigma_m_s2_ : kUnknownAlongSigma_m_s2;
  const auto att = orientation_.current();
  const auto nav = navigation_.current();
  if (!att || !nav) return;
  // The orientation filter's W is ENU to true north; the navigation filter's is grid north.
  const Eigen::Vector2d v_h = (q_grid_true_.conjugate() * nav->v_W_m_s).head<2>();
  const double speed = v_h.norm();
  const double yaw_rate = (att->q_W_B * att->omega_B_rad_s).z();
  Eigen::Vector2d u;
  if (options_.vehicle && forward_count_ >= kMinForwardFixes) {
    // Vehicle: the track is the mount's forward axis, known at any speed (stopped included).
    const Eigen::Vector2d fwd = (att->q_W_B * forward_sum_B_.normalized()).head<2>();
    if (!(fwd.norm() > 0.3)) return;  // the axis points (nearly) up: no along-track direction
    u = fwd.normalized();
  } else {
    if (!(speed >= kMinSpeed_m_s)) return;
    u = v_h / speed;
  }
  const Eigen::Vector2d a_cross = yaw_rate * Eigen::Vector2d(-v_h.y(), v_h.x());
  const Eigen::Vector2d a_h = a_cross + along * u;
  const double var_v = std::max(0.5 * (nav->P(3, 3) + nav->P(4, 4)), 0.0);
  const double sigma_cross = std::sqrt(yaw_rate * yaw_rate * var_v + kRelativeSigma * kRelativeSigma * a_cross.squaredNorm());
  const double sigma_along = std::sqrt(along_sigma * along_sigma + kRelativeSigma * kRelativeSigma * along * along);
  orientation_.set_linear_acceleration_W(device_ns, Eigen::Vector3d(a_h.x(), a_h.y(), 0.0), sigma_cross,
                                         Eigen::Vector3d(u.x(), u.y(), 0.0), sigma_along);
}

void PoseEstimator::add_frame(std::string_view device, const base::core::FrameTiming& frame) {
  observe(device, frame.exposure_start);
  const auto t = to_imu_ns(device, mid_exposure(device, frame));
  if (!t) {
    ++warnings_.times_unmapped;
    return;
  }
  if (frames_pending_.size() >= options_.max_pending_frames) {
    frames_pending_.pop_front();
    ++warnings_.frames_queue_full;
  }
  frames_pending_.push_back({frame.frame_id, *t});
  pump();
}

std::optional<orientation::OrientationEstimate> PoseEstimator::attitude_at(std::int64_t t_ns) const {
  auto e = orientation_.estimate_at(t_ns);
  if (!e) return std::nullopt;
  e->q_W_B = (q_grid_true_ * e->q_W_B).normalized();
  const Eigen::Matrix3d Rz = q_grid_true_.toRotationMatrix();
  e->rotation_cov_rad2 = Rz * e->rotation_cov_rad2 * Rz.transpose();
  return e;
}

std::optional<FramePose> PoseEstimator::pose_at(std::uint64_t frame_id, std::int64_t t_ns, OrientationAt* keep) const {
  const auto att = attitude_at(t_ns);
  const auto nav = navigation_.state_at(t_ns);
  if (!att || !nav) return std::nullopt;
  // The frame's attitude covariance includes the unmodelled accelerometer errors (not fed to the
  // navigation filter: see unmodelled_rotation_cov_rad2).
  const Eigen::Matrix3d Rz = q_grid_true_.toRotationMatrix();
  const Eigen::Matrix3d cov = att->rotation_cov_rad2 + Rz * orientation_.unmodelled_rotation_cov_rad2() * Rz.transpose();
  if (keep) *keep = OrientationAt{frame_id, t_ns, att->q_W_B, cov};
  return compose_frame_pose(frame_id, t_ns, att->q_W_B, cov, nav->p_W_m,
                            nav->P.block<3, 3>(0, 0), options_.extrinsics, "fusion:forward");
}

void PoseEstimator::pump() {
  const auto att_now = orientation_.current();
  if (!att_now) return;
  // Accelerometer samples reach the navigation filter once the attitude at their time is known.
  while (!accel_pending_.empty() && accel_pending_.front().t.device_ns <= att_now->device_ns) {
    const base::core::AccelSample s = accel_pending_.front();
    accel_pending_.pop_front();
    const auto att = attitude_at(s.t.device_ns);
    if (!att) {
      ++warnings_.accel_without_attitude;
      continue;
    }
    if (options_.vehicle && forward_count_ >= kMinForwardFixes)
      navigation_.add_accel(s.t.device_ns, s.f_B_m_s2, att->q_W_B, att->rotation_cov_rad2, forward_sum_B_.normalized());
    else
      navigation_.add_accel(s.t.device_ns, s.f_B_m_s2, att->q_W_B, att->rotation_cov_rad2);
  }
  // Frames in arrival order: one not covered yet holds back those behind it, so a camera's poses
  // come out in its order.
  const auto nav_new = navigation_.newest_state_ns();
  const auto nav_old = navigation_.oldest_state_ns();
  while (!frames_pending_.empty()) {
    const PendingFrame f = frames_pending_.front();
    if (!nav_new || f.t_ns > *nav_new || f.t_ns > att_now->device_ns) break;
    frames_pending_.pop_front();
    OrientationAt keep{};
    const auto pose = (nav_old && f.t_ns >= *nav_old) ? pose_at(f.frame_id, f.t_ns, &keep) : std::nullopt;
    if (!pose) {
      ++warnings_.frames_too_old;
      continue;
    }
    ready_.push_back(*pose);
    if (options_.offline) offline_frames_.push_back(keep);
  }
}

std::vector<FramePose> PoseEstimator::take_poses() {
  std::vector<FramePose> out;
  out.swap(ready_);
  return out;
}

std::optional<FramePose> PoseEstimator::pose_for(std::string_view device, const base::core::FrameTiming& frame) const {
  const auto t = to_imu_ns(device, mid_exposure(device, frame));
  if (!t) return std::nullopt;
  return pose_at(frame.frame_id, *t, nullptr);
}

std::vector<FramePose> PoseEstimator::finish() {
  orientation_.flush();
  pump();
  warnings_.frames_unfinished += frames_pending_.size();
  frames_pending_.clear();
  if (!options_.offline) return take_poses();
  ready_.clear();
  const NavTrajectory smoothed(navigation_.smooth());
  // The attitude from the orientation filter's RTS smoother (turned into AVE's grid-north W as
  // attitude_at() does); the forward attitude where the smoother has no state.
  const std::vector<orientation::OrientationEstimate> attitude = orientation_.smooth();
  const Eigen::Matrix3d Rz = q_grid_true_.toRotationMatrix();
  std::vector<FramePose> out;
  out.reserve(offline_frames_.size());
  for (const OrientationAt& f : offline_frames_) {
    const auto nav = smoothed.at(f.t_ns);
    if (!nav) continue;  // cannot happen: the frame was posed from these states
    Eigen::Quaterniond q = f.q_W_B;
    Eigen::Matrix3d cov = f.rotation_cov_W;
    if (const auto att = orientation::interpolate_estimate(attitude, f.t_ns)) {
      q = (q_grid_true_ * att->q_W_B).normalized();
      cov = Rz * (att->rotation_cov_rad2 + orientation_.unmodelled_rotation_cov_rad2()) * Rz.transpose();
    }
    out.push_back(compose_frame_pose(f.frame_id, f.t_ns, q, cov, nav->p_W_m, nav->P.block<3, 3>(0, 0),
                                     options_.extrinsics, "fusion:smoothed"));
  }
  return out;
}

} // namespace ave::fusion::navigation
