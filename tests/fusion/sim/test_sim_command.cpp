// `ave sim`, parsed and run in process: options reach the simulator and the log is written.
#include "sim_command.hpp"

#include "ave/base/core/error.hpp"
#include "fusion/sim/sim_log_io.hpp"
#include "sim_test_util.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace ave::fusion::sim {
namespace {

void run(std::vector<std::string> args) {
  CLI::App app{"ave"};
  app.require_subcommand(1);
  app::cli::register_sim_commands(app);
  args.insert(args.begin(), "ave");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  app.parse(static_cast<int>(argv.size()), argv.data());
}

TEST(SimCommand, WritesTheLogWithTheRequestedOptions) {
  AVE_REQUIRE_EGM96_GRID();
  const ave::test::ScratchDir dir;
  run({"sim", "--scenario", "pan", "--duration", "12", "--seed", "7", "--out", (dir / "out").string(),
       "--no-mag-disturbance", "--gnss-outage", "3,4", "--gnss-outage", "9.5,1", "--gnss-rate", "2"});
  const SimLog log = read_sim_log(dir / "out");
  EXPECT_EQ(log.options.scenario, Scenario::pan);
  EXPECT_EQ(log.options.duration_s, 12.0);
  EXPECT_EQ(log.options.seed, 7u);
  EXPECT_FALSE(log.options.mag.random_disturbances);
  EXPECT_TRUE(log.params.mag_disturbances.empty());
  ASSERT_EQ(log.options.gnss.outages.size(), 2u);
  EXPECT_EQ(log.options.gnss.outages[1].start_s, 9.5);
  // 2 Hz from 0.25 s over 12 s is 24 epochs; [3, 7) drops 8 and [9.5, 10.5) drops 2.
  EXPECT_EQ(log.gnss.size(), 14u);
  EXPECT_EQ(log.gyro.size(), 2401u);
}

TEST(SimCommand, BadArgumentsAreUsageOrInputErrors) {
  const ave::test::ScratchDir dir;
  const std::string out = (dir / "out").string();
  EXPECT_THROW(run({"sim", "--scenario", "fly", "--out", out}), CLI::ValidationError);
  EXPECT_THROW(run({"sim", "--duration", "0", "--out", out}), CLI::ValidationError);
  EXPECT_THROW(run({"sim"}), CLI::RequiredError);
  EXPECT_THROW(run({"sim", "--out", out, "--gnss-outage", "3"}), base::core::InputError);
  EXPECT_THROW(run({"sim", "--out", out, "--gnss-outage", "3,-1"}), base::core::InputError);
  EXPECT_THROW(run({"sim", "--out", out, "--anchor", "95,7"}), base::core::InputError);
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
}

} // namespace
} // namespace ave::fusion::sim
