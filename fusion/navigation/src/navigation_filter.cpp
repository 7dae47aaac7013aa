#include "fusion/navigation/navigation_filter.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/so3.hpp"

#include <fmt/format.h>

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace ave::fusion::navigation {
namespace {

using Vec9 = Eigen::Matrix<double, 9, 1>;
using Mat9 = Eigen::Matrix<double, 9, 9>;

constexpr double kNsPerS = 1e9;

// Regularised lower incomplete gamma P(a, x): series for x < a + 1, Lentz's continued fraction
// for the complement otherwise (Numerical Recipes §6.2); both converge fast in their ranges.
double gamma_p(double a, double x) {
  if (x <= 0.0) return 0.0;
  const double log_prefix = a * std::log(x) - x - std::lgamma(a);
  if (x < a + 1.0) {
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < 1000; ++n) {
      term *= x / (a + n);
      sum += term;
      if (std::abs(term) < std::abs(sum) * 1e-16) break;
    }
    return sum * std::exp(log_prefix);
  }
  constexpr double tiny = 1e-300;
  double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
  for (int i = 1; i < 1000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1.0) < 1e-16) break;
  }
  return 1.0 - std::exp(log_prefix) * h;
}

// Raises diagonal entries below floor² (a reported accuracy of 0 would make the filter trust a
// fix absolutely); raising the diagonal keeps a positive semi-definite matrix definite.
Eigen::Matrix3d floored(const Eigen::Matrix3d& c, double floor_sigma) {
  Eigen::Matrix3d out = 0.5 * (c + c.transpose());
  for (int i = 0; i < 3; ++i) out(i, i) = std::max(out(i, i), floor_sigma * floor_sigma);
  return out;
}

bool positive_definite(const Eigen::Matrix3d& c) {
  if (!c.allFinite()) return false;
  Eigen::LLT<Eigen::Matrix3d> llt(c);
  return llt.info() == Eigen::Success;
}

} // namespace

// ---------------------------------------------------------------------------------------------
// Options

void NavigationOptions::visit(base::options::Fields& f) {
  f.add("gravity_m_s2", gravity_m_s2, {.unit = "m/s²", .min = 0, .doc = "magnitude of g", .above_min = true})
      .add("accel_noise_density_m_s2_rt_hz", accel_noise_density_m_s2_rt_hz,
           {.unit = "m/s²/√Hz", .min = 0, .doc = "white noise on the specific force", .above_min = true})
      .add("accel_bias_walk_m_s3_rt_hz", accel_bias_walk_m_s3_rt_hz,
           {.unit = "m/s² per √s", .min = 0, .doc = "accelerometer bias random walk"})
      .add("initial_accel_bias_sigma_m_s2", initial_accel_bias_sigma_m_s2,
           {.unit = "m/s²", .min = 0, .doc = "prior on each accelerometer bias axis", .above_min = true})
      .add("attitude_error_correlation_s", attitude_error_correlation_s,
           {.unit = "s", .min = 0, .doc = "correlation time of the attitude error's effect on a_W"})
      .add("initial_velocity_sigma_m_s", initial_velocity_sigma_m_s,
           {.unit = "m/s", .min = 0, .doc = "velocity prior when the first fix has none", .above_min = true})
      .add("min_position_sigma_m", min_position_sigma_m,
           {.unit = "m", .min = 0, .doc = "floor on reported position accuracies", .above_min = true})
      .add("min_velocity_sigma_m_s", min_velocity_sigma_m_s,
           {.unit = "m/s", .min = 0, .doc = "floor on reported speed accuracies", .above_min = true})
      .add("gnss_correlated_fraction", gnss_correlated_fraction,
           {.min = 0, .max = 1, .doc = "slowly varying fraction of a fix's position variance (consider covariance)"})
      .add("gate_probability", gate_probability,
           {.min = 0, .max = 1, .doc = "chi-square gate probability of a fix", .above_min = true, .below_max = true})
      .add("max_consecutive_rejections", max_consecutive_rejections,
           {.min = 0, .doc = "rejected fixes in a row before the filter re-anchors"})
      .add("outage_s", outage_s, {.unit = "s", .min = 0, .doc = "no accepted fix this long: dead reckoning"})
      .add("nonholonomic_sigma_m_s", nonholonomic_sigma_m_s,
           {.unit = "m/s", .min = 0, .doc = "σ of the zero lateral/vertical velocity (vehicles)"})
      .add("nonholonomic_relative_sigma", nonholonomic_relative_sigma,
           {.min = 0, .doc = "part of that σ proportional to the speed"})
      .add("nonholonomic_interval_s", nonholonomic_interval_s,
           {.unit = "s", .min = 0, .doc = "interval of the non-holonomic updates", .above_min = true})
      .add("dead_reckoning_velocity_tau_s", dead_reckoning_velocity_tau_s,
           {.unit = "s", .min = 0, .doc = "velocity damping in outages; 0: off"})
      .add("max_input_gap_ns", max_input_gap_ns,
           {.unit = "ns", .min = 0, .doc = "inputs further apart are a gap (not integrated)", .above_min = true})
      .add("gap_accel_sigma_m_s2", gap_accel_sigma_m_s2,
           {.unit = "m/s²", .min = 0, .doc = "acceleration σ assumed across a gap", .above_min = true})
      .add("history_ns", history_ns,
           {.unit = "ns", .min = 0, .doc = "states and inputs kept for late fixes and poses", .above_min = true})
      .add("keep_full_history", keep_full_history, {.doc = "offline: keep every state (for smooth())"});
}

