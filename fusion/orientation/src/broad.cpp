// BROAD reader, runner and metric (see broad.hpp). The metric reproduces the benchmark's
// example_code/broad_utils.py: no alignment at evaluation time, RMSE over `movement` samples,
// NaN references skipped.
#include "fusion/orientation/broad.hpp"

#include "ave/base/core/error.hpp"

#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <numbers>
#include <sstream>

namespace ave::fusion::orientation {
namespace {

constexpr char kHeader[] = "t_s,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z,qw,qx,qy,qz,movement";

std::uint64_t fnv1a(std::uint64_t h, double v) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &v, sizeof bits);
  for (int i = 0; i < 8; ++i) {
    h ^= (bits >> (8 * i)) & 0xffu;
    h *= 1099511628211ull;
  }
  return h;
}

} // namespace

BroadTrial read_broad_csv(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw base::core::InputError(path.string(), "cannot open");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  BroadTrial trial;
  trial.name = path.stem().string();
  std::size_t pos = 0;
  std::size_t line_no = 0;
  std::int64_t last_ns = std::numeric_limits<std::int64_t>::min();
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    std::string_view line(text.data() + pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line_no == 1) {
      if (line != kHeader) throw base::core::InputError(path.string(), "unexpected header (want " + std::string(kHeader) + ")");
      continue;
    }
    if (line.empty()) continue;
    double f[15];
    std::size_t k = 0;
    const char* p = line.data();
    const char* const e = line.data() + line.size();
    while (k < 15) {
      const char* comma = static_cast<const char*>(std::memchr(p, ',', static_cast<std::size_t>(e - p)));
      const char* field_end = comma ? comma : e;
      std::string_view field(p, static_cast<std::size_t>(field_end - p));
      double v = 0.0;
      if (field == "nan" || field == "NaN") {
        v = std::numeric_limits<double>::quiet_NaN();
      } else {
        const auto r = std::from_chars(field.data(), field.data() + field.size(), v);
        if (r.ec != std::errc() || r.ptr != field.data() + field.size())
          throw base::core::InputError(path.string(), "line " + std::to_string(line_no) + ": bad number '" + std::string(field) + "'");
      }
      f[k++] = v;
      if (!comma) break;
      p = comma + 1;
      if (k == 15) throw base::core::InputError(path.string(), "line " + std::to_string(line_no) + ": more than 15 fields");
    }
    if (k != 15) throw base::core::InputError(path.string(), "line " + std::to_string(line_no) + ": expected 15 fields");
    BroadSample s;
    if (!std::isfinite(f[0])) throw base::core::InputError(path.string(), "line " + std::to_string(line_no) + ": bad time");
    s.device_ns = std::llround(f[0] * 1e9);
    if (s.device_ns <= last_ns) throw base::core::InputError(path.string(), "line " + std::to_string(line_no) + ": time does not increase");
    last_ns = s.device_ns;
    s.gyr_rad_s = {f[1], f[2], f[3]};
    s.acc_m_s2 = {f[4], f[5], f[6]};
    s.mag_uT = {f[7], f[8], f[9]};
    s.q_ref_wxyz = {f[10], f[11], f[12], f[13]};
    s.movement = f[14] != 0.0;
    trial.samples.push_back(s);
  }
  if (trial.samples.empty()) throw base::core::InputError(path.string(), "no samples");
  return trial;
}

BroadSampleError broad_error(const Eigen::Quaterniond& q_est, const Eigen::Quaterniond& q_ref) {
  const Eigen::Quaterniond e = q_est.normalized() * q_ref.normalized().conjugate();
  const double w = e.w(), z = e.z();
  BroadSampleError out{};
  out.total_rad = 2.0 * std::acos(std::min(1.0, std::abs(w)));
  out.heading_rad = 2.0 * std::atan(std::abs(z / w));
  out.inclination_rad = 2.0 * std::acos(std::min(1.0, std::sqrt(w * w + z * z)));
  return out;
}

