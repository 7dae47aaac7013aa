// The BROAD benchmark on the six trials of ../shared/data/imu/broad (skipped without it): our
// filter, with its single default parameter set, against the published/reproduced Madgwick,
// Mahony and VQF 9D errors of reference_rmse.csv. The assertions are the targets reached.
#include "fusion/orientation/broad.hpp"

#include "ave/base/core/error.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>

namespace {

const char* const kTrials[] = {
    "01_undisturbed_slow_rotation_A", "08_undisturbed_fast_rotation_with_breaks_A",
    "15_undisturbed_fast_translation_A", "21_undisturbed_fast_combined",
    "30_disturbed_stationary_magnet_C", "32_disturbed_attached_magnet_1cm",
};

struct Reference {
  double madgwick_total, mahony_total, vqf_total;
};

std::map<std::string, Reference> read_reference(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  {
    std::stringstream ss(line);
    std::string h;
    while (std::getline(ss, h, ',')) header.push_back(h);
  }
  auto column = [&](const std::string& name) {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return i;
    ADD_FAILURE() << "reference_rmse.csv lacks " << name;
    return std::size_t{0};
  };
  const std::size_t c_madg = column("madgwick_total"), c_mah = column("mahony_total"), c_vqf = column("vqf9d_total");
  std::map<std::string, Reference> out;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string v;
    while (std::getline(ss, v, ',')) f.push_back(v);
    if (f.size() <= c_vqf || f[c_vqf].empty()) continue;
    out[f[0]] = {std::stod(f[c_madg]), std::stod(f[c_mah]), std::stod(f[c_vqf])};
  }
  return out;
}

TEST(Broad, SixTrialsAgainstPublishedFilters) {
  AVE_REQUIRE_SHARED_FILE(ref_path, "data/imu/broad/reference_rmse.csv");
  const auto reference = read_reference(ref_path);
  const ave::fusion::orientation::OrientationFilterOptions options;  // ONE parameter set for every trial
  double sum_ours = 0, sum_vqf = 0, sum_madg = 0, sum_mah = 0;
  std::printf("%-44s %8s %8s %8s %8s   (total RMSE, deg)\n", "trial", "ours", "Madgwick", "Mahony", "VQF 9D");
  std::map<std::string, double> ours;
  for (const char* name : kTrials) {
    AVE_REQUIRE_SHARED_FILE(csv, std::string("data/imu/broad/") + name + ".csv");
    const auto trial = ave::fusion::orientation::read_broad_csv(csv);
    const auto run = ave::fusion::orientation::run_broad(trial, options);
    ASSERT_TRUE(std::isfinite(run.errors.total_rmse_deg));
    ASSERT_GT(run.errors.evaluated_samples, 20000u);
    ASSERT_TRUE(reference.count(name)) << name;
    const Reference& r = reference.at(name);
    std::printf("%-44s %8.2f %8.2f %8.2f %8.2f   heading %.2f inclination %.2f\n", name, run.errors.total_rmse_deg,
                r.madgwick_total, r.mahony_total, r.vqf_total, run.errors.heading_rmse_deg,
                run.errors.inclination_rmse_deg);
    ours[name] = run.errors.total_rmse_deg;
    sum_ours += run.errors.total_rmse_deg;
    sum_vqf += r.vqf_total;
    sum_madg += r.madgwick_total;
    sum_mah += r.mahony_total;
  }
  const double n = std::size(kTrials);
  std::printf("%-44s %8.2f %8.2f %8.2f %8.2f\n", "mean", sum_ours / n, sum_madg / n, sum_mah / n, sum_vqf / n);
  // Targets reached (see the report): the mean below VQF 9D's, and each magnetically disturbed
  // trial below VQF 9D's. (Trial 08, fast rotation with breaks, is NOT below VQF.)
  EXPECT_LT(sum_ours / n, sum_vqf / n);
  EXPECT_LT(sum_ours / n, sum_madg / n);
  EXPECT_LT(ours["30_disturbed_stationary_magnet_C"], reference.at("30_disturbed_stationary_magnet_C").vqf_total);
  EXPECT_LT(ours["32_disturbed_attached_magnet_1cm"], reference.at("32_disturbed_attached_magnet_1cm").vqf_total);
}

