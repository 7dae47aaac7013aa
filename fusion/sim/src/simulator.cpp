#include "fusion/sim/simulator.hpp"

#include "ave/base/geo/magnetic_model.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace ave::fusion::sim {

namespace {

constexpr double kEarthRate_rad_s = 7.2921150e-5;  // WGS84

std::int64_t to_ns(double t_s) { return std::llround(t_s * 1e9); }
double to_s(std::int64_t t_ns) { return static_cast<double>(t_ns) * 1e-9; }

// Sample times of a stream at `rate_hz`, first at `first_s`, through the end of the run. Each
// time is rounded from k / rate (not accumulated) so rounding never drifts.
std::vector<std::int64_t> sample_times_ns(double rate_hz, double first_s, double duration_s) {
  std::vector<std::int64_t> out;
  const std::int64_t end_ns = to_ns(duration_s);
  for (std::int64_t k = 0;; ++k) {
    const std::int64_t t = to_ns(first_s + static_cast<double>(k) / rate_hz);
    if (t > end_ns) break;
    out.push_back(t);
  }
  return out;
}

std::vector<MagDisturbance> resolve_disturbances(const SimOptions& o) {
  std::vector<MagDisturbance> all = o.mag.disturbances;
  if (o.mag.random_disturbances) {
    Rng rng(stream_seed(o.seed, "mag_disturbances"));
    const auto minutes = static_cast<int>(std::ceil(o.duration_s / 60.0));
    for (int m = 0; m < minutes; ++m) {
      MagDisturbance d;
      d.start_s = 60.0 * m + rng.uniform(10.0, 45.0);
      d.duration_s = rng.uniform(3.0, 8.0);
      d.ramp_s = rng.uniform(0.3, 1.0);
      Eigen::Vector3d dir = rng.normal3();
      dir.normalize();
      d.field_W_uT = rng.uniform(10.0, 50.0) * dir;
      if (d.start_s < o.duration_s) all.push_back(d);
    }
  }
  for (const auto& d : all) {
    if (!std::isfinite(d.start_s) || !(d.duration_s > 0.0) || !(d.ramp_s >= 0.0) || !d.field_W_uT.allFinite())
      throw std::invalid_argument("mag.disturbances: each needs a finite start, duration > 0, ramp >= 0 and a finite field");
  }
  std::stable_sort(all.begin(), all.end(), [](const MagDisturbance& a, const MagDisturbance& b) { return a.start_s < b.start_s; });
  return all;
}

TruthSample make_truth(std::int64_t t_ns, const DeviceClock& clock, const TrajectoryState& s) {
  TruthSample row;
  row.true_ns = t_ns;
  row.device_ns = clock.device_ns(t_ns);
  row.p_W_m = s.p_W_m;
  row.v_W_m_s = s.v_W_m_s;
  row.a_W_m_s2 = s.a_W_m_s2;
  row.q_W_B = s.q_W_B;
  row.omega_B_rad_s = s.omega_B_rad_s;
  return row;
}

} // namespace

double normal_gravity_m_s2(double lat_deg, double h_m) {
  const double s = std::sin(lat_deg * std::numbers::pi / 180.0);
  const double s2 = s * s;
  return 9.7803253359 * (1.0 + 0.00193185265241 * s2) / std::sqrt(1.0 - 0.00669437999013 * s2) - 3.086e-6 * h_m;
}