void NavigationOptions::validate() const {
  if (const std::string problem = base::options::range_problem(*this); !problem.empty())
    throw std::invalid_argument("navigation options: " + problem);
  if (!(nonholonomic_sigma_m_s > 0.0 || nonholonomic_relative_sigma > 0.0))
    throw std::invalid_argument("navigation options: nonholonomic sigmas must not both be 0");
}

std::string NavigationOptions::to_string() const { return base::options::to_text(*this); }

NavigationOptions NavigationOptions::parse(const std::string& text, const std::string& source) {
  auto o = base::options::from_text<NavigationOptions>(text, source);
  try {
    o.validate();
  } catch (const std::invalid_argument& e) {
    throw base::core::InputError(source, e.what());
  }
  return o;
}

std::uint64_t NavWarnings::total() const {
  return inputs_invalid + inputs_out_of_order + input_gaps + fixes_invalid + fixes_too_old +
         fixes_rejected + fixes_reanchored + covariance_repairs;
}

double chi_square_quantile(int dof, double p) {
  if (dof < 1 || dof > 100 || !(p > 0.0 && p < 1.0)) {
    throw std::invalid_argument(fmt::format("chi_square_quantile: dof {} or p {} out of range", dof, p));
  }
  const double a = 0.5 * dof;
  double lo = 0.0, hi = static_cast<double>(dof);
  while (gamma_p(a, 0.5 * hi) < p) hi *= 2.0;
  // Bisection to the last bit: deterministic and monotone, which Newton's method is not near 0.
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (gamma_p(a, 0.5 * mid) < p) lo = mid;
    else hi = mid;
  }
  return 0.5 * (lo + hi);
}

// ---------------------------------------------------------------------------------------------
// Interpolation

NavState interpolate(const NavState& a, const NavState& b, std::int64_t t_ns) {
  if (b.t_ns <= a.t_ns || t_ns >= b.t_ns) return b;
  if (t_ns <= a.t_ns) return a;
  const double h = static_cast<double>(b.t_ns - a.t_ns) / kNsPerS;
  const double s = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  const double s2 = s * s, s3 = s2 * s;
  const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s, h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
  const double d00 = 6 * s2 - 6 * s, d10 = 3 * s2 - 4 * s + 1, d01 = -6 * s2 + 6 * s, d11 = 3 * s2 - 2 * s;
  NavState out;
  out.t_ns = t_ns;
  out.p_W_m = h00 * a.p_W_m + h10 * h * a.v_W_m_s + h01 * b.p_W_m + h11 * h * b.v_W_m_s;
  out.v_W_m_s = (d00 * a.p_W_m + d10 * h * a.v_W_m_s + d01 * b.p_W_m + d11 * h * b.v_W_m_s) / h;
  out.accel_bias_B_m_s2 = (1 - s) * a.accel_bias_B_m_s2 + s * b.accel_bias_B_m_s2;
  out.P = (1 - s) * a.P + s * b.P;
  return out;
}

