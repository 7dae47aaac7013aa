#include "fusion/clock/clock_model.hpp"

#include "ave/base/core/error.hpp"

#include <gtest/gtest.h>

namespace ave::fusion {
namespace {

TEST(ClockModelOptions, RoundTripAndErrors) {
  clock::ClockModelOptions o;
  o.window_ns = 30'000'000'000;
  o.max_drift_ppm = 123.456;
  o.jump_confirm_points = 7;
  const clock::ClockModelOptions p = clock::ClockModelOptions::parse(o.to_string());
  EXPECT_EQ(p.to_string(), o.to_string());
  EXPECT_EQ(p.window_ns, o.window_ns);
  EXPECT_EQ(p.max_drift_ppm, o.max_drift_ppm);
  EXPECT_THROW(clock::ClockModelOptions::parse("window_nss=3\n"), base::core::InputError);
  EXPECT_THROW(clock::ClockModelOptions::parse("bucket_ns=0\n"), base::core::InputError);
  EXPECT_THROW(clock::ClockModelOptions::parse("window_ns=100\nbucket_ns=100\n"), base::core::InputError);
  clock::ClockModelOptions bad;
  bad.jump_threshold_ns = 0;
  EXPECT_THROW(clock::ClockModel{bad}, std::invalid_argument);
}

TEST(ClockModelOptions, ErrorsNameTheSourceLineAndRange) {
  try {
    clock::ClockModelOptions::parse("# comment\nwindow_ns=60000000000\njump_confirm_points=0\n", "clock.txt");
    FAIL() << "jump_confirm_points=0 was accepted";
  } catch (const base::core::InputError& e) {
    EXPECT_EQ(e.input(), "clock.txt");
    EXPECT_NE(std::string(e.what()).find("line 3"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("[1, 1000000]"), std::string::npos) << e.what();
  }
  try {
    clock::ClockModelOptions::parse("window_nss=3\n", "clock.txt");
    FAIL() << "a misspelt key was accepted";
  } catch (const base::core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("did you mean 'window_ns'"), std::string::npos) << e.what();
  }
}

} // namespace
} // namespace ave::fusion
