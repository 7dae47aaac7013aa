#include "fusion/clock/clock_model.hpp"
#include "fusion/clock/key_value_text.hpp"

#include "ave/base/core/error.hpp"

#include <gtest/gtest.h>

namespace ave::fusion {
namespace {

TEST(KeyValueText, SplitsTrimsAndSkipsComments) {
  const auto kv = clock::parse_key_values("# header\n a = 1 \n\nb=two # trailing\n", "t");
  ASSERT_EQ(kv.size(), 2u);
  EXPECT_EQ(kv[0].key, "a");
  EXPECT_EQ(kv[0].value, "1");
  EXPECT_EQ(kv[0].line, 2);
  EXPECT_EQ(kv[1].key, "b");
  EXPECT_EQ(kv[1].value, "two");
  EXPECT_EQ(kv[1].line, 4);
}

TEST(KeyValueText, RejectsMalformedLinesAndValues) {
  EXPECT_THROW(clock::parse_key_values("novalue\n", "t"), base::core::InputError);
  EXPECT_THROW(clock::parse_key_values("=3\n", "t"), base::core::InputError);
  const clock::KeyValue bad{"k", "1.5x", 1};
  EXPECT_THROW(clock::parse_double(bad, "t"), base::core::InputError);
  EXPECT_THROW(clock::parse_int64(clock::KeyValue{"k", "1.5", 1}, "t"), base::core::InputError);
  EXPECT_THROW(clock::parse_double(clock::KeyValue{"k", "nan", 1}, "t"), base::core::InputError);
  EXPECT_THROW(clock::parse_bool(clock::KeyValue{"k", "yes", 1}, "t"), base::core::InputError);
  EXPECT_TRUE(clock::parse_bool(clock::KeyValue{"k", "true", 1}, "t"));
  EXPECT_EQ(clock::parse_int64(clock::KeyValue{"k", "-42", 1}, "t"), -42);
}

TEST(KeyValueText, DoublesRoundTripExactly) {
  const double v = 0.1 + 0.2;
  EXPECT_EQ(clock::parse_double(clock::KeyValue{"k", clock::format_double(v), 1}, "t"), v);
}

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

} // namespace
} // namespace ave::fusion