NavTrajectory::NavTrajectory(std::vector<NavState> states) : states_(std::move(states)) {
  for (std::size_t i = 1; i < states_.size(); ++i) {
    if (states_[i].t_ns < states_[i - 1].t_ns) throw std::invalid_argument("NavTrajectory: states not sorted by time");
  }
}

std::optional<NavState> NavTrajectory::at(std::int64_t t_ns) const {
  if (states_.empty() || t_ns < states_.front().t_ns || t_ns > states_.back().t_ns) return std::nullopt;
  const auto hi = std::upper_bound(states_.begin(), states_.end(), t_ns,
                                   [](std::int64_t t, const NavState& s) { return t < s.t_ns; });
  if (hi == states_.end()) return states_.back();
  if (hi == states_.begin()) return states_.front();
  return interpolate(*(hi - 1), *hi, t_ns);
}

// ---------------------------------------------------------------------------------------------
// Filter

NavigationFilter::NavigationFilter(NavigationOptions options) : options_(options) {
  options_.validate();
  gate_pos_ = chi_square_quantile(3, options_.gate_probability);
  gate_pos_vel_ = chi_square_quantile(6, options_.gate_probability);
  gate_1_ = chi_square_quantile(1, options_.gate_probability);
}

void NavigationFilter::add_accel(std::int64_t t_ns, const Eigen::Vector3d& f_B_m_s2, const Eigen::Quaterniond& q_W_B,
                                 const Eigen::Matrix3d& rotation_cov_W_rad2) {
  add_accel(t_ns, f_B_m_s2, q_W_B, rotation_cov_W_rad2, Eigen::Vector3d::Zero());
}

void NavigationFilter::add_accel(std::int64_t t_ns, const Eigen::Vector3d& f_B_m_s2, const Eigen::Quaterniond& q_W_B,
                                 const Eigen::Matrix3d& rotation_cov_W_rad2, const Eigen::Vector3d& forward_B) {
  const double qn = q_W_B.norm();
  // 1000 m/s² is beyond any accelerometer's range: such a value is corrupt.
  if (!f_B_m_s2.allFinite() || f_B_m_s2.norm() > 1000.0 || !q_W_B.coeffs().allFinite() || !(qn > 0.5 && qn < 2.0) ||
      !rotation_cov_W_rad2.allFinite()) {
    ++warnings_.inputs_invalid;
    return;
  }
  if (!inputs_.empty() && t_ns <= inputs_.back().t_ns) {
    ++warnings_.inputs_out_of_order;
    return;
  }
  Input in;
  in.t_ns = t_ns;
  in.R_W_B = q_W_B.normalized().toRotationMatrix();
  const Eigen::Vector3d f_W = in.R_W_B * f_B_m_s2;
  in.a_W = f_W - Eigen::Vector3d(0, 0, options_.gravity_m_s2);
  // δa_W = -[f_W]x δθ_W for a world-frame attitude error δθ_W; its white-noise equivalent for a
  // correlation time τ is 2 τ J Σ Jᵀ (see the header).
  const Eigen::Matrix3d J = base::core::skew(f_W);
  const Eigen::Matrix3d cov = 0.5 * (rotation_cov_W_rad2 + rotation_cov_W_rad2.transpose());
  const double n2 = options_.accel_noise_density_m_s2_rt_hz * options_.accel_noise_density_m_s2_rt_hz;
  in.psd_W = n2 * Eigen::Matrix3d::Identity() + 2.0 * options_.attitude_error_correlation_s * J * cov * J.transpose();
  const double fn = forward_B.norm();
  in.forward_B = forward_B.allFinite() && fn > 0.5 ? Eigen::Vector3d(forward_B / fn) : Eigen::Vector3d::Zero();
  inputs_.push_back(in);
  ++input_seq_;
  advance();
  trim();
}

