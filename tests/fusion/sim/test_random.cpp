// The simulator's random numbers: built on mt19937_64's raw words (specified by the standard),
// so their values are pinned here; moments of the distributions.
#include "fusion/sim/random.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>

namespace ave::fusion::sim {
namespace {

TEST(Rng, RawWordsAreTheStandardMersenneTwister) {
  // [rand.predef]: the 10000th output of a default-seeded mt19937_64 is 9981545732273789042.
  Rng rng(std::mt19937_64::default_seed);
  std::uint64_t x = 0;
  for (int i = 0; i < 10000; ++i) x = rng.next_u64();
  EXPECT_EQ(x, 9981545732273789042ULL);
}

TEST(Rng, UniformIsTheTop53Bits) {
  Rng a(7), b(7);
  for (int i = 0; i < 100; ++i) {
    const double u = a.uniform();
    EXPECT_EQ(u, static_cast<double>(b.next_u64() >> 11) / 9007199254740992.0);
    EXPECT_GE(u, 0.0);
    EXPECT_LT(u, 1.0);
  }
}

TEST(Rng, NormalHasZeroMeanAndUnitVariance) {
  Rng rng(11);
  constexpr int n = 400000;
  double sum = 0, sum2 = 0, sum4 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = rng.normal();
    sum += x;
    sum2 += x * x;
    sum4 += x * x * x * x;
  }
  const double mean = sum / n, var = sum2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.0, 5.0 / std::sqrt(n));
  EXPECT_NEAR(var, 1.0, 0.01);
  EXPECT_NEAR(sum4 / n, 3.0, 0.05);  // kurtosis of a normal
}

TEST(Rng, ExponentialHasItsMean) {
  Rng rng(12);
  constexpr int n = 200000;
  double sum = 0;
  for (int i = 0; i < n; ++i) {
    const double x = rng.exponential(0.5);
    ASSERT_GE(x, 0.0);
    sum += x;
  }
  EXPECT_NEAR(sum / n, 0.5, 0.01);
  EXPECT_EQ(rng.exponential(0.0), 0.0);
}

TEST(Rng, StreamsAreIndependentOfEachOther) {
  EXPECT_NE(stream_seed(1, "gyro"), stream_seed(1, "accel"));
  EXPECT_NE(stream_seed(1, "gyro"), stream_seed(2, "gyro"));
  EXPECT_EQ(stream_seed(1, "gyro"), stream_seed(1, "gyro"));
  // Same seed and name: the same sequence.
  Rng a(stream_seed(5, "mag")), b(stream_seed(5, "mag"));
  for (int i = 0; i < 10; ++i) EXPECT_EQ(a.normal(), b.normal());
}

} // namespace
} // namespace ave::fusion::sim
