// Throughput of one 9D update (gyro + accel + mag) of ave::fusion::orientation::OrientationFilter, with
// Madgwick's MARG filter (written here, as the baseline) in the same run. Items/s = updates/s
// on one core. The input is a synthetic 200 Hz sequence of smooth rotation, replayed with
// increasing time stamps so every update does the full work (no rest, no rejected samples).
#include "fusion/orientation/orientation_filter.hpp"

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace {

struct Sample {
  Eigen::Vector3d gyro, accel, mag;
};

std::vector<Sample> make_data(std::size_t n, double rate_hz) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<Sample> out;
  out.reserve(n);
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  const Eigen::Vector3d b_W(1.5, 18.0, -46.0);  // µT, a mid-latitude field
  const double dt = 1.0 / rate_hz;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) * dt;
    const Eigen::Vector3d w(0.6 * std::sin(0.7 * t), 0.5 * std::sin(0.45 * t + 1.0), 0.8 * std::sin(0.3 * t) + 0.1);
    q = (q * Eigen::Quaterniond(Eigen::AngleAxisd((w * dt).norm(), w.normalized()))).normalized();
    Sample s;
    s.gyro = w + 0.002 * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    s.accel = q.conjugate() * Eigen::Vector3d(0, 0, 9.81) + 0.02 * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    s.mag = q.conjugate() * b_W + 0.2 * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    out.push_back(s);
  }
  return out;
}

const std::vector<Sample>& data() {
  static const std::vector<Sample> d = make_data(1 << 14, 200.0);
  return d;
}

