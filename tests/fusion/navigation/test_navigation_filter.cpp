#include "fusion/navigation/navigation_filter.hpp"

#include "ave/base/core/error.hpp"
#include "nav_sim.hpp"

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

namespace ave::fusion {
namespace {

using test::kS;
using test::SimEvent;
using test::SimOptions;

struct Errors {
  double rms_m = 0.0;
  double horizontal_rms_m = 0.0;
  double max_m = 0.0;
  double mean_nees = 0.0;       // mean of dᵀ P⁻¹ d over the states: 3 for a consistent filter
};

Errors position_errors(const std::vector<navigation::NavState>& states, const test::Trajectory& tr, double from_s) {
  Errors e;
  double sum2 = 0.0, sum2_h = 0.0;
  std::size_t n = 0;
  for (const navigation::NavState& s : states) {
    const double t = static_cast<double>(s.t_ns) * 1e-9;
    if (t < from_s) continue;
    const Eigen::Vector3d d = s.p_W_m - tr.p(t);
    sum2 += d.squaredNorm();
    sum2_h += d.head<2>().squaredNorm();
    e.max_m = std::max(e.max_m, d.norm());
    e.mean_nees += d.dot(s.P.block<3, 3>(0, 0).ldlt().solve(d));
    ++n;
  }
  e.rms_m = std::sqrt(sum2 / static_cast<double>(n));
  e.horizontal_rms_m = std::sqrt(sum2_h / static_cast<double>(n));
  e.mean_nees /= static_cast<double>(n);
  return e;
}

// Horizontal RMS error of the raw fixes from `from_s` on (2√2 m expected for 2 m per axis).
double raw_fix_horizontal_rms(const std::vector<SimEvent>& events, const test::Trajectory& tr, double from_s) {
  double sum2 = 0.0;
  std::size_t n = 0;
  for (const SimEvent& e : events) {
    const double t = static_cast<double>(e.t_ns) * 1e-9;
    if (!e.is_fix || t < from_s) continue;
    sum2 += (e.fix.p_W_m - tr.p(t)).head<2>().squaredNorm();
    ++n;
  }
  return std::sqrt(sum2 / static_cast<double>(n));
}

navigation::NavigationOptions full_history() {
  navigation::NavigationOptions o;
  o.keep_full_history = true;
  o.gnss_correlated_fraction = 0.0;  // nav_sim's fixes are white: nothing correlated to carry
  return o;
}

TEST(ChiSquare, KnownQuantiles) {
  EXPECT_NEAR(navigation::chi_square_quantile(1, 0.95), 3.841459, 1e-5);
  EXPECT_NEAR(navigation::chi_square_quantile(3, 0.95), 7.814728, 1e-5);
  EXPECT_NEAR(navigation::chi_square_quantile(3, 0.9999), 21.10751, 1e-4);
  EXPECT_NEAR(navigation::chi_square_quantile(6, 0.9999), 27.85634, 1e-4);
  EXPECT_NEAR(navigation::chi_square_quantile(2, 0.99), -2.0 * std::log(0.01), 1e-9);
  EXPECT_THROW(navigation::chi_square_quantile(0, 0.5), std::invalid_argument);
  EXPECT_THROW(navigation::chi_square_quantile(3, 1.0), std::invalid_argument);
}

TEST(NavigationOptions, RoundTripAndErrors) {
  navigation::NavigationOptions o;
  o.accel_noise_density_m_s2_rt_hz = 0.0123;
  o.keep_full_history = true;
  o.max_consecutive_rejections = 9;
  const navigation::NavigationOptions p = navigation::NavigationOptions::parse(o.to_string());
  EXPECT_EQ(p.to_string(), o.to_string());
  EXPECT_EQ(p.accel_noise_density_m_s2_rt_hz, o.accel_noise_density_m_s2_rt_hz);
  EXPECT_THROW(navigation::NavigationOptions::parse("gate_probability=1.5\n"), base::core::InputError);
  EXPECT_THROW(navigation::NavigationOptions::parse("no_such_key=1\n"), base::core::InputError);
  navigation::NavigationOptions bad;
  bad.history_ns = 0;
  EXPECT_THROW(navigation::NavigationFilter{bad}, std::invalid_argument);
}

TEST(NavState, HermiteInterpolationIsExactForConstantAcceleration) {
  const Eigen::Vector3d p0(1, 2, 3), v0(4, -5, 6), a(0.7, -0.2, 1.1);
  auto state = [&](double t) {
    navigation::NavState s;
    s.t_ns = test::to_ns(t);
    s.p_W_m = p0 + v0 * t + 0.5 * a * t * t;
    s.v_W_m_s = v0 + a * t;
    return s;
  };
  const navigation::NavState s0 = state(2.0), s1 = state(2.5);
  for (double t : {2.0, 2.1, 2.25, 2.4999, 2.5}) {
    const navigation::NavState m = navigation::interpolate(s0, s1, test::to_ns(t));
    EXPECT_LT((m.p_W_m - state(t).p_W_m).norm(), 1e-12);
    EXPECT_LT((m.v_W_m_s - state(t).v_W_m_s).norm(), 1e-12);
  }
}

// Bound: with little process noise the filter's estimate at time t is close to the end point of
// a least-squares quadratic (position, velocity, constant acceleration bias) through the n fixes
// so far, whose variance is ~9σ²/n per axis; averaged over n = 20..60 that is 0.25σ², i.e. a
// horizontal RMS of about 0.5 of the fixes' own (2√2 m). 0.7 leaves margin; the 3-sigma
// consistency checks that the reported covariance matches.
TEST(NavigationFilter, ConstantVelocity) {
  const auto tr = test::constant_velocity({100, -50, 20}, {10, 5, 0.5});
  const auto events = test::simulate(tr, SimOptions{});
  navigation::NavigationFilter nav(full_history());
  for (const SimEvent& e : events) test::feed(nav, e);
  const Errors e = position_errors(nav.filtered_states(), tr, 20.0);
  EXPECT_LT(e.horizontal_rms_m, 0.7 * raw_fix_horizontal_rms(events, tr, 20.0));
  // Consistency: the mean NEES is 3 for a filter whose covariance matches its errors (errors
  // are correlated in time, so one run's mean scatters; [1, 6] catches a factor-2 mismatch).
  EXPECT_GT(e.mean_nees, 1.0);
  EXPECT_LT(e.mean_nees, 6.0);
  const navigation::NavState last = *nav.current();
  EXPECT_LT((last.v_W_m_s - tr.v(60.0)).norm(), 0.3);
  EXPECT_EQ(nav.counters().fixes_accepted, 61u);
  EXPECT_EQ(nav.warnings().total(), 0u);
}

TEST(NavigationFilter, Circle) {
  const auto tr = test::circle(50.0, 5.0);
  SimOptions o;
  o.duration_s = 120.0;
  const auto events = test::simulate(tr, o);
  navigation::NavigationFilter nav(full_history());
  for (const SimEvent& e : events) test::feed(nav, e);
  const Errors e = position_errors(nav.filtered_states(), tr, 20.0);
  EXPECT_LT(e.horizontal_rms_m, 0.7 * raw_fix_horizontal_rms(events, tr, 20.0));
  // Consistency: the mean NEES is 3 for a filter whose covariance matches its errors (errors
  // are correlated in time, so one run's mean scatters; [1, 6] catches a factor-2 mismatch).
  EXPECT_GT(e.mean_nees, 1.0);
  EXPECT_LT(e.mean_nees, 6.0);
  // The turning body makes the horizontal bias observable.
  EXPECT_LT((nav.current()->accel_bias_B_m_s2 - o.accel_bias_B).head<2>().norm(), 0.02);
}

// 30 s without fixes: dead reckoning on the estimated bias. Expected drift: a residual bias of
// ~5 mm/s² gives 0.5·b·t² ≈ 2 m, a velocity error of ~0.1 m/s another 3 m, the accelerometer
// noise N·t^1.5/√3 ≈ 1.9 m; 10 m bounds the error, and the filter must know it (3 sigma).
TEST(NavigationFilter, OutageDeadReckoningErrorBounded) {
  const auto tr = test::circle(50.0, 5.0);
  SimOptions o;
  o.duration_s = 120.0;
  o.outage_from_s = 60.0;
  o.outage_to_s = 90.0;
  navigation::NavigationFilter nav(full_history());
  double sigma_at_start = 0.0, last_sigma = 0.0;
  bool monotone = true;
  for (const SimEvent& e : test::simulate(tr, o)) {
    test::feed(nav, e);
    if (e.is_fix) continue;
    const double t = static_cast<double>(e.t_ns) * 1e-9;
    const navigation::NavState s = *nav.current();
    const double sigma = std::sqrt(s.P(0, 0) + s.P(1, 1));
    if (t >= 60.0 && t < 90.0) {
      if (sigma_at_start == 0.0) sigma_at_start = sigma;
      monotone = monotone && sigma >= last_sigma;
    }
    last_sigma = sigma;
    if (std::abs(t - 89.99) < 1e-6) {
      const Eigen::Vector3d err = s.p_W_m - tr.p(t);
      EXPECT_LT(err.head<2>().norm(), 10.0);
      EXPECT_LT(err.head<2>().norm(), 3.0 * sigma);
      EXPECT_GT(sigma, 3.0 * sigma_at_start);  // the covariance grew through the outage
    }
  }
  EXPECT_TRUE(monotone);
  const Errors after = position_errors(nav.filtered_states(), tr, 100.0);
  EXPECT_LT(after.rms_m, 1.5);  // recovered once fixes return
}

TEST(NavigationFilter, VelocityDampingBoundsDriftOfAStationaryDevice) {
  const auto tr = test::constant_velocity({0, 0, 0}, {0, 0, 0});
  SimOptions o;
  o.duration_s = 120.0;
  o.outage_from_s = 20.0;
  o.outage_to_s = 1e9;
  o.accel_bias_B = {0.05, 0.05, 0.0};  // unobservable without rotation: a drift source
  navigation::NavigationOptions damped = full_history();
  damped.dead_reckoning_velocity_tau_s = 2.0;
  navigation::NavigationFilter a(full_history()), b(damped);
  for (const SimEvent& e : test::simulate(tr, o)) {
    test::feed(a, e);
    test::feed(b, e);
  }
  const double drift_free = a.current()->p_W_m.head<2>().norm();
  const double drift_damped = b.current()->p_W_m.head<2>().norm();
  EXPECT_GT(drift_free, 20.0);
  EXPECT_LT(drift_damped, 0.25 * drift_free);
}

// A rejected fix leaves no trace: the state equals that of a filter that never saw it.
TEST(NavigationFilter, OutlierFixIsRejected) {
  const auto tr = test::constant_velocity({0, 0, 0}, {3, 0, 0});
  auto events = test::simulate(tr, SimOptions{});
  std::vector<SimEvent> without;
  int outliers = 0;
  for (SimEvent& e : events) {
    if (e.is_fix && e.t_ns == 30 * kS) {
      e.fix.p_W_m.x() += 80.0;
      ++outliers;
      continue;
    }
    without.push_back(e);
  }
  ASSERT_EQ(outliers, 1);
  navigation::NavigationFilter nav(full_history()), clean(full_history());
  for (const SimEvent& e : events) test::feed(nav, e);
  for (const SimEvent& e : without) test::feed(clean, e);
  EXPECT_EQ(nav.warnings().fixes_rejected, 1u);
  EXPECT_EQ(nav.counters().fixes_accepted, 60u);
  const navigation::NavState a = *nav.current(), b = *clean.current();
  EXPECT_EQ(std::memcmp(a.p_W_m.data(), b.p_W_m.data(), sizeof(double) * 3), 0);
  EXPECT_EQ(std::memcmp(a.P.data(), b.P.data(), sizeof(double) * 81), 0);
}

// The filter drifted (or the receiver was wrong for long): consecutive rejections end in a
// counted re-anchor instead of rejecting the truth forever.
TEST(NavigationFilter, ReanchorsAfterConsecutiveRejections) {
  const auto tr = test::constant_velocity({0, 0, 0}, {3, 0, 0});
  auto events = test::simulate(tr, SimOptions{});
  for (SimEvent& e : events) {
    if (e.is_fix && e.t_ns >= 30 * kS) e.fix.p_W_m.y() += 500.0;  // the truth "teleports"
  }
  navigation::NavigationFilter nav(full_history());
  for (const SimEvent& e : events) test::feed(nav, e);
  EXPECT_EQ(nav.warnings().fixes_rejected, 5u);  // max_consecutive_rejections
  EXPECT_EQ(nav.warnings().fixes_reanchored, 1u);
  EXPECT_NEAR(nav.current()->p_W_m.y(), 500.0, 5.0);
  for (const navigation::NavState& s : nav.smooth()) EXPECT_TRUE(s.p_W_m.allFinite() && s.P.allFinite());
}

// Every fix arrives 0.7 s late: the filter re-runs from its history and ends bit-identical to a
// filter that got the fixes on time.
TEST(NavigationFilter, LateFixesAreCompensatedExactly) {
  const auto tr = test::circle(50.0, 5.0);
  const auto events = test::simulate(tr, SimOptions{});
  navigation::NavigationFilter on_time, late;
  std::vector<navigation::PositionFix> waiting;
  for (const SimEvent& e : events) {
    test::feed(on_time, e);
    if (e.is_fix) {
      waiting.push_back(e.fix);
      continue;
    }
    late.add_accel(e.t_ns, e.f_B, e.q, test::kAttitudeCov);
    while (!waiting.empty() && waiting.front().t_ns + 700'000'000 <= e.t_ns) {
      EXPECT_EQ(late.add_fix(waiting.front()), navigation::NavigationFilter::FixStatus::processed);
      waiting.erase(waiting.begin());
    }
  }
  for (const navigation::PositionFix& f : waiting) late.add_fix(f);
  const navigation::NavState a = *on_time.current(), b = *late.current();
  EXPECT_EQ(a.t_ns, b.t_ns);
  EXPECT_EQ(std::memcmp(a.p_W_m.data(), b.p_W_m.data(), sizeof(double) * 3), 0);
  EXPECT_EQ(std::memcmp(a.P.data(), b.P.data(), sizeof(double) * 81), 0);
  EXPECT_GE(late.counters().fixes_late, 59u);
  EXPECT_GT(late.counters().reprocessed_steps, 59u * 60u);
  EXPECT_EQ(late.counters().fixes_accepted, on_time.counters().fixes_accepted);
}

TEST(NavigationFilter, FixAheadOfInputsWaits) {
  navigation::NavigationFilter nav;
  for (int k = 0; k <= 10; ++k) {
    nav.add_accel(k * 10'000'000, Eigen::Vector3d(0, 0, 9.80665), Eigen::Quaterniond::Identity(), test::kAttitudeCov);
  }
  navigation::PositionFix f;
  f.t_ns = 0;
  EXPECT_EQ(nav.add_fix(f), navigation::NavigationFilter::FixStatus::processed);  // initialises
  f.t_ns = 250'000'000;
  f.p_W_m = {0.1, 0, 0};
  EXPECT_EQ(nav.add_fix(f), navigation::NavigationFilter::FixStatus::pending);
  EXPECT_EQ(nav.counters().fixes_accepted, 1u);
  for (int k = 11; k <= 30; ++k) {
    nav.add_accel(k * 10'000'000, Eigen::Vector3d(0, 0, 9.80665), Eigen::Quaterniond::Identity(), test::kAttitudeCov);
  }
  EXPECT_EQ(nav.counters().fixes_accepted, 2u);
  EXPECT_TRUE(nav.state_at(250'000'000).has_value());
  EXPECT_FALSE(nav.state_at(310'000'000).has_value());
}

TEST(NavigationFilter, BadInputsAreCountedNeverNaN) {
  navigation::NavigationFilter nav;
  const Eigen::Vector3d g(0, 0, 9.80665);
  nav.add_accel(0, g, Eigen::Quaterniond::Identity(), test::kAttitudeCov);
  nav.add_accel(10'000'000, Eigen::Vector3d(NAN, 0, 0), Eigen::Quaterniond::Identity(), test::kAttitudeCov);
  nav.add_accel(20'000'000, g, Eigen::Quaterniond(0, 0, 0, 0), test::kAttitudeCov);
  nav.add_accel(30'000'000, Eigen::Vector3d(1e6, 0, 0), Eigen::Quaterniond::Identity(), test::kAttitudeCov);
  nav.add_accel(0, g, Eigen::Quaterniond::Identity(), test::kAttitudeCov);  // not newer
  EXPECT_EQ(nav.warnings().inputs_invalid, 3u);
  EXPECT_EQ(nav.warnings().inputs_out_of_order, 1u);
  navigation::PositionFix f;
  f.cov_p_m2 = -Eigen::Matrix3d::Identity();
  EXPECT_EQ(nav.add_fix(f), navigation::NavigationFilter::FixStatus::rejected_invalid);
  f.cov_p_m2 = Eigen::Matrix3d::Identity();
  f.p_W_m.x() = INFINITY;
  EXPECT_EQ(nav.add_fix(f), navigation::NavigationFilter::FixStatus::rejected_invalid);
  EXPECT_EQ(nav.warnings().fixes_invalid, 2u);
  // A gap in the inputs: counted, the velocity uncertainty grows, nothing becomes NaN.
  f.p_W_m.x() = 0.0;
  f.t_ns = 0;
  nav.add_fix(f);
  nav.add_accel(2 * kS, g, Eigen::Quaterniond::Identity(), test::kAttitudeCov);
  EXPECT_EQ(nav.warnings().input_gaps, 1u);
  const navigation::NavState s = *nav.current();
  EXPECT_TRUE(s.P.allFinite() && s.p_W_m.allFinite());
  EXPECT_GT(s.P(3, 3), 25.0);
}

TEST(NavigationFilter, HistoryIsBoundedOnline) {
  navigation::NavigationOptions o;
  o.history_ns = 5 * kS;
  navigation::NavigationFilter nav(o);
  const auto tr = test::constant_velocity({0, 0, 0}, {1, 0, 0});
  for (const SimEvent& e : test::simulate(tr, SimOptions{})) test::feed(nav, e);
  EXPECT_LE(nav.filtered_states().size(), 5u * 100u + 10u);
  EXPECT_GE(*nav.newest_state_ns() - *nav.oldest_state_ns(), 5 * kS - 10'000'000);
  navigation::PositionFix old;
  old.t_ns = 10 * kS;
  EXPECT_EQ(nav.add_fix(old), navigation::NavigationFilter::FixStatus::rejected_too_old);
  EXPECT_EQ(nav.warnings().fixes_too_old, 1u);
}

// Offline: the RTS smoother uses the future fixes too; its error must be clearly lower.
TEST(NavigationFilter, RtsSmootherLowersError) {
  const auto tr = test::circle(50.0, 5.0);
  SimOptions o;
  o.duration_s = 120.0;
  o.outage_from_s = 60.0;
  o.outage_to_s = 75.0;
  navigation::NavigationFilter nav(full_history());
  for (const SimEvent& e : test::simulate(tr, o)) test::feed(nav, e);
  const Errors fwd = position_errors(nav.filtered_states(), tr, 5.0);
  const std::vector<navigation::NavState> smoothed = nav.smooth();
  const Errors rts = position_errors(smoothed, tr, 5.0);
  EXPECT_LT(rts.rms_m, 0.7 * fwd.rms_m);
  EXPECT_GT(rts.mean_nees, 0.5);
  EXPECT_LT(rts.mean_nees, 6.0);
  // Smoothed covariances are never larger than the filtered ones.
  const auto filtered = nav.filtered_states();
  for (std::size_t i = 0; i < filtered.size(); i += 97) {
    EXPECT_LE(smoothed[i].P(0, 0), filtered[i].P(0, 0) * (1.0 + 1e-9));
  }
}

TEST(NavigationFilter, Deterministic) {
  const auto tr = test::circle(30.0, 3.0);
  const auto events = test::simulate(tr, SimOptions{});
  auto digest = [&] {
    navigation::NavigationFilter nav(full_history());
    for (const SimEvent& e : events) test::feed(nav, e);
    std::uint64_t h = 1469598103934665603ull;
    for (const navigation::NavState& s : nav.smooth()) {
      for (int i = 0; i < 3; ++i) {
        std::uint64_t bits = 0;
        std::memcpy(&bits, &s.p_W_m(i), sizeof bits);
        h = (h ^ bits) * 1099511628211ull;
      }
    }
    return h;
  };
  EXPECT_EQ(digest(), digest());
}

} // namespace
} // namespace ave::fusion
