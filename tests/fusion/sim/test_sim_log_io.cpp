// The CSV log: written and read back value for value (and byte for byte when written again);
// every way a file can be damaged is an InputError that names the file.
#include "ave/base/core/error.hpp"
#include "fusion/sim/sim_log_io.hpp"
#include "sim_test_util.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <string>

namespace ave::fusion::sim {
namespace {

const char* const kFiles[] = {"gyro.csv", "accel.csv", "mag.csv", "gnss.csv", "frames.csv", "truth.csv", "meta.json"};

class SimLogIo : public ::testing::Test {
protected:
  void SetUp() override {
    AVE_REQUIRE_EGM96_GRID();
    SimOptions o{.scenario = Scenario::vehicle, .duration_s = 8, .seed = 9};
    o.gnss.outages = {{2.0, 1.0}};
    o.gnss.report_velocity = true;
    log_ = simulate(o);
    write_sim_log(log_, dir_ / "log");
  }
  // Expects read_sim_log to throw an InputError naming `file`.
  void expect_input_error(const std::string& file) {
    try {
      (void)read_sim_log(dir_ / "log");
      ADD_FAILURE() << "no error for a damaged " << file;
    } catch (const base::core::InputError& e) {
      EXPECT_NE(e.input().find(file), std::string::npos) << e.what();
    }
  }
  ave::test::ScratchDir dir_;
  SimLog log_;
};

TEST_F(SimLogIo, RoundTripsValueForValueAndByteForByte) {
  const SimLog back = read_sim_log(dir_ / "log");
  ASSERT_EQ(back.gyro.size(), log_.gyro.size());
  for (std::size_t i = 0; i < log_.gyro.size(); ++i) {
    EXPECT_EQ(back.gyro[i].t.device_ns, log_.gyro[i].t.device_ns);
    EXPECT_EQ(back.gyro[i].t.host_ns, log_.gyro[i].t.host_ns);
    EXPECT_EQ(back.gyro[i].omega_B_rad_s, log_.gyro[i].omega_B_rad_s);
    EXPECT_EQ(back.accel[i].f_B_m_s2, log_.accel[i].f_B_m_s2);
  }
  ASSERT_EQ(back.gnss.size(), log_.gnss.size());
  for (std::size_t i = 0; i < log_.gnss.size(); ++i) {
    EXPECT_EQ(back.gnss[i].lat_deg, log_.gnss[i].lat_deg);
    EXPECT_EQ(back.gnss[i].h_ellipsoid_m, log_.gnss[i].h_ellipsoid_m);
    EXPECT_EQ(*back.gnss[i].velocity_enu_m_s, *log_.gnss[i].velocity_enu_m_s);
  }
  ASSERT_EQ(back.truth.size(), log_.truth.size());
  for (std::size_t i = 0; i < log_.truth.size(); ++i) {
    EXPECT_EQ(back.truth[i].p_W_m, log_.truth[i].p_W_m);
    EXPECT_EQ(back.truth[i].q_W_B.coeffs(), log_.truth[i].q_W_B.coeffs());
    EXPECT_EQ(back.truth[i].gyro_bias_rad_s, log_.truth[i].gyro_bias_rad_s);
  }
  EXPECT_EQ(back.frame_true_mid_ns, log_.frame_true_mid_ns);
  EXPECT_EQ(back.params.gyro.transform, log_.params.gyro.transform);
  EXPECT_EQ(back.params.mag.soft_iron, log_.params.mag.soft_iron);
  EXPECT_EQ(back.params.clock_drift_ppm, log_.params.clock_drift_ppm);
  EXPECT_EQ(back.options.scenario, Scenario::vehicle);
  ASSERT_EQ(back.options.gnss.outages.size(), 1u);
  EXPECT_EQ(back.options.gnss.outages[0].start_s, 2.0);
  // Everything else too: writing what was read reproduces every file.
  write_sim_log(back, dir_ / "again");
  for (const char* f : kFiles) EXPECT_EQ(test::slurp(dir_ / "log" / f), test::slurp(dir_ / "again" / f)) << f;
  // GNSS without velocity round-trips as absent.
  SimLog no_vel = back;
  for (auto& g : no_vel.gnss) g.velocity_enu_m_s.reset();
  write_sim_log(no_vel, dir_ / "novel");
  EXPECT_FALSE(read_sim_log(dir_ / "novel").gnss.front().velocity_enu_m_s.has_value());
}

TEST_F(SimLogIo, TruncatedFileIsAnInputErrorNamingIt) {
  const std::string text = test::slurp(dir_ / "log" / "gyro.csv");
  test::spit(dir_ / "log" / "gyro.csv", text.substr(0, text.size() - 7));  // cut mid-line
  expect_input_error("gyro.csv");
}

TEST_F(SimLogIo, MissingRowsAreAnInputErrorNamingTheFile) {
  std::string text = test::slurp(dir_ / "log" / "truth.csv");
  text.pop_back();
  test::spit(dir_ / "log" / "truth.csv", text.substr(0, text.rfind('\n') + 1));  // drop the last line whole
  expect_input_error("truth.csv");
}

TEST_F(SimLogIo, BadNumberIsAnInputErrorNamingTheFile) {
  std::string text = test::slurp(dir_ / "log" / "mag.csv");
  const std::size_t second_line = text.find('\n') + 1;
  text.replace(text.find(',', text.find(',', second_line) + 1) + 1, 1, "x");
  test::spit(dir_ / "log" / "mag.csv", text);
  expect_input_error("mag.csv");
}

TEST_F(SimLogIo, WrongHeaderOrColumnsAreInputErrors) {
  std::string text = test::slurp(dir_ / "log" / "frames.csv");
  test::spit(dir_ / "log" / "frames.csv", "id,start\n" + text.substr(text.find('\n') + 1));
  expect_input_error("frames.csv");
  test::spit(dir_ / "log" / "frames.csv", text + "1,2,3\n");
  expect_input_error("frames.csv");
}

TEST_F(SimLogIo, BadOrMissingMetaIsAnInputError) {
  const std::string meta = test::slurp(dir_ / "log" / "meta.json");
  test::spit(dir_ / "log" / "meta.json", meta.substr(0, meta.size() / 2));
  expect_input_error("meta.json");
  std::string v2 = meta;
  v2.replace(v2.find("\"format_version\": 1"), 19, "\"format_version\": 2");
  test::spit(dir_ / "log" / "meta.json", v2);
  expect_input_error("meta.json");
  std::filesystem::remove(dir_ / "log" / "meta.json");
  expect_input_error("meta.json");
}

TEST_F(SimLogIo, MissingStreamFileIsAnInputError) {
  std::filesystem::remove(dir_ / "log" / "gnss.csv");
  expect_input_error("gnss.csv");
}

TEST(SimLogWrite, UnwritableDirectoryIsAnOutputError) {
  const ave::test::ScratchDir dir;
  test::spit(dir / "file", "x");
  EXPECT_THROW(write_sim_log(SimLog{}, dir / "file" / "sub"), base::core::OutputError);
}

} // namespace
} // namespace ave::fusion::sim