// Madgwick's gradient-descent MARG filter (S. Madgwick, 2010, the widely used C reference
// algorithm with the corrected magnetic reference 2*bx/2*bz), quaternion scalar first.
class Madgwick {
public:
  explicit Madgwick(double beta) : beta_(beta) {}
  void update(double gx, double gy, double gz, double ax, double ay, double az, double mx, double my, double mz,
              double dt) {
    double q0 = q_[0], q1 = q_[1], q2 = q_[2], q3 = q_[3];
    double qd0 = 0.5 * (-q1 * gx - q2 * gy - q3 * gz);
    double qd1 = 0.5 * (q0 * gx + q2 * gz - q3 * gy);
    double qd2 = 0.5 * (q0 * gy - q1 * gz + q3 * gx);
    double qd3 = 0.5 * (q0 * gz + q1 * gy - q2 * gx);
    double n = std::sqrt(ax * ax + ay * ay + az * az);
    if (n > 0.0) {
      ax /= n; ay /= n; az /= n;
      n = std::sqrt(mx * mx + my * my + mz * mz);
      mx /= n; my /= n; mz /= n;
      const double _2q0mx = 2 * q0 * mx, _2q0my = 2 * q0 * my, _2q0mz = 2 * q0 * mz, _2q1mx = 2 * q1 * mx;
      const double _2q0 = 2 * q0, _2q1 = 2 * q1, _2q2 = 2 * q2, _2q3 = 2 * q3;
      const double _2q0q2 = 2 * q0 * q2, _2q2q3 = 2 * q2 * q3;
      const double q0q0 = q0 * q0, q0q1 = q0 * q1, q0q2 = q0 * q2, q0q3 = q0 * q3, q1q1 = q1 * q1, q1q2 = q1 * q2,
                   q1q3 = q1 * q3, q2q2 = q2 * q2, q2q3 = q2 * q3, q3q3 = q3 * q3;
      const double hx = mx * q0q0 - _2q0my * q3 + _2q0mz * q2 + mx * q1q1 + _2q1 * my * q2 + _2q1 * mz * q3 -
                        mx * q2q2 - mx * q3q3;
      const double hy = _2q0mx * q3 + my * q0q0 - _2q0mz * q1 + _2q1mx * q2 - my * q1q1 + my * q2q2 +
                        _2q2 * mz * q3 - my * q3q3;
      const double bx = std::sqrt(hx * hx + hy * hy);
      const double bz = -_2q0mx * q2 + _2q0my * q1 + mz * q0q0 + _2q1mx * q3 - mz * q1q1 + _2q2 * my * q3 -
                        mz * q2q2 + mz * q3q3;
      const double _2bx = 2 * bx, _2bz = 2 * bz, _4bx = 4 * bx, _4bz = 4 * bz;
      double s0 = -_2q2 * (2 * q1q3 - _2q0q2 - ax) + _2q1 * (2 * q0q1 + _2q2q3 - ay) -
                  _2bz * q2 * (_2bx * (0.5 - q2q2 - q3q3) + _2bz * (q1q3 - q0q2) - mx) +
                  (-_2bx * q3 + _2bz * q1) * (_2bx * (q1q2 - q0q3) + _2bz * (q0q1 + q2q3) - my) +
                  _2bx * q2 * (_2bx * (q0q2 + q1q3) + _2bz * (0.5 - q1q1 - q2q2) - mz);
      double s1 = _2q3 * (2 * q1q3 - _2q0q2 - ax) + _2q0 * (2 * q0q1 + _2q2q3 - ay) -
                  4 * q1 * (1 - 2 * q1q1 - 2 * q2q2 - az) +
                  _2bz * q3 * (_2bx * (0.5 - q2q2 - q3q3) + _2bz * (q1q3 - q0q2) - mx) +
                  (_2bx * q2 + _2bz * q0) * (_2bx * (q1q2 - q0q3) + _2bz * (q0q1 + q2q3) - my) +
                  (_2bx * q3 - _4bz * q1) * (_2bx * (q0q2 + q1q3) + _2bz * (0.5 - q1q1 - q2q2) - mz);
      double s2 = -_2q0 * (2 * q1q3 - _2q0q2 - ax) + _2q3 * (2 * q0q1 + _2q2q3 - ay) -
                  4 * q2 * (1 - 2 * q1q1 - 2 * q2q2 - az) +
                  (-_4bx * q2 - _2bz * q0) * (_2bx * (0.5 - q2q2 - q3q3) + _2bz * (q1q3 - q0q2) - mx) +
                  (_2bx * q1 + _2bz * q3) * (_2bx * (q1q2 - q0q3) + _2bz * (q0q1 + q2q3) - my) +
                  (_2bx * q0 - _4bz * q2) * (_2bx * (q0q2 + q1q3) + _2bz * (0.5 - q1q1 - q2q2) - mz);
      double s3 = _2q1 * (2 * q1q3 - _2q0q2 - ax) + _2q2 * (2 * q0q1 + _2q2q3 - ay) +
                  (-_4bx * q3 + _2bz * q1) * (_2bx * (0.5 - q2q2 - q3q3) + _2bz * (q1q3 - q0q2) - mx) +
                  (-_2bx * q0 + _2bz * q2) * (_2bx * (q1q2 - q0q3) + _2bz * (q0q1 + q2q3) - my) +
                  _2bx * q1 * (_2bx * (q0q2 + q1q3) + _2bz * (0.5 - q1q1 - q2q2) - mz);
      n = std::sqrt(s0 * s0 + s1 * s1 + s2 * s2 + s3 * s3);
      s0 /= n; s1 /= n; s2 /= n; s3 /= n;
      qd0 -= beta_ * s0; qd1 -= beta_ * s1; qd2 -= beta_ * s2; qd3 -= beta_ * s3;
    }
    q0 += qd0 * dt; q1 += qd1 * dt; q2 += qd2 * dt; q3 += qd3 * dt;
    n = std::sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3);
    q_[0] = q0 / n; q_[1] = q1 / n; q_[2] = q2 / n; q_[3] = q3 / n;
  }
  const double* q() const { return q_; }

private:
  double beta_;
  double q_[4] = {1, 0, 0, 0};
};

void BM_OrientationFilter9D(benchmark::State& state) {
  const auto& d = data();
  ave::fusion::orientation::OrientationFilterOptions options;
  options.history_capacity = static_cast<std::size_t>(state.range(0));
  ave::fusion::orientation::OrientationFilter filter(options);
  std::int64_t t_ns = 0;
  std::size_t i = 0;
  for (auto _ : state) {
    const Sample& s = d[i];
    t_ns += 5'000'000;
    filter.update(t_ns, s.gyro, s.accel, &s.mag);
    if (++i == d.size()) i = 0;
  }
  benchmark::DoNotOptimize(filter.current());
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_OrientationFilter9D)->Arg(2048)->Arg(0)->ArgName("history");

void BM_Madgwick9D(benchmark::State& state) {
  const auto& d = data();
  Madgwick filter(0.12);
  std::size_t i = 0;
  for (auto _ : state) {
    const Sample& s = d[i];
    filter.update(s.gyro.x(), s.gyro.y(), s.gyro.z(), s.accel.x(), s.accel.y(), s.accel.z(), s.mag.x(), s.mag.y(),
                  s.mag.z(), 0.005);
    benchmark::DoNotOptimize(filter.q());
    if (++i == d.size()) i = 0;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Madgwick9D);

} // namespace

BENCHMARK_MAIN();
