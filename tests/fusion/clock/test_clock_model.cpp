// Synthetic clocks with known offset and drift, delivered with non-negative delays.
//
// Error bound used below: at 200 Hz with exponential delays of mean 10 ms, a 100 ms bin holds
// 20 samples and its minimum is exponential with mean 10/20 = 0.5 ms. The lower hull of a
// window of such minima lies within a few bin-minimum quantiles of the truth near the points
// that support it; the expected excess of the lowest of n bins is 0.5 ms / n, so after 5 s
// (50 bins) the supporting points are ~10 µs above the truth and a line through two of them
// is off by tens of µs at most. 0.2 ms is a loose bound over the whole run (every sample,
// evaluated live at its own time); the RMS bound of 50 µs is the tighter check. A mean fit
// is biased by the mean delay (10 ms), 50 times the bound.
#include "fusion/clock/clock_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <vector>

namespace ave::fusion {
namespace {

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kS = 1'000'000'000;

// Uniform in [0, 1) from the raw 64-bit output: the same on every standard library.
double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }
double exponential(std::mt19937_64& rng, double mean) { return -mean * std::log1p(-uniform01(rng)); }

struct TrueClock {
  std::int64_t device0_ns = 5'000 * kS;      // device booted 83 min ago
  std::int64_t host0_ns = 123'456 * kS;      // host monotonic at device0
  double drift = 50e-6;                      // host runs 50 ppm fast
  std::int64_t host_of(std::int64_t device_ns) const {
    const double dx = static_cast<double>(device_ns - device0_ns);
    return host0_ns + (device_ns - device0_ns) + static_cast<std::int64_t>(std::llround(dx * drift));
  }
};

struct Sample {
  base::core::SampleTime t;
  std::int64_t true_host_ns;
};

// 200 Hz samples for `seconds`, each delayed by delay(rng) nanoseconds.
std::vector<Sample> make_stream(const TrueClock& clock, double seconds,
                                const std::function<double(std::mt19937_64&)>& delay_ns,
                                std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<Sample> out;
  const std::int64_t n = static_cast<std::int64_t>(seconds * 200.0);
  for (std::int64_t i = 0; i < n; ++i) {
    const std::int64_t d = clock.device0_ns + i * 5 * kMs;
    const std::int64_t h = clock.host_of(d);
    out.push_back({{d, h + static_cast<std::int64_t>(std::llround(delay_ns(rng)))}, h});
  }
  return out;
}

struct ErrorStats {
  double max_abs_ns = 0.0;
  double rms_ns = 0.0;
};

// Feeds the stream and measures the live error (the mapping of each sample's own device time,
// right after observing it) from `from_s` on.
ErrorStats run(clock::ClockModel& model, const std::vector<Sample>& stream, double from_s) {
  ErrorStats e;
  double sum2 = 0.0;
  std::size_t n = 0;
  const std::int64_t start = stream.front().t.device_ns;
  for (const Sample& s : stream) {
    model.observe(s.t);
    if (static_cast<double>(s.t.device_ns - start) < from_s * 1e9) continue;
    const auto h = model.to_host_ns(s.t.device_ns);
    EXPECT_TRUE(h.has_value());
    if (!h) continue;
    const double err = static_cast<double>(*h - s.true_host_ns);
    e.max_abs_ns = std::max(e.max_abs_ns, std::abs(err));
    sum2 += err * err;
    ++n;
  }
  e.rms_ns = n ? std::sqrt(sum2 / static_cast<double>(n)) : 0.0;
  return e;
}

TEST(ClockModel, ExponentialJitterWithinBoundAndDriftRecovered) {
  const TrueClock clock;
  const auto stream = make_stream(clock, 120.0, [](std::mt19937_64& r) { return exponential(r, 10e6); }, 1);
  clock::ClockModel model;
  const ErrorStats e = run(model, stream, 5.0);
  EXPECT_LT(e.max_abs_ns, 0.2e6);
  EXPECT_LT(e.rms_ns, 50e3);
  EXPECT_NEAR(model.drift_ppm(), 50.0, 2.0);
  EXPECT_EQ(model.counters().jumps_detected, 0u);
  EXPECT_EQ(model.counters().rejected(), 0u);
  EXPECT_EQ(model.counters().accepted, stream.size());
  EXPECT_LE(model.buckets_in_window(), 601u);  // 60 s window of 100 ms bins
}

TEST(ClockModel, UniformJitterWithinBound) {
  const TrueClock clock;
  const auto stream = make_stream(clock, 90.0, [](std::mt19937_64& r) { return 20e6 * uniform01(r); }, 2);
  clock::ClockModel model;
  const ErrorStats e = run(model, stream, 5.0);
  // The delay density at 0 is 1/(20 ms), half the exponential's 1/(10 ms), so bin minima are
  // twice as high (~1 ms); the bounds stay, the RMS one a little looser.
  EXPECT_LT(e.max_abs_ns, 0.2e6);
  EXPECT_LT(e.rms_ns, 80e3);
  EXPECT_NEAR(model.drift_ppm(), 50.0, 3.0);
}

// Ordinary least squares on (device, host): what a mean-based fit estimates.
TEST(ClockModel, MeanFitIsBiasedWhereLowerEnvelopeIsNot) {
  const TrueClock clock;
  const auto stream = make_stream(clock, 60.0, [](std::mt19937_64& r) { return exponential(r, 10e6); }, 3);
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (const Sample& s : stream) {
    const double x = static_cast<double>(s.t.device_ns - clock.device0_ns);
    const double y = static_cast<double>(s.t.host_ns - s.t.device_ns - (clock.host0_ns - clock.device0_ns));
    sx += x, sy += y, sxx += x * x, sxy += x * y;
  }
  const double n = static_cast<double>(stream.size());
  const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  const double icpt = (sy - slope * sx) / n;
  const Sample& last = stream.back();
  const double x_last = static_cast<double>(last.t.device_ns - clock.device0_ns);
  const double mean_err = (icpt + slope * x_last) -
                          static_cast<double>(last.true_host_ns - last.t.device_ns - (clock.host0_ns - clock.device0_ns));
  EXPECT_GT(mean_err, 8e6);   // biased by the mean delay, ~10 ms
  EXPECT_LT(mean_err, 12e6);

  clock::ClockModel model;
  for (const Sample& s : stream) model.observe(s.t);
  const double ours = static_cast<double>(*model.to_host_ns(last.t.device_ns) - last.true_host_ns);
  EXPECT_LT(std::abs(ours), 0.2e6);
  EXPECT_LT(std::abs(ours) * 40.0, mean_err);
}

// The device buffers its samples and delivers them in bursts: every second, 400 ms of
// samples arrive together when the buffer is flushed (delays up to 400 ms), plus small jitter.
TEST(ClockModel, BurstsAfterGaps) {
  const TrueClock clock;
  std::mt19937_64 rng(4);
  std::vector<Sample> stream;
  for (std::int64_t i = 0; i < 200 * 90; ++i) {
    const std::int64_t d = clock.device0_ns + i * 5 * kMs;
    const std::int64_t h = clock.host_of(d);
    const std::int64_t phase = (i * 5) % 1000;  // ms into the second
    std::int64_t delay = static_cast<std::int64_t>(exponential(rng, 2e6));
    if (phase < 400) delay += (400 - phase) * kMs;  // held until the flush at 400 ms
    stream.push_back({{d, h + delay}, h});
  }
  clock::ClockModel model;
  const ErrorStats e = run(model, stream, 5.0);
  EXPECT_LT(e.max_abs_ns, 0.2e6);
  EXPECT_EQ(model.counters().jumps_detected, 0u);
  EXPECT_NEAR(model.drift_ppm(), 50.0, 2.0);
}

// A long delivery stall (5 s of samples arriving at once, then normal) is a burst, not a jump.
TEST(ClockModel, LongStallIsNotAJump) {
  const TrueClock clock;
  auto stream = make_stream(clock, 60.0, [](std::mt19937_64& r) { return exponential(r, 5e6); }, 5);
  const std::int64_t stall_end = clock.device0_ns + 35 * kS;
  for (Sample& s : stream) {
    if (s.t.device_ns >= 30 * kS + clock.device0_ns && s.t.device_ns < stall_end) {
      s.t.host_ns = clock.host_of(stall_end) + 1 * kMs;
    }
  }
  clock::ClockModel model;
  const ErrorStats e = run(model, stream, 5.0);
  EXPECT_EQ(model.counters().jumps_detected, 0u);
  EXPECT_LT(e.max_abs_ns, 0.2e6);
}

// Host suspend: CLOCK_MONOTONIC stops for 10 s while the device clock runs, so host - device
// drops by 10 s. The model resets once and then tracks the new mapping.
TEST(ClockModel, HostSuspendIsDetectedAsJump) {
  TrueClock clock;
  auto stream = make_stream(clock, 60.0, [](std::mt19937_64& r) { return exponential(r, 10e6); }, 6);
  const std::int64_t suspend_at = clock.device0_ns + 30 * kS;
  for (Sample& s : stream) {
    if (s.t.device_ns >= suspend_at) {
      s.t.host_ns -= 10 * kS;
      s.true_host_ns -= 10 * kS;
    }
  }
  clock::ClockModel model;
  std::vector<clock::ClockModel::Observation> verdicts;
  for (const Sample& s : stream) verdicts.push_back(model.observe(s.t));
  EXPECT_EQ(model.counters().jumps_detected, 1u);
  EXPECT_EQ(model.counters().rejected_undercut, 2u);  // jump_confirm_points - 1 held back
  const Sample& last = stream.back();
  EXPECT_LT(std::abs(static_cast<double>(*model.to_host_ns(last.t.device_ns) - last.true_host_ns)), 0.5e6);
  // The drift estimate survives the reset as the prior.
  EXPECT_NEAR(model.drift_ppm(), 50.0, 5.0);
}

// Device reboot: the device clock restarts near zero.
TEST(ClockModel, DeviceRebootIsDetectedAsJump) {
  TrueClock a;
  const auto before = make_stream(a, 20.0, [](std::mt19937_64& r) { return exponential(r, 10e6); }, 7);
  TrueClock b;
  b.device0_ns = 2 * kS;
  b.host0_ns = a.host_of(before.back().t.device_ns) + 3 * kS;
  const auto after = make_stream(b, 30.0, [](std::mt19937_64& r) { return exponential(r, 10e6); }, 8);
  clock::ClockModel model;
  for (const Sample& s : before) model.observe(s.t);
  const ErrorStats e = run(model, after, 10.0);
  EXPECT_EQ(model.counters().jumps_detected, 1u);
  EXPECT_EQ(model.counters().rejected_out_of_order, 2u);
  EXPECT_LT(e.max_abs_ns, 0.2e6);
}

// The device clock pauses for 10 s (host runs on): host - device rises by 10 s and stays.
TEST(ClockModel, PersistentPositiveStepIsDetectedAfterConfirmation) {
  TrueClock clock;
  auto stream = make_stream(clock, 60.0, [](std::mt19937_64& r) { return exponential(r, 10e6); }, 9);
  const std::int64_t at = clock.device0_ns + 30 * kS;
  for (Sample& s : stream) {
    if (s.t.device_ns >= at) {
      s.t.host_ns += 10 * kS;
      s.true_host_ns += 10 * kS;
    }
  }
  clock::ClockModel model;
  for (const Sample& s : stream) model.observe(s.t);
  EXPECT_EQ(model.counters().jumps_detected, 1u);
  const Sample& last = stream.back();
  EXPECT_LT(std::abs(static_cast<double>(*model.to_host_ns(last.t.device_ns) - last.true_host_ns)), 0.5e6);
}

TEST(ClockModel, SingleCorruptStampsAreRejectedAndCounted) {
  const TrueClock clock;
  auto stream = make_stream(clock, 40.0, [](std::mt19937_64& r) { return exponential(r, 10e6); }, 10);
  clock::ClockModel model;
  std::size_t i = 0;
  for (const Sample& s : stream) {
    base::core::SampleTime t = s.t;
    if (i == 3000) t.host_ns -= 1 * kS;          // a stamp from another clock: below the envelope
    if (i == 4000) t.device_ns -= 5 * kS;        // a stray old device time
    if (i == 5000) t.host_ns = 0;                // unknown arrival time
    const auto verdict = model.observe(t);
    if (i == 3000) {
      EXPECT_EQ(verdict, clock::ClockModel::Observation::rejected_undercut);
    } else if (i == 4000) {
      EXPECT_EQ(verdict, clock::ClockModel::Observation::rejected_out_of_order);
    } else if (i == 5000) {
      EXPECT_EQ(verdict, clock::ClockModel::Observation::rejected_no_host_time);
    }
    ++i;
  }
  EXPECT_EQ(model.counters().rejected_undercut, 1u);
  EXPECT_EQ(model.counters().rejected_out_of_order, 1u);
  EXPECT_EQ(model.counters().rejected_no_host_time, 1u);
  EXPECT_EQ(model.counters().jumps_detected, 0u);
  EXPECT_EQ(model.observe({std::int64_t{1} << 62 | 1, 5}), clock::ClockModel::Observation::rejected_out_of_range);
  const Sample& last = stream.back();
  EXPECT_LT(std::abs(static_cast<double>(*model.to_host_ns(last.t.device_ns) - last.true_host_ns)), 0.2e6);
}

// Interleaved sensor streams: the accelerometer's stamps lag the gyro's by a few ms.
TEST(ClockModel, SmallReorderingIsAccepted) {
  const TrueClock clock;
  const auto stream = make_stream(clock, 30.0, [](std::mt19937_64& r) { return exponential(r, 10e6); }, 11);
  clock::ClockModel model;
  for (std::size_t i = 0; i + 1 < stream.size(); i += 2) {
    model.observe(stream[i + 1].t);
    model.observe(stream[i].t);
  }
  EXPECT_EQ(model.counters().rejected(), 0u);
  const Sample& last = stream[stream.size() - 2];
  EXPECT_LT(std::abs(static_cast<double>(*model.to_host_ns(last.t.device_ns) - last.true_host_ns)), 0.2e6);
}

TEST(ClockModel, InverseMappingRoundTrips) {
  const TrueClock clock;
  const auto stream = make_stream(clock, 30.0, [](std::mt19937_64& r) { return exponential(r, 10e6); }, 12);
  clock::ClockModel model;
  EXPECT_FALSE(model.to_host_ns(0).has_value());
  EXPECT_FALSE(model.to_device_ns(0).has_value());
  for (const Sample& s : stream) model.observe(s.t);
  for (std::int64_t d = clock.device0_ns; d < clock.device0_ns + 40 * kS; d += 777 * kMs) {
    const std::int64_t h = *model.to_host_ns(d);
    EXPECT_LE(std::abs(*model.to_device_ns(h) - d), 1);
  }
}

TEST(ClockModel, Deterministic) {
  const TrueClock clock;
  const auto stream = make_stream(clock, 30.0, [](std::mt19937_64& r) { return exponential(r, 10e6); }, 13);
  auto digest = [&] {
    clock::ClockModel model;
    std::uint64_t h = 1469598103934665603ull;
    for (const Sample& s : stream) {
      model.observe(s.t);
      h = (h ^ static_cast<std::uint64_t>(*model.to_host_ns(s.t.device_ns))) * 1099511628211ull;
    }
    return h;
  };
  EXPECT_EQ(digest(), digest());
}

} // namespace
} // namespace ave::fusion