NavigationFilter::FixStatus NavigationFilter::add_fix(const PositionFix& fix) {
  const bool valid = positive_definite(fix.cov_p_m2) && fix.p_W_m.allFinite() &&
                     (!fix.v_W_m_s || (fix.v_W_m_s->allFinite() && positive_definite(fix.cov_v_m2_s2)));
  if (!valid) {
    ++warnings_.fixes_invalid;
    return FixStatus::rejected_invalid;
  }
  if (!records_.empty() && fix.t_ns < records_.front().t_ns && trimmed_) {
    ++warnings_.fixes_too_old;
    return FixStatus::rejected_too_old;
  }
  if (records_.empty() && !inputs_.empty() && fix.t_ns < inputs_.front().t_ns - options_.max_input_gap_ns) {
    ++warnings_.fixes_too_old;
    return FixStatus::rejected_too_old;
  }
  Fix f{fix, fix_seq_++};
  f.fix.cov_p_m2 = floored(fix.cov_p_m2, options_.min_position_sigma_m);
  if (f.fix.v_W_m_s) f.fix.cov_v_m2_s2 = floored(fix.cov_v_m2_s2, options_.min_velocity_sigma_m_s);
  const auto pos = std::upper_bound(fixes_.begin(), fixes_.end(), f, [](const Fix& a, const Fix& b) {
    return a.fix.t_ns < b.fix.t_ns || (a.fix.t_ns == b.fix.t_ns && a.seq < b.seq);
  });
  fixes_.insert(pos, f);

  // A fix behind the newest state: rewind to the last state before it and re-run the inputs.
  if (!records_.empty()) {
    const Record& last = records_.back();
    const bool behind = fix.t_ns < last.t_ns || (fix.t_ns == last.t_ns && last.kind == 1 && last.seq > f.seq);
    if (behind) {
      ++counters_.fixes_late;
      rewind_before(fix.t_ns, 1, f.seq);
    }
  }
  advance();
  trim();
  const bool done = !records_.empty() &&
                    (records_.back().t_ns > fix.t_ns ||
                     (records_.back().t_ns == fix.t_ns && records_.back().kind == 1 && records_.back().seq >= f.seq));
  return done ? FixStatus::processed : FixStatus::pending;
}

void NavigationFilter::rewind_before(std::int64_t t_ns, std::uint8_t kind, std::uint64_t seq) {
  auto before = [&](const Record& r) {
    return r.t_ns < t_ns || (r.t_ns == t_ns && (r.kind < kind || (r.kind == kind && r.seq < seq)));
  };
  while (!records_.empty() && !before(records_.back())) {
    count(records_.back(), -1);
    records_.pop_back();
    ++counters_.reprocessed_steps;
  }
}

void NavigationFilter::count(const Record& r, int sign) {
  auto bump = [sign](std::uint64_t& c) { c = sign > 0 ? c + 1 : c - 1; };
  switch (r.verdict) {
    case Verdict::initialised:
    case Verdict::accepted: bump(counters_.fixes_accepted); break;
    case Verdict::rejected: bump(warnings_.fixes_rejected); break;
    case Verdict::reanchored:
      bump(warnings_.fixes_reanchored);
      bump(counters_.fixes_accepted);
      break;
    case Verdict::none: break;
  }
  if (r.gap) bump(warnings_.input_gaps);
  if (r.repaired) bump(warnings_.covariance_repairs);
}

void NavigationFilter::repair(Record& r, const Record& previous) const {
  if (r.x.allFinite() && r.P.allFinite()) return;
  // Inputs are bounded, so this needs arithmetic overflow; restart from the last good state with
  // the prior covariance rather than let NaN reach a pose.
  r.x = previous.x;
  r.P = Mat9::Zero();
  const Eigen::Matrix3d Ppp = previous.P.block<3, 3>(0, 0);
  r.P.block<3, 3>(0, 0) = Ppp.allFinite() ? Ppp : Eigen::Matrix3d(Eigen::Matrix3d::Identity() * 1e6);
  r.P.block<3, 3>(3, 3) = Eigen::Matrix3d::Identity() * options_.initial_velocity_sigma_m_s * options_.initial_velocity_sigma_m_s;
  r.P.block<3, 3>(6, 6) =
      Eigen::Matrix3d::Identity() * options_.initial_accel_bias_sigma_m_s2 * options_.initial_accel_bias_sigma_m_s2;
  r.x_prior = r.x;
  r.P_prior = r.P;
  r.chain_break = true;
  r.repaired = true;
}