BroadRun run_broad(const BroadTrial& trial, const OrientationFilterOptions& options, bool smooth) {
  OrientationFilterOptions o = options;
  o.history_capacity = 0;  // not needed here
  if (smooth) o.keep_smoother_history = true;
  OrientationFilter filter(o);
  // BROAD's reference frame has its "north" along the lab's horizontal field: no declination.
  MagneticReference reference;
  reference.declination_rad = 0.0;
  filter.set_magnetic_reference(reference);

  BroadRun run;
  run.trial = trial.name;
  run.samples = trial.samples.size();
  double se_total = 0.0, se_heading = 0.0, se_incl = 0.0;
  std::size_t n = 0;
  std::uint64_t hash = 1469598103934665603ull;
  const bool use_mag = options.mode == OrientationMode::marg_9d;
  for (const BroadSample& s : trial.samples) {
    filter.update(s.device_ns, s.gyr_rad_s, s.acc_m_s2, use_mag ? &s.mag_uT : nullptr);
    const auto est = filter.current();
    Eigen::Quaterniond q = est ? est->q_W_B : Eigen::Quaterniond::Identity();
    hash = fnv1a(fnv1a(fnv1a(fnv1a(hash, q.w()), q.x()), q.y()), q.z());
    if (!s.movement || !s.q_ref_wxyz.allFinite()) continue;
    const Eigen::Quaterniond q_ref(s.q_ref_wxyz(0), s.q_ref_wxyz(1), s.q_ref_wxyz(2), s.q_ref_wxyz(3));
    const BroadSampleError err = broad_error(q, q_ref);
    se_total += err.total_rad * err.total_rad;
    se_heading += err.heading_rad * err.heading_rad;
    se_incl += err.inclination_rad * err.inclination_rad;
    ++n;
  }
  constexpr double kRadToDeg = 180.0 / std::numbers::pi;
  if (n > 0) {
    run.errors.total_rmse_deg = std::sqrt(se_total / static_cast<double>(n)) * kRadToDeg;
    run.errors.heading_rmse_deg = std::sqrt(se_heading / static_cast<double>(n)) * kRadToDeg;
    run.errors.inclination_rmse_deg = std::sqrt(se_incl / static_cast<double>(n)) * kRadToDeg;
  }
  run.errors.evaluated_samples = n;
  run.warnings = filter.warnings();
  run.output_hash = hash;
  if (smooth) {
    // One smoothed state per synchronous step (update() propagates once per row), so the states
    // line up with the rows from the filter's initialisation on; earlier rows get identity.
    const std::vector<OrientationEstimate> states = filter.smooth();
    BroadErrors e;
    double st = 0.0, sh = 0.0, si = 0.0;
    std::uint64_t h = 1469598103934665603ull;
    std::size_t j = 0;
    for (const BroadSample& s : trial.samples) {
      while (j < states.size() && states[j].device_ns < s.device_ns) ++j;
      const bool have = j < states.size() && states[j].device_ns == s.device_ns;
      const Eigen::Quaterniond q = have ? states[j].q_W_B : Eigen::Quaterniond::Identity();
      h = fnv1a(fnv1a(fnv1a(fnv1a(h, q.w()), q.x()), q.y()), q.z());
      if (!s.movement || !s.q_ref_wxyz.allFinite()) continue;
      const Eigen::Quaterniond q_ref(s.q_ref_wxyz(0), s.q_ref_wxyz(1), s.q_ref_wxyz(2), s.q_ref_wxyz(3));
      const BroadSampleError err = broad_error(q, q_ref);
      st += err.total_rad * err.total_rad;
      sh += err.heading_rad * err.heading_rad;
      si += err.inclination_rad * err.inclination_rad;
      ++e.evaluated_samples;
    }
    if (e.evaluated_samples > 0) {
      const double m = static_cast<double>(e.evaluated_samples);
      e.total_rmse_deg = std::sqrt(st / m) * kRadToDeg;
      e.heading_rmse_deg = std::sqrt(sh / m) * kRadToDeg;
      e.inclination_rmse_deg = std::sqrt(si / m) * kRadToDeg;
    }
    run.smoothed_errors = e;
    run.smoothed_hash = h;
  }
  return run;
}

} // namespace ave::fusion::orientation
