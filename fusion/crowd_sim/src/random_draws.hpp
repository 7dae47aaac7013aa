#pragma once
// The scenario's and the detector model's random draws, from one seeded engine each.
#include <random>

namespace ave::fusion::crowd_sim {

// Uniform in [lo, hi).
inline double uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}
// N(0, sigma²); sigma > 0.
inline double gauss(std::mt19937_64& rng, double sigma) { return std::normal_distribution<double>(0.0, sigma)(rng); }
// N(0, sigma²), or exactly 0 without drawing when sigma <= 0 (an error term switched off).
inline double gauss_or_zero(std::mt19937_64& rng, double sigma) { return sigma > 0 ? gauss(rng, sigma) : 0.0; }

} // namespace ave::fusion::crowd_sim