void NavigationFilter::initialise_from(const Fix& f) {
  Record r{};
  r.t_ns = f.fix.t_ns;
  r.kind = 1;
  r.seq = f.seq;
  r.x.setZero();
  r.x.segment<3>(0) = f.fix.p_W_m;
  r.P.setZero();
  r.P.block<3, 3>(0, 0) = f.fix.cov_p_m2;
  if (f.fix.v_W_m_s) {
    r.x.segment<3>(3) = *f.fix.v_W_m_s;
    r.P.block<3, 3>(3, 3) = f.fix.cov_v_m2_s2;
  } else {
    r.P.block<3, 3>(3, 3) = Eigen::Matrix3d::Identity() * options_.initial_velocity_sigma_m_s * options_.initial_velocity_sigma_m_s;
  }
  r.P.block<3, 3>(6, 6) =
      Eigen::Matrix3d::Identity() * options_.initial_accel_bias_sigma_m_s2 * options_.initial_accel_bias_sigma_m_s2;
  r.x_prior = r.x;
  r.P_prior = r.P;
  r.B_dt.setZero();
  r.dt_s = 0.0;
  r.v_decay = 1.0;
  r.verdict = Verdict::initialised;
  r.chain_break = true;
  r.gap = false;
  r.repaired = false;
  r.consecutive_rejections = 0;
  r.last_accepted_ns = r.t_ns;
  r.gnss_consider = options_.gnss_correlated_fraction * f.fix.cov_p_m2;
  r.last_nhc_ns = r.t_ns;
  records_.push_back(r);
  count(r, +1);
}

Eigen::Vector3d NavigationFilter::accel_at(std::int64_t t_ns, std::size_t upper) const {
  const Input& hi = inputs_[upper];
  if (upper > 0) {
    const Input& lo = inputs_[upper - 1];
    if (hi.t_ns - lo.t_ns <= options_.max_input_gap_ns && t_ns >= lo.t_ns) {
      const double w = static_cast<double>(t_ns - lo.t_ns) / static_cast<double>(hi.t_ns - lo.t_ns);
      return lo.a_W + w * (hi.a_W - lo.a_W);
    }
  }
  return hi.a_W;
}

NavigationFilter::Mat9 NavigationFilter::transition(const Record& r) const {
  Mat9 F = Mat9::Identity();
  F.block<3, 3>(0, 3) = Eigen::Matrix3d::Identity() * r.dt_s;
  F.block<3, 3>(3, 3) = Eigen::Matrix3d::Identity() * r.v_decay;
  F.block<3, 3>(0, 6) = 0.5 * r.B_dt * r.dt_s;
  F.block<3, 3>(3, 6) = r.B_dt;
  return F;
}