SimLog simulate(const SimOptions& o) {
  if (!std::isfinite(o.duration_s) || o.duration_s <= 0.0 || o.duration_s > 86400.0)
    throw std::invalid_argument("duration_s must be in (0, 86400]");
  if (o.accel.rate_hz != o.gyro.rate_hz)
    throw std::invalid_argument("accel.rate_hz must equal gyro.rate_hz (one IMU, shared sample times)");
  if (!o.earth_field_enu_uT.allFinite()) throw std::invalid_argument("earth_field_enu_uT is not finite");
  for (const auto& w : o.gnss.outages)
    if (!std::isfinite(w.start_s) || !(w.duration_s >= 0.0)) throw std::invalid_argument("gnss.outages: bad window");

  const Trajectory trajectory(o.scenario, o.duration_s, o.seed, o.start_W_m);
  const base::geo::WorldFrame frame(o.anchor);
  const base::geo::Egm96Geoid geoid(o.geoid_grid);

  SimLog log;
  log.options = o;
  SimTruthParameters& P = log.params;
  P.gravity_m_s2 = normal_gravity_m_s2(o.anchor.lat_deg, o.start_W_m.z());
  P.grid_convergence_rad = frame.grid_convergence_rad(o.anchor);
  P.geoid_undulation_m = geoid.undulation_m(o.anchor.lat_deg, o.anchor.lon_deg);
  // ENU (true north) -> W (grid north): a true bearing β is the grid bearing β - γ, i.e. vectors
  // turn by +γ about up.
  const Eigen::AngleAxisd enu_to_W(P.grid_convergence_rad, Eigen::Vector3d::UnitZ());
  P.earth_field_enu_uT = o.earth_field_enu_uT;
  if (o.earth_field_from_wmm) {
    const double h_ellipsoid_m = o.start_W_m.z() + P.geoid_undulation_m;
    P.earth_field_enu_uT =
        base::geo::MagneticModel::wmm2025().field(o.anchor.lat_deg, o.anchor.lon_deg, h_ellipsoid_m, o.decimal_year).b_enu_uT;
  }
  P.earth_field_W_uT = enu_to_W * P.earth_field_enu_uT;
  if (o.earth_rotation) {
    const double lat = o.anchor.lat_deg * std::numbers::pi / 180.0;
    P.earth_rate_W_rad_s = enu_to_W * Eigen::Vector3d(0.0, kEarthRate_rad_s * std::cos(lat), kEarthRate_rad_s * std::sin(lat));
  }

  Rng clock_rng(stream_seed(o.seed, "clock"));
  P.clock_drift_ppm = o.clock.drift_ppm_sigma * clock_rng.normal();
  P.device_epoch_ns = o.clock.device_epoch_ns;
  P.host_epoch_ns = o.clock.host_epoch_ns;
  const DeviceClock clock(P.device_epoch_ns, P.clock_drift_ppm);

  std::vector<TruthSample> truth;

  // IMU: gyro and accel sample together, as one chip does.
  {
    GyroSim gyro(o.gyro, Rng(stream_seed(o.seed, "gyro")));
    AccelSim accel(o.accel, Rng(stream_seed(o.seed, "accel")));
    P.gyro = gyro.errors();
    P.accel = accel.errors();
    DeliverySim gyro_delivery(o.imu_delivery, P.host_epoch_ns, Rng(stream_seed(o.seed, "gyro_delivery")));
    DeliverySim accel_delivery(o.imu_delivery, P.host_epoch_ns, Rng(stream_seed(o.seed, "accel_delivery")));
    const Eigen::Vector3d g_up(0.0, 0.0, P.gravity_m_s2);
    std::int64_t prev_ns = 0;
    for (const std::int64_t t_ns : sample_times_ns(o.gyro.rate_hz, 0.0, o.duration_s)) {
      const TrajectoryState s = trajectory.state_at(to_s(t_ns));
      const double dt = to_s(t_ns - prev_ns);
      prev_ns = t_ns;
      const Eigen::Quaterniond q_B_W = s.q_W_B.conjugate();
      // Specific force: what a proof mass feels, a - g with g pointing down, so +g up at rest.
      const Eigen::Vector3d f_B = q_B_W * (s.a_W_m_s2 + g_up);
      const Eigen::Vector3d omega_in = s.omega_B_rad_s + q_B_W * P.earth_rate_W_rad_s;
      TruthSample row = make_truth(t_ns, clock, s);
      base::core::GyroSample gs;
      gs.omega_B_rad_s = gyro.measure(omega_in, dt);
      gs.t = {row.device_ns, gyro_delivery.host_ns(t_ns)};
      base::core::AccelSample as;
      as.f_B_m_s2 = accel.measure(f_B, dt);
      as.t = {row.device_ns, accel_delivery.host_ns(t_ns)};
      row.gyro_bias_rad_s = gyro.bias_rad_s();
      row.accel_bias_m_s2 = accel.bias_m_s2();
      log.gyro.push_back(gs);
      log.accel.push_back(as);
      truth.push_back(row);
    }
  }
  // Rows of the other streams take the bias of the latest IMU sample at or before them.
  const std::vector<TruthSample> imu_truth = truth;
  auto with_bias = [&imu_truth](TruthSample row) {
    auto it = std::upper_bound(imu_truth.begin(), imu_truth.end(), row.true_ns,
                               [](std::int64_t t, const TruthSample& r) { return t < r.true_ns; });
    if (it != imu_truth.begin()) {
      --it;
      row.gyro_bias_rad_s = it->gyro_bias_rad_s;
      row.accel_bias_m_s2 = it->accel_bias_m_s2;
    }
    return row;
  };

  // Magnetometer, offset from the IMU's sample times as separate chips are.
  {
    MagSim mag(o.mag, Rng(stream_seed(o.seed, "mag")), P.earth_field_W_uT, resolve_disturbances(o));
    P.mag = mag.errors();
    P.mag_disturbances = mag.disturbances();
    DeliverySim delivery(o.mag_delivery, P.host_epoch_ns, Rng(stream_seed(o.seed, "mag_delivery")));
    for (const std::int64_t t_ns : sample_times_ns(o.mag.rate_hz, 0.0013, o.duration_s)) {
      const TrajectoryState s = trajectory.state_at(to_s(t_ns));
      TruthSample row = with_bias(make_truth(t_ns, clock, s));
      base::core::MagSample ms;
      ms.m_B_uT = mag.measure(to_s(t_ns), s.q_W_B);
      ms.t = {row.device_ns, delivery.host_ns(t_ns)};
      log.mag.push_back(ms);
      truth.push_back(row);
    }
  }

  // GNSS epochs.
  {
    GnssSim gnss(o.gnss, Rng(stream_seed(o.seed, "gnss")), frame, geoid);
    DeliverySim delivery(o.gnss_delivery, P.host_epoch_ns, Rng(stream_seed(o.seed, "gnss_delivery")));
    for (const std::int64_t t_ns : sample_times_ns(o.gnss.rate_hz, 0.25, o.duration_s)) {
      const TrajectoryState s = trajectory.state_at(to_s(t_ns));
      std::optional<base::core::GnssFix> fix = gnss.measure(to_s(t_ns), s);
      if (!fix) continue;
      TruthSample row = with_bias(make_truth(t_ns, clock, s));
      fix->t = {row.device_ns, delivery.host_ns(t_ns)};
      log.gnss.push_back(*fix);
      truth.push_back(row);
    }
  }

  // Camera frames: the pose of a frame is the state at its true mid-exposure.
  {
    CameraTimingSim camera(o.camera, Rng(stream_seed(o.seed, "camera")));
    DeliverySim delivery(o.camera_delivery, P.host_epoch_ns, Rng(stream_seed(o.seed, "camera_delivery")));
    const std::int64_t end_ns = to_ns(o.duration_s);
    for (;;) {
      const FrameEvent ev = camera.next();
      const std::int64_t start_ns = to_ns(ev.true_start_s);
      const std::int64_t exposure_ns = to_ns(ev.exposure_s);
      if (start_ns + exposure_ns > end_ns) break;
      const std::int64_t mid_ns = start_ns + exposure_ns / 2;
      base::core::FrameTiming f;
      f.frame_id = ev.frame_id;
      f.exposure_ns = exposure_ns;
      // The reported stamp is the device clock at the true start, off by the stamp error.
      f.exposure_start.device_ns = clock.device_ns(start_ns + to_ns(ev.stamp_error_s));
      f.exposure_start.host_ns = delivery.host_ns(start_ns + exposure_ns);  // arrives after exposure ends
      log.frames.push_back(f);
      log.frame_true_mid_ns.push_back(mid_ns);
      truth.push_back(with_bias(make_truth(mid_ns, clock, trajectory.state_at(to_s(mid_ns)))));
    }
  }

  std::stable_sort(truth.begin(), truth.end(), [](const TruthSample& a, const TruthSample& b) { return a.true_ns < b.true_ns; });
  truth.erase(std::unique(truth.begin(), truth.end(), [](const TruthSample& a, const TruthSample& b) { return a.true_ns == b.true_ns; }),
              truth.end());
  log.truth = std::move(truth);
  return log;
}

