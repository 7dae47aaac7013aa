#pragma once
// Portable random numbers for the simulator. std::mt19937_64's raw output is specified bit for
// bit by the standard, but std::normal_distribution and friends are not (each standard library
// draws differently), so the simulator builds its own uniform, normal and exponential variates
// from the raw 64-bit words: the same seed gives the same numbers with libstdc++, libc++ and MSVC.
#include <Eigen/Core>

#include <cstdint>
#include <random>
#include <string_view>

namespace ave::fusion::sim {

// A seed for an independent stream: splitmix64 of the run's seed mixed with a stream name, so
// each sensor gets its own sequence and changing one sensor's options never reshuffles another's.
std::uint64_t stream_seed(std::uint64_t seed, std::string_view stream_name);

class Rng {
public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}

  std::uint64_t next_u64() { return engine_(); }
  // Uniform on [0, 1): the top 53 bits of one raw word, so every value is exactly representable.
  double uniform();
  // Uniform on [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Standard normal (mean 0, variance 1), Marsaglia's polar method.
  double normal();
  // Three independent standard normals.
  Eigen::Vector3d normal3();
  // Exponential with the given mean (> 0); returns 0 when mean_s <= 0.
  double exponential(double mean);

private:
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

} // namespace ave::fusion::sim
