#include "fusion/sim/random.hpp"

#include <cmath>

namespace ave::fusion::sim {

namespace {
std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}
} // namespace

std::uint64_t stream_seed(std::uint64_t seed, std::string_view stream_name) {
  // FNV-1a of the name: a fixed, platform-independent hash (std::hash is not).
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (const char c : stream_name) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ULL;
  }
  return splitmix64(splitmix64(seed) ^ h);
}

double Rng::uniform() {
  return static_cast<double>(engine_() >> 11) * 0x1.0p-53;
}

double Rng::normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  // The polar method needs only log and sqrt (no sin/cos), which keeps results identical across
  // C libraries as far as their log agrees (glibc's and macOS's are correctly rounded here).
  double u = 0.0, v = 0.0, s = 0.0;
  do {
    u = 2.0 * uniform() - 1.0;
    v = 2.0 * uniform() - 1.0;
    s = u * u + v * v;
  } while (s >= 1.0 || s == 0.0);
  const double f = std::sqrt(-2.0 * std::log(s) / s);
  spare_ = v * f;
  has_spare_ = true;
  return u * f;
}

Eigen::Vector3d Rng::normal3() {
  const double x = normal();
  const double y = normal();
  const double z = normal();
  return {x, y, z};
}

double Rng::exponential(double mean) {
  if (!(mean > 0.0)) return 0.0;
  // 1 - uniform() lies in (0, 1], so the log is finite.
  return -mean * std::log(1.0 - uniform());
}

} // namespace ave::fusion::sim