// ---------------------------------------------------------------------------------------------

TruthSample SimLog::truth_at_true(std::int64_t true_ns) const {
  if (truth.empty() || true_ns < truth.front().true_ns || true_ns > truth.back().true_ns)
    throw std::out_of_range("true time " + std::to_string(true_ns) + " ns is outside the truth table");
  const auto it = std::lower_bound(truth.begin(), truth.end(), true_ns,
                                   [](const TruthSample& r, std::int64_t t) { return r.true_ns < t; });
  if (it->true_ns == true_ns) return *it;
  const TruthSample& a = *(it - 1);
  const TruthSample& b = *it;
  const double u = static_cast<double>(true_ns - a.true_ns) / static_cast<double>(b.true_ns - a.true_ns);
  TruthSample r = a;  // biases: piecewise constant between IMU samples
  r.true_ns = true_ns;
  r.device_ns = a.device_ns + std::llround(u * static_cast<double>(b.device_ns - a.device_ns));
  r.p_W_m = a.p_W_m + u * (b.p_W_m - a.p_W_m);
  r.v_W_m_s = a.v_W_m_s + u * (b.v_W_m_s - a.v_W_m_s);
  r.a_W_m_s2 = a.a_W_m_s2 + u * (b.a_W_m_s2 - a.a_W_m_s2);
  r.q_W_B = a.q_W_B.slerp(u, b.q_W_B);
  r.omega_B_rad_s = a.omega_B_rad_s + u * (b.omega_B_rad_s - a.omega_B_rad_s);
  return r;
}

TruthSample SimLog::truth_at_device(std::int64_t device_ns) const {
  if (truth.empty() || device_ns < truth.front().device_ns || device_ns > truth.back().device_ns)
    throw std::out_of_range("device time " + std::to_string(device_ns) + " ns is outside the truth table");
  const auto it = std::lower_bound(truth.begin(), truth.end(), device_ns,
                                   [](const TruthSample& r, std::int64_t t) { return r.device_ns < t; });
  if (it->device_ns == device_ns) return *it;
  const TruthSample& a = *(it - 1);
  const TruthSample& b = *it;
  const double u = static_cast<double>(device_ns - a.device_ns) / static_cast<double>(b.device_ns - a.device_ns);
  TruthSample r = truth_at_true(a.true_ns + std::llround(u * static_cast<double>(b.true_ns - a.true_ns)));
  r.device_ns = device_ns;
  return r;
}

TruthSample SimLog::frame_truth(std::size_t i) const {
  if (i >= frame_true_mid_ns.size()) throw std::out_of_range("frame index " + std::to_string(i) + " is out of range");
  return truth_at_true(frame_true_mid_ns[i]);
}

} // namespace ave::fusion::sim
