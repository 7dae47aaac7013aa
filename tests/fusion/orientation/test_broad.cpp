// The BROAD benchmark on the six trials of ../shared/data/imu/broad (skipped without it): our
// filter, with its single default parameter set, against the published/reproduced Madgwick,
// Mahony and VQF 9D errors of reference_rmse.csv. The assertions are the targets reached.
#include "ave/fusion/broad.hpp"

#include "ave/core/error.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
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
  const ave::fusion::OrientationFilterOptions options;  // ONE parameter set for every trial
  double sum_ours = 0, sum_vqf = 0, sum_madg = 0, sum_mah = 0;
  std::printf("%-44s %8s %8s %8s %8s   (total RMSE, deg)\n", "trial", "ours", "Madgwick", "Mahony", "VQF 9D");
  std::map<std::string, double> ours;
  for (const char* name : kTrials) {
    AVE_REQUIRE_SHARED_FILE(csv, std::string("data/imu/broad/") + name + ".csv");
    const auto trial = ave::fusion::read_broad_csv(csv);
    const auto run = ave::fusion::run_broad(trial, options);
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

TEST(Broad, MetricMatchesDefinition) {
  const Eigen::Quaterniond ref(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  // A pure heading error of 5 degrees (about world z, applied on the left).
  const double a = 5.0 * 3.14159265358979323846 / 180.0;
  const Eigen::Quaterniond est = Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ())) * ref;
  const auto e = ave::fusion::broad_error(est, ref);
  EXPECT_NEAR(e.total_rad, a, 1e-12);
  EXPECT_NEAR(e.heading_rad, a, 1e-12);
  EXPECT_NEAR(e.inclination_rad, 0.0, 1e-6);
  const Eigen::Quaterniond tilt = Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX())) * ref;
  const auto t = ave::fusion::broad_error(tilt, ref);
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
  EXPECT_THROW(ave::fusion::read_broad_csv(dir / "missing.csv"), ave::InputError);
  EXPECT_THROW(ave::fusion::read_broad_csv(dir / "bad_header.csv"), ave::InputError);
  EXPECT_THROW(ave::fusion::read_broad_csv(dir / "short_row.csv"), ave::InputError);
  EXPECT_THROW(ave::fusion::read_broad_csv(dir / "backwards.csv"), ave::InputError);
}

} // namespace