NavigationFilter::Record NavigationFilter::propagate(const Record& from, std::int64_t t_ns, std::size_t upper) const {
  const Input& hi = inputs_[upper];
  const bool interval_ok = upper > 0 && hi.t_ns - inputs_[upper - 1].t_ns <= options_.max_input_gap_ns &&
                           from.t_ns >= inputs_[upper - 1].t_ns;
  const bool gap = !interval_ok && (t_ns - from.t_ns) > options_.max_input_gap_ns;
  const double dt = static_cast<double>(t_ns - from.t_ns) / kNsPerS;

  Record r{};
  r.t_ns = t_ns;
  r.dt_s = dt;
  r.gap = gap;
  r.verdict = Verdict::none;
  r.chain_break = false;
  r.repaired = false;
  r.consecutive_rejections = from.consecutive_rejections;
  r.last_accepted_ns = from.last_accepted_ns;
  r.gnss_consider = from.gnss_consider;
  r.last_nhc_ns = from.last_nhc_ns;
  r.v_decay = 1.0;
  if (options_.dead_reckoning_velocity_tau_s > 0.0 &&
      static_cast<double>(t_ns - from.last_accepted_ns) / kNsPerS > options_.outage_s) {
    r.v_decay = std::exp(-dt / options_.dead_reckoning_velocity_tau_s);
  }

  Eigen::Vector3d a_mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d psd;
  if (gap) {
    // Nothing measured the motion across the gap: integrate no acceleration, and let velocity
    // uncertainty grow like an unknown acceleration of gap_accel_sigma over the whole gap.
    r.B_dt.setZero();
    psd = Eigen::Matrix3d::Identity() * options_.gap_accel_sigma_m_s2 * options_.gap_accel_sigma_m_s2 * dt;
  } else {
    a_mean = 0.5 * (accel_at(from.t_ns, upper) + accel_at(t_ns, upper));
    r.B_dt = -hi.R_W_B * dt;
    psd = hi.psd_W;
  }

  const Mat9 F = transition(r);
  const Eigen::Vector3d p = from.x.segment<3>(0), v = from.x.segment<3>(3), b = from.x.segment<3>(6);
  // a_W = R (f - b) - g: the bias enters through -R b (the B_dt block of F).
  const Eigen::Vector3d a = gap ? a_mean : Eigen::Vector3d(a_mean - hi.R_W_B * b);
  r.x_prior.segment<3>(0) = p + v * dt + 0.5 * a * dt * dt;
  r.x_prior.segment<3>(3) = r.v_decay * v + a * dt;
  r.x_prior.segment<3>(6) = b;

  Mat9 Q = Mat9::Zero();
  Q.block<3, 3>(0, 0) = psd * (dt * dt * dt / 3.0);
  Q.block<3, 3>(0, 3) = psd * (dt * dt / 2.0);
  Q.block<3, 3>(3, 0) = psd * (dt * dt / 2.0);
  Q.block<3, 3>(3, 3) = psd * dt;
  Q.block<3, 3>(6, 6) = Eigen::Matrix3d::Identity() * options_.accel_bias_walk_m_s3_rt_hz *
                        options_.accel_bias_walk_m_s3_rt_hz * dt;
  r.P_prior = F * from.P * F.transpose() + Q;
  r.P_prior = 0.5 * (r.P_prior + r.P_prior.transpose());
  r.x = r.x_prior;
  r.P = r.P_prior;
  return r;
}

void NavigationFilter::apply_fix(Record& r, const Fix& f) {
  const bool with_v = f.fix.v_W_m_s.has_value();
  const int m = with_v ? 6 : 3;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m, 9);
  Eigen::VectorXd z(m);
  Eigen::MatrixXd Rm = Eigen::MatrixXd::Zero(m, m);
  H.block<3, 3>(0, 0).setIdentity();
  z.head<3>() = f.fix.p_W_m;
  Rm.block<3, 3>(0, 0) = f.fix.cov_p_m2;
  if (with_v) {
    H.block<3, 3>(3, 3).setIdentity();
    z.tail<3>() = *f.fix.v_W_m_s;
    Rm.block<3, 3>(3, 3) = f.fix.cov_v_m2_s2;
  }
  const Eigen::VectorXd y = z - H * r.x;
  const Eigen::MatrixXd S = H * r.P * H.transpose() + Rm;
  const Eigen::LLT<Eigen::MatrixXd> llt(S);
  const double d2 = llt.info() == Eigen::Success ? y.dot(llt.solve(y)) : std::numeric_limits<double>::infinity();
  const double gate = with_v ? gate_pos_vel_ : gate_pos_;

  if (!(d2 <= gate)) {
    if (r.consecutive_rejections < options_.max_consecutive_rejections) {
      ++r.consecutive_rejections;
      r.verdict = Verdict::rejected;
      return;
    }
    // Re-anchor: the filter has rejected every fix for a while, so it is the filter that is wrong.
    r.x.segment<3>(0) = f.fix.p_W_m;
    r.P.block<3, 9>(0, 0).setZero();
    r.P.block<9, 3>(0, 0).setZero();
    r.P.block<3, 3>(0, 0) = f.fix.cov_p_m2;
    if (with_v) {
      r.x.segment<3>(3) = *f.fix.v_W_m_s;
      r.P.block<3, 9>(3, 0).setZero();
      r.P.block<9, 3>(0, 3).setZero();
      r.P.block<3, 3>(3, 3) = f.fix.cov_v_m2_s2;
    }
    r.verdict = Verdict::reanchored;
    r.chain_break = true;
    r.consecutive_rejections = 0;
    r.last_accepted_ns = r.t_ns;
    r.gnss_consider = options_.gnss_correlated_fraction * f.fix.cov_p_m2;
    return;
  }
  // Joseph form: stays symmetric positive semi-definite under rounding.
  const Eigen::MatrixXd K = llt.solve(H * r.P).transpose();
  r.x += K * y;
  const Mat9 IKH = Mat9::Identity() - K * H;
  r.P = IKH * r.P * IKH.transpose() + K * Rm * K.transpose();
  r.P = 0.5 * (r.P + r.P.transpose());
  r.verdict = Verdict::accepted;
  r.consecutive_rejections = 0;
  r.last_accepted_ns = r.t_ns;
  r.gnss_consider = options_.gnss_correlated_fraction * f.fix.cov_p_m2;
}

