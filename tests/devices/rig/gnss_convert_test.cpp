#include "devices/rig/gnss_convert.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace ave::devices {
namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

rig::GpsdTpv base() {
  rig::GpsdTpv t;
  t.mode = 3;
  t.time_utc_ns = 1'711'195'390'000'000'000;
  t.lat_deg = 48.1173;
  t.lon_deg = 11.5166667;
  t.alt_hae_m = 592.3;
  t.alt_msl_m = 545.4;
  t.geoid_sep_m = 46.9;
  t.eph_m = 17.1;
  t.epv_m = 48.3;
  t.epx_m = t.epy_m = nan;
  t.track_deg = 90.0;
  t.speed_m_s = 5.0;
  t.climb_m_s = 0.5;
  t.eps_m_s = nan;
  return t;
}

TEST(GnssConvert, ThreeDFixFromGpsdsErrorModel) {
  rig::GnssConvertStats st;
  const auto fix = rig::gpsd_to_fix(base(), std::nullopt, 42, {}, st);
  ASSERT_TRUE(fix);
  EXPECT_EQ(fix->t.device_ns, 1'711'195'390'000'000'000);
  EXPECT_EQ(fix->t.host_ns, 42);
  EXPECT_DOUBLE_EQ(fix->lat_deg, 48.1173);
  EXPECT_DOUBLE_EQ(fix->h_ellipsoid_m, 592.3);
  EXPECT_NEAR(fix->horizontal_accuracy_m, 17.1 / 2.4477, 1e-3);  // eph: 2D 95% radial
  EXPECT_NEAR(fix->vertical_accuracy_m, 48.3 / 1.96, 1e-2);      // epv: 1D 95%
  EXPECT_FALSE(fix->velocity_enu_m_s);                           // no eps, no fallback
  EXPECT_EQ(st.velocity_omitted, 1u);
  EXPECT_EQ(st.fixes, 1u);
}

TEST(GnssConvert, GstGivesOneSigmaWhenFresh) {
  rig::GnssConvertStats st;
  rig::GpsdGst gst{base().time_utc_ns - 1'000'000'000, 1.2, 1.4, 2.6};
  auto fix = rig::gpsd_to_fix(base(), gst, 0, {}, st);
  ASSERT_TRUE(fix);
  EXPECT_NEAR(fix->horizontal_accuracy_m, std::sqrt((1.2 * 1.2 + 1.4 * 1.4) / 2), 1e-12);
  EXPECT_DOUBLE_EQ(fix->vertical_accuracy_m, 2.6);
  EXPECT_EQ(st.gst_used, 1u);
  gst.time_utc_ns -= 2'000'000'000;  // 3 s old: not this fix's
  fix = rig::gpsd_to_fix(base(), gst, 0, {}, st);
  ASSERT_TRUE(fix);
  EXPECT_NEAR(fix->horizontal_accuracy_m, 17.1 / 2.4477, 1e-3);
  EXPECT_EQ(st.gst_used, 1u);
}

TEST(GnssConvert, HeightFallbacks) {
  rig::GnssConvertStats st;
  auto t = base();
  t.alt_hae_m = nan;
  auto fix = rig::gpsd_to_fix(t, std::nullopt, 0, {}, st);
  ASSERT_TRUE(fix);
  EXPECT_NEAR(fix->h_ellipsoid_m, 545.4 + 46.9, 1e-9);
  EXPECT_EQ(st.height_from_msl, 1u);
  t.geoid_sep_m = nan;
  fix = rig::gpsd_to_fix(t, std::nullopt, 0, {}, st);
  ASSERT_TRUE(fix);
  EXPECT_TRUE(std::isnan(fix->h_ellipsoid_m));
  EXPECT_TRUE(std::isnan(fix->vertical_accuracy_m));
  EXPECT_EQ(st.height_missing, 1u);
  t = base();
  t.mode = 2;  // 2D: any altitude is stale
  fix = rig::gpsd_to_fix(t, std::nullopt, 0, {}, st);
  ASSERT_TRUE(fix);
  EXPECT_TRUE(std::isnan(fix->h_ellipsoid_m));
  EXPECT_EQ(st.height_missing, 2u);
}

TEST(GnssConvert, VelocityInEnu) {
  rig::GnssConvertStats st;
  auto t = base();
  t.eps_m_s = 0.98;
  auto fix = rig::gpsd_to_fix(t, std::nullopt, 0, {}, st);
  ASSERT_TRUE(fix && fix->velocity_enu_m_s);
  EXPECT_NEAR(fix->velocity_enu_m_s->x(), 5.0, 1e-12);  // track 90: due east
  EXPECT_NEAR(fix->velocity_enu_m_s->y(), 0.0, 1e-12);
  EXPECT_NEAR(fix->velocity_enu_m_s->z(), 0.5, 1e-12);
  EXPECT_NEAR(fix->speed_accuracy_m_s, 0.5, 1e-3);
  t = base();
  t.track_deg = 225.0;
  rig::GnssConvertOptions opt;
  opt.fallback_speed_sigma_m_s = 0.3;
  fix = rig::gpsd_to_fix(t, std::nullopt, 0, opt, st);
  ASSERT_TRUE(fix && fix->velocity_enu_m_s);
  EXPECT_NEAR(fix->velocity_enu_m_s->x(), -5.0 / std::sqrt(2.0), 1e-12);  // south-west
  EXPECT_NEAR(fix->velocity_enu_m_s->y(), -5.0 / std::sqrt(2.0), 1e-12);
  EXPECT_DOUBLE_EQ(fix->speed_accuracy_m_s, 0.3);
  t.climb_m_s = nan;
  fix = rig::gpsd_to_fix(t, std::nullopt, 0, opt, st);
  ASSERT_TRUE(fix);
  EXPECT_FALSE(fix->velocity_enu_m_s);
}

TEST(GnssConvert, UnusableReportsAreCounted) {
  rig::GnssConvertStats st;
  auto t = base();
  t.mode = 1;
  EXPECT_FALSE(rig::gpsd_to_fix(t, std::nullopt, 0, {}, st));
  t = base();
  t.lat_deg = nan;
  EXPECT_FALSE(rig::gpsd_to_fix(t, std::nullopt, 0, {}, st));
  EXPECT_EQ(st.no_fix, 2u);
  t = base();
  t.lat_deg = 91;
  EXPECT_FALSE(rig::gpsd_to_fix(t, std::nullopt, 0, {}, st));
  EXPECT_EQ(st.out_of_range, 1u);
  t = base();
  t.time_utc_ns = 0;
  EXPECT_FALSE(rig::gpsd_to_fix(t, std::nullopt, 0, {}, st));
  EXPECT_EQ(st.no_time, 1u);
  t = base();
  t.eph_m = nan;
  EXPECT_FALSE(rig::gpsd_to_fix(t, std::nullopt, 0, {}, st));
  EXPECT_EQ(st.no_accuracy, 1u);
  t.epx_m = 3.0;
  t.epy_m = 4.0;
  const auto fix = rig::gpsd_to_fix(t, std::nullopt, 0, {}, st);
  ASSERT_TRUE(fix);
  EXPECT_NEAR(fix->horizontal_accuracy_m, std::sqrt(12.5) / 1.96, 1e-3);
  EXPECT_EQ(st.fixes, 1u);
}

} // namespace
} // namespace ave::devices