// Offline mode: the RTS smoother over the six trials, same single parameter set. The smoothed
// states use the samples on both sides of each instant: for the noise-driven part of the error
// the variance halves (steady state of a random walk observed in white noise: P_s = P_f / 2, an
// RMS ratio of 1/√2). Errors of unmodelled causes do not shrink and can grow: the filter's
// model trusts the gyro's integrated heading change (no scale-factor noise, the setting the
// causal BROAD results need), so where the lab field's heading errors and the gyro's scale
// errors disagree the smoother spreads the disagreement over the trial (heading worse on 01, 15
// and 30: 0.90/0.91/1.70 -> 2.59/1.07/3.04 deg). Bounds: the mean total and the mean
// inclination RMSE over the six trials below the forward filter's (measured 2.40 -> 2.31 and
// 1.13 -> 0.91 deg), and the forward output bit-identical with the bookkeeping on.
TEST(Broad, SmootherBeatsForwardFilterOnAverage) {
  const ave::fusion::orientation::OrientationFilterOptions options;
  double fwd_total = 0, fwd_incl = 0, sm_total = 0, sm_incl = 0;
  for (const char* name : kTrials) {
    AVE_REQUIRE_SHARED_FILE(csv, std::string("data/imu/broad/") + name + ".csv");
    const auto trial = ave::fusion::orientation::read_broad_csv(csv);
    const auto plain = ave::fusion::orientation::run_broad(trial, options);
    const auto run = ave::fusion::orientation::run_broad(trial, options, true);
    EXPECT_EQ(run.output_hash, plain.output_hash) << name;
    EXPECT_EQ(run.errors.total_rmse_deg, plain.errors.total_rmse_deg) << name;
    EXPECT_FALSE(plain.smoothed_errors.has_value());
    ASSERT_TRUE(run.smoothed_errors.has_value());
    const auto& s = *run.smoothed_errors;
    EXPECT_EQ(s.evaluated_samples, run.errors.evaluated_samples);
    std::printf("%-44s forward total %.2f heading %.2f incl %.2f | smoothed %.2f %.2f %.2f deg (ratio %.2f)\n", name,
                run.errors.total_rmse_deg, run.errors.heading_rmse_deg, run.errors.inclination_rmse_deg,
                s.total_rmse_deg, s.heading_rmse_deg, s.inclination_rmse_deg,
                s.total_rmse_deg / run.errors.total_rmse_deg);
    fwd_total += run.errors.total_rmse_deg;
    fwd_incl += run.errors.inclination_rmse_deg;
    sm_total += s.total_rmse_deg;
    sm_incl += s.inclination_rmse_deg;
  }
  const double n = std::size(kTrials);
  std::printf("mean: forward total %.2f incl %.2f | smoothed total %.2f incl %.2f deg\n", fwd_total / n, fwd_incl / n,
              sm_total / n, sm_incl / n);
  EXPECT_LT(sm_total, fwd_total);
  EXPECT_LT(sm_incl, fwd_incl);
}

TEST(Broad, MetricMatchesDefinition) {
  const Eigen::Quaterniond ref(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  // A pure heading error of 5 degrees (about world z, applied on the left).
  const double a = 5.0 * std::numbers::pi / 180.0;
  const Eigen::Quaterniond est = Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ())) * ref;
  const auto e = ave::fusion::orientation::broad_error(est, ref);
  EXPECT_NEAR(e.total_rad, a, 1e-12);
  EXPECT_NEAR(e.heading_rad, a, 1e-12);
  EXPECT_NEAR(e.inclination_rad, 0.0, 1e-6);
  const Eigen::Quaterniond tilt = Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX())) * ref;
  const auto t = ave::fusion::orientation::broad_error(tilt, ref);
  EXPECT_NEAR(t.inclination_rad, a, 1e-12);
  EXPECT_NEAR(t.heading_rad, 0.0, 1e-12);
}

TEST(Broad, ReaderRejectsBadFiles) {
  ave::test::ScratchDir dir;
  {
    std::ofstream(dir / "bad_header.csv") << "a,b,c\n1,2,3\n";
    std::ofstream(dir / "short_row.csv")
        << "t_s,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z,qw,qx,qy,qz,movement\n0,1,2\n";
    std::ofstream(dir / "backwards.csv")
        << "t_s,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z,qw,qx,qy,qz,movement\n"
        << "0.0035,0,0,0,0,0,9.8,0,20,-40,1,0,0,0,0\n0.0000,0,0,0,0,0,9.8,0,20,-40,1,0,0,0,0\n";
  }
  EXPECT_THROW(ave::fusion::orientation::read_broad_csv(dir / "missing.csv"), ave::base::core::InputError);
  EXPECT_THROW(ave::fusion::orientation::read_broad_csv(dir / "bad_header.csv"), ave::base::core::InputError);
  EXPECT_THROW(ave::fusion::orientation::read_broad_csv(dir / "short_row.csv"), ave::base::core::InputError);
  EXPECT_THROW(ave::fusion::orientation::read_broad_csv(dir / "backwards.csv"), ave::base::core::InputError);
}

} // namespace