void NavigationFilter::apply_nonholonomic(Record& r, const Input& in) const {
  if (in.forward_B.isZero() || static_cast<double>(r.t_ns - r.last_nhc_ns) / kNsPerS < options_.nonholonomic_interval_s)
    return;
  r.last_nhc_ns = r.t_ns;
  // Two body axes across the forward one; their velocity components are measured as zero.
  const Eigen::Vector3d f = in.forward_B;
  const Eigen::Vector3d a = std::abs(f.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d e1 = f.cross(a).normalized();
  const Eigen::Vector3d e2 = f.cross(e1);
  const double speed = r.x.segment<3>(3).norm();
  const double sigma = options_.nonholonomic_sigma_m_s + options_.nonholonomic_relative_sigma * speed;
  const double gate = gate_1_;
  for (const Eigen::Vector3d& e : {e1, e2}) {
    const Eigen::Vector3d h = in.R_W_B * e;  // velocity along the body axis e: hᵀ v_W
    const double y = -h.dot(r.x.segment<3>(3));
    const Eigen::Matrix<double, 9, 1> Ph = r.P.middleCols<3>(3) * h;
    const double s = h.dot(Ph.segment<3>(3)) + sigma * sigma;
    if (!(s > 0.0) || y * y > gate * s) continue;  // a turn the constraint does not fit: skip
    const Eigen::Matrix<double, 9, 1> k = Ph / s;
    r.x += k * y;
    r.P -= k * Ph.transpose();
    r.P = 0.5 * (r.P + r.P.transpose());
  }
}

void NavigationFilter::advance() {
  if (records_.empty()) {
    if (fixes_.empty()) return;
    initialise_from(fixes_.front());
  }
  auto fix_after = [](const Fix& f, const Record& r) {
    return f.fix.t_ns > r.t_ns || (f.fix.t_ns == r.t_ns && (r.kind == 0 || f.seq > r.seq));
  };
  for (;;) {
    const Record& last = records_.back();
    const auto next_input = std::upper_bound(inputs_.begin(), inputs_.end(), last.t_ns,
                                             [](std::int64_t t, const Input& in) { return t < in.t_ns; });
    auto next_fix = std::lower_bound(fixes_.begin(), fixes_.end(), last.t_ns,
                                     [](const Fix& f, std::int64_t t) { return f.fix.t_ns < t; });
    while (next_fix != fixes_.end() && !fix_after(*next_fix, last)) ++next_fix;

    const bool have_input = next_input != inputs_.end();
    const bool have_fix = next_fix != fixes_.end();
    // An input at the fix's time comes first (kind 0 before kind 1).
    const bool take_fix = have_fix && (!have_input || next_fix->fix.t_ns < next_input->t_ns);
    if (take_fix) {
      // The acceleration at the fix time needs the input after it; an input at exactly the fix
      // time was processed before it (the last record then has the fix's time).
      const auto upper = std::lower_bound(inputs_.begin(), inputs_.end(), next_fix->fix.t_ns,
                                          [](const Input& in, std::int64_t t) { return in.t_ns < t; });
      if (upper == inputs_.end()) return;  // pending until the inputs pass it
      Record r = propagate(last, next_fix->fix.t_ns, static_cast<std::size_t>(upper - inputs_.begin()));
      r.kind = 1;
      r.seq = next_fix->seq;
      apply_fix(r, *next_fix);
      repair(r, last);
      records_.push_back(r);
      count(records_.back(), +1);
    } else if (have_input) {
      const std::size_t u = static_cast<std::size_t>(next_input - inputs_.begin());
      Record r = propagate(last, next_input->t_ns, u);
      r.kind = 0;
      r.seq = input_seq_ - (inputs_.size() - u);
      apply_nonholonomic(r, inputs_[u]);
      repair(r, last);
      records_.push_back(r);
      count(records_.back(), +1);
    } else {
      return;
    }
  }
}

void NavigationFilter::trim() {
  if (options_.keep_full_history) return;
  const std::int64_t newest = !records_.empty() ? records_.back().t_ns : (inputs_.empty() ? 0 : inputs_.back().t_ns);
  const std::int64_t cutoff = newest - options_.history_ns;
  // Keep one record at or before the cutoff, so states are available over the whole history.
  while (records_.size() > 1 && records_[1].t_ns <= cutoff) {
    records_.pop_front();
    trimmed_ = true;
  }
  const std::int64_t keep_from = records_.empty() ? cutoff : records_.front().t_ns;
  // Keep the input before the oldest record: it brackets the first step of any re-run.
  while (inputs_.size() > 1 && inputs_[1].t_ns <= keep_from) inputs_.pop_front();
  if (!records_.empty()) {
    while (!fixes_.empty() && fixes_.front().fix.t_ns < records_.front().t_ns) fixes_.pop_front();
  }
}

NavState NavigationFilter::to_state(const Record& r) {
  NavState s;
  s.t_ns = r.t_ns;
  s.p_W_m = r.x.segment<3>(0);
  s.v_W_m_s = r.x.segment<3>(3);
  s.accel_bias_B_m_s2 = r.x.segment<3>(6);
  s.P = r.P;
  s.P.block<3, 3>(0, 0) += r.gnss_consider;
  return s;
}

std::optional<NavState> NavigationFilter::current() const {
  if (records_.empty()) return std::nullopt;
  return to_state(records_.back());
}

std::optional<std::int64_t> NavigationFilter::oldest_state_ns() const {
  if (records_.empty()) return std::nullopt;
  return records_.front().t_ns;
}

std::optional<std::int64_t> NavigationFilter::newest_state_ns() const {
  if (records_.empty()) return std::nullopt;
  return records_.back().t_ns;
}

std::optional<NavState> NavigationFilter::state_at(std::int64_t t_ns) const {
  if (records_.empty() || t_ns < records_.front().t_ns || t_ns > records_.back().t_ns) return std::nullopt;
  const auto hi = std::upper_bound(records_.begin(), records_.end(), t_ns,
                                   [](std::int64_t t, const Record& r) { return t < r.t_ns; });
  if (hi == records_.end()) return to_state(records_.back());
  if (hi == records_.begin()) return to_state(records_.front());
  return interpolate(to_state(*(hi - 1)), to_state(*hi), t_ns);
}

std::vector<NavState> NavigationFilter::filtered_states() const {
  std::vector<NavState> out;
  out.reserve(records_.size());
  for (const Record& r : records_) out.push_back(to_state(r));
  return out;
}

std::vector<NavState> NavigationFilter::smooth() const {
  std::vector<NavState> out = filtered_states();
  if (out.size() < 2) return out;
  Vec9 xs = records_.back().x;
  Mat9 Ps = records_.back().P;
  for (std::size_t k = records_.size() - 1; k-- > 0;) {
    const Record& r = records_[k];
    const Record& next = records_[k + 1];
    if (next.chain_break) {
      // A re-anchor is no Bayesian update: nothing flows back across it.
      xs = r.x;
      Ps = r.P;
    } else {
      const Mat9 F = transition(next);
      // C = P_k Fᵀ P_prior⁻¹, computed as (P_prior⁻¹ F P_k)ᵀ with both P symmetric.
      const Eigen::LDLT<Mat9> ldlt(next.P_prior);
      const Mat9 C = ldlt.solve(F * r.P).transpose();
      xs = r.x + C * (xs - next.x_prior);
      Ps = r.P + C * (Ps - next.P_prior) * C.transpose();
      Ps = 0.5 * (Ps + Ps.transpose());
    }
    NavState& s = out[k];
    s.p_W_m = xs.segment<3>(0);
    s.v_W_m_s = xs.segment<3>(3);
    s.accel_bias_B_m_s2 = xs.segment<3>(6);
    s.P = Ps;
    s.P.block<3, 3>(0, 0) += r.gnss_consider;
  }
  return out;
}

} // namespace ave::fusion::navigation
