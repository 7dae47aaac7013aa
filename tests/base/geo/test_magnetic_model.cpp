// WMM2025 against two independent references:
//  - NOAA's published WMM2025 test values (declination, 0.01 degree; WMM2025_TEST_VALUES, the
//    report's table, plus four of the high-precision points), and
//  - the field components of the npm package `geomagnetism` 0.2.0 (an independent JavaScript
//    implementation that ../shared/data/geo/wmm/README.md names as the oracle), to 0.1 nT.
#include "ave/base/geo/magnetic_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

struct Point {
  double year, alt_km, lat_deg, lon_deg;
  double x_nT, y_nT, z_nT;      // north, east, down (geomagnetism 0.2.0)
  double declination_deg;       // NOAA's published value (2 decimals)
};

constexpr Point kPoints[] = {
    {2025.0, 0, 80, 0, 6521.599441612692, 145.88695646250997, 54791.50766318363, 1.28},
    {2025.0, 0, 0, 120, 39677.75500236646, -109.60630481782216, -10580.169831972153, -0.16},
    {2025.0, 0, -80, 240, 6117.548186372179, 15751.905837781549, -52022.519377651355, 68.78},
    {2025.0, 100, 80, 0, 6216.016442543415, 92.44402304303466, 52598.83144199079, 0.85},
    {2025.0, 100, 0, 120, 37688.58487413681, -96.23091600609766, -10152.065292175781, -0.15},
    {2025.0, 100, -80, 240, 5907.587666553179, 14780.259533429562, -49540.7141337889, 68.21},
    {2027.5, 0, 80, 0, 6500.825519799692, 294.53383851546005, 54869.355449949544, 2.59},
    {2027.5, 0, 0, 120, 39701.61515134801, -167.369100039813, -10381.784613380289, -0.24},
    {2027.5, 0, -80, 240, 6200.72951039297, 15730.289992897633, -51783.65131849647, 68.49},
    {2027.5, 100, 80, 0, 6196.738930347307, 233.77610159923424, 52670.4666805018, 2.16},
    {2027.5, 100, 0, 120, 37711.543260297636, -148.69762296162008, -9969.77759975286, -0.23},
    {2027.5, 100, -80, 240, 5983.976049937373, 14760.13597617984, -49317.67061643591, 67.93},
    {2025.0, 28, 89, -121, -255.38872909029467, -1482.4606278685997, 56194.28877198188, -99.77},
    {2025.0, 48, 80, -96, 1875.9823044441857, -1079.269389057646, 55623.044051640565, -29.91},
    {2025.0, 18, 0, 21, 29274.81188182715, 659.8001176675556, -14316.722539731683, 1.29},
    {2025.5, 6, -36, -137, 23781.931121942845, 8786.698927350313, -32577.518646754852, 20.28},
};

TEST(MagneticModel, MatchesPublishedTestValues) {
  const auto wmm = ave::base::geo::MagneticModel::wmm2025();
  for (const Point& p : kPoints) {
    SCOPED_TRACE(::testing::Message() << p.year << " " << p.alt_km << " km " << p.lat_deg << ", " << p.lon_deg);
    // The test heights are above the ellipsoid (WMM's "height above WGS84").
    const auto f = wmm.field(p.lat_deg, p.lon_deg, p.alt_km * 1000.0, p.year);
    EXPECT_NEAR(f.b_enu_uT.y() * 1e3, p.x_nT, 0.1);
    EXPECT_NEAR(f.b_enu_uT.x() * 1e3, p.y_nT, 0.1);
    EXPECT_NEAR(-f.b_enu_uT.z() * 1e3, p.z_nT, 0.1);
    EXPECT_NEAR(f.declination_rad / kDeg, p.declination_deg, 0.005 + 1e-9);
    const double h = std::hypot(p.x_nT, p.y_nT);
    EXPECT_NEAR(f.inclination_rad / kDeg, std::atan2(p.z_nT, h) / kDeg, 0.01);
    EXPECT_NEAR(f.total_uT * 1e3, std::sqrt(h * h + p.z_nT * p.z_nT), 0.1);
    EXPECT_NEAR(f.horizontal_uT * 1e3, h, 0.1);
  }
}

TEST(MagneticModel, BerlinIsPlausible) {
  // BROAD's lab (TU Berlin): the outdoor field is ~50 µT with a dip of ~68 degrees and a few
  // degrees of east declination.
  const auto f = ave::base::geo::MagneticModel::wmm2025().field(52.5125, 13.3269, 34.0 + 40.0, 2026.0);
  EXPECT_NEAR(f.total_uT, 50.0, 1.5);
  EXPECT_NEAR(f.inclination_rad / kDeg, 68.0, 1.0);
  EXPECT_GT(f.declination_rad / kDeg, 3.0);
  EXPECT_LT(f.declination_rad / kDeg, 7.0);
}

TEST(MagneticModel, PolesAreFinite) {
  const auto wmm = ave::base::geo::MagneticModel::wmm2025();
  for (double lat : {90.0, -90.0}) {
    const auto f = wmm.field(lat, 0.0, 0.0, 2026.0);
    EXPECT_TRUE(f.b_enu_uT.allFinite());
    EXPECT_GT(f.total_uT, 40.0);
  }
}

TEST(MagneticModel, RejectsBadArguments) {
  const auto wmm = ave::base::geo::MagneticModel::wmm2025();
  EXPECT_THROW(wmm.field(91.0, 0.0, 0.0, 2026.0), std::invalid_argument);
  EXPECT_THROW(wmm.field(std::nan(""), 0.0, 0.0, 2026.0), std::invalid_argument);
  EXPECT_THROW(wmm.field(0.0, INFINITY, 0.0, 2026.0), std::invalid_argument);
  EXPECT_THROW(wmm.field(0.0, 0.0, 2e6, 2026.0), std::invalid_argument);
  EXPECT_THROW(wmm.field(0.0, 0.0, 0.0, 2024.5), std::out_of_range);
  EXPECT_THROW(wmm.field(0.0, 0.0, 0.0, 2030.01), std::out_of_range);
  EXPECT_NO_THROW(wmm.field(0.0, 0.0, 0.0, 2025.0));
  EXPECT_NO_THROW(wmm.field(0.0, 0.0, 0.0, 2030.0));
}

} // namespace
