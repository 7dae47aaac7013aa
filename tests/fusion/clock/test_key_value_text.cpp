#include "ave/fusion/clock_model.hpp"
#include "ave/fusion/key_value_text.hpp"

#include "ave/core/error.hpp"

#include <gtest/gtest.h>

namespace ave::fusion {
namespace {

TEST(KeyValueText, SplitsTrimsAndSkipsComments) {
  const auto kv = parse_key_values("# header\n a = 1 \n\nb=two # trailing\n", "t");
  ASSERT_EQ(kv.size(), 2u);
  EXPECT_EQ(kv[0].key, "a");
  EXPECT_EQ(kv[0].value, "1");
  EXPECT_EQ(kv[0].line, 2);
  EXPECT_EQ(kv[1].key, "b");
  EXPECT_EQ(kv[1].value, "two");
  EXPECT_EQ(kv[1].line, 4);
}

TEST(KeyValueText, RejectsMalformedLinesAndValues) {
  EXPECT_THROW(parse_key_values("novalue\n", "t"), InputError);
  EXPECT_THROW(parse_key_values("=3\n", "t"), InputError);
  const KeyValue bad{"k", "1.5x", 1};
  EXPECT_THROW(parse_double(bad, "t"), InputError);
  EXPECT_THROW(parse_int64(KeyValue{"k", "1.5", 1}, "t"), InputError);
  EXPECT_THROW(parse_double(KeyValue{"k", "nan", 1}, "t"), InputError);
  EXPECT_THROW(parse_bool(KeyValue{"k", "yes", 1}, "t"), InputError);
  EXPECT_TRUE(parse_bool(KeyValue{"k", "true", 1}, "t"));
  EXPECT_EQ(parse_int64(KeyValue{"k", "-42", 1}, "t"), -42);
}

TEST(KeyValueText, DoublesRoundTripExactly) {
  const double v = 0.1 + 0.2;
  EXPECT_EQ(parse_double(KeyValue{"k", format_double(v), 1}, "t"), v);
}

TEST(ClockModelOptions, RoundTripAndErrors) {
  ClockModelOptions o;
  o.window_ns = 30'000'000'000;
  o.max_drift_ppm = 123.456;
  o.jump_confirm_points = 7;
  const ClockModelOptions p = ClockModelOptions::parse(o.to_string());
  EXPECT_EQ(p.to_string(), o.to_string());
  EXPECT_EQ(p.window_ns, o.window_ns);
  EXPECT_EQ(p.max_drift_ppm, o.max_drift_ppm);
  EXPECT_THROW(ClockModelOptions::parse("window_nss=3\n"), InputError);
  EXPECT_THROW(ClockModelOptions::parse("bucket_ns=0\n"), InputError);
  EXPECT_THROW(ClockModelOptions::parse("window_ns=100\nbucket_ns=100\n"), InputError);
  ClockModelOptions bad;
  bad.jump_threshold_ns = 0;
  EXPECT_THROW(ClockModel{bad}, std::invalid_argument);
}

} // namespace
} // namespace ave::fusion
