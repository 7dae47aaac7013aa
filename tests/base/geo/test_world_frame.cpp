// WorldFrame W and float_offset: the anchor is the origin, distances on the ground become
// k-scaled grid distances rotated by the meridian convergence, worlds keep their hemisphere.
#include "ave/base/geo/world_frame.hpp"

#include "test_support.hpp"
#include "tool_runner.hpp"

#include <gtest/gtest.h>

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wshadow"
#include <GeographicLib/Geodesic.hpp>
#pragma GCC diagnostic pop

#include <cmath>
#include <iostream>
#include <numbers>
#include <stdexcept>

namespace ave::base::geo {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

const Geodetic kMonaco{43.7314, 7.4197};        // west of zone 32's central meridian (9°E)
const Geodetic kBerlin{52.5189218, 13.4003335};  // west of zone 33's central meridian (15°E)
const Geodetic kVienna{48.2082, 16.3738};        // east of zone 33's central meridian (15°E)
const Geodetic kKilimanjaro{-3.0674, 37.3556};   // near the equator, south, west of zone 37's (39°E)
const Geodetic kPerth{-31.95, 115.86};           // south, west of zone 50's central meridian (117°E)

// The point `distance_m` from `from` along the geodesic with true azimuth `azimuth_deg`.
Geodetic geodesic_direct(const Geodetic& from, double azimuth_deg, double distance_m) {
  Geodetic to;
  GeographicLib::Geodesic::WGS84().Direct(from.lat_deg, from.lon_deg, azimuth_deg, distance_m, to.lat_deg, to.lon_deg);
  return to;
}

TEST(WorldFrame, AnchorIsTheOrigin) {
  for (const auto& anchor : {kMonaco, kBerlin, kPerth, Geodetic{89.0, 20.0}, Geodetic{-85.0, -60.0}}) {
    const WorldFrame w(anchor);
    const auto xy = w.to_local_m(anchor);
    EXPECT_NEAR(xy.x(), 0.0, 1e-9);
    EXPECT_NEAR(xy.y(), 0.0, 1e-9);
    const auto back = w.to_geodetic(Eigen::Vector2d::Zero());
    EXPECT_NEAR(back.lat_deg, anchor.lat_deg, 1e-11);
    EXPECT_NEAR(back.lon_deg, anchor.lon_deg, 1e-11);
  }
  EXPECT_EQ(WorldFrame(kMonaco).projection().zone(), (UtmZone{32, true}));
  EXPECT_EQ(WorldFrame(kPerth).projection().zone(), (UtmZone{50, false}));
  EXPECT_EQ(WorldFrame(Geodetic{89.0, 20.0}).projection().zone(), (UtmZone{0, true}));
}

// Mean radius of curvature sqrt(ρν) of the WGS84 ellipsoid at a latitude, metres.
double mean_radius_m(double lat_deg) {
  constexpr double a = 6378137.0, e2 = 0.00669437999014;
  const double w = 1.0 - e2 * std::pow(std::sin(lat_deg * kDegToRad), 2);
  return std::sqrt(a / std::sqrt(w) * a * (1.0 - e2) / std::pow(w, 1.5));
}

// The grid length of a geodesic of ground length L: L times the mean of k along it (Simpson's
// rule, exact for k's quadratic growth away from the central meridian).
double grid_length_m(const WorldFrame& w, const Geodetic& from, double azimuth_deg, double length_m) {
  const auto k = [&](double s_m) { return w.projection().forward(geodesic_direct(from, azimuth_deg, s_m)).scale; };
  return length_m * (k(0.0) + 4.0 * k(0.5 * length_m) + k(length_m)) / 6.0;
}

// A geodesic leaving the anchor at true azimuth α is, in W, nearly a straight segment of grid
// length L·k at grid bearing α - γ. What is left is the arc-to-chord correction of the transverse
// Mercator: the chord's bearing differs from the projected geodesic's initial bearing by
// δ = ΔN (2 x1 + x2) / (6 R²) (x: distance from the central meridian), which moves the end of a
// 1 km segment sideways by up to ~2 mm for x ≈ 200 km. The test predicts that offset and checks
// the remainder to 0.1 mm: a convergence off by 1e-7 rad, or of the wrong sign, fails it.
TEST(WorldFrame, GeodesicsLandAtScaledDistanceRotatedByConvergence) {
  double max_residual_m = 0, max_arc_to_chord_m = 0;
  for (const auto& anchor : {kMonaco, kBerlin, kVienna, kKilimanjaro, kPerth}) {
    const WorldFrame w(anchor);
    const double gamma_rad = w.grid_convergence_rad(anchor);
    const double x1_m = w.origin_easting_m() - 500'000.0;
    const double r_m = mean_radius_m(anchor.lat_deg) * 0.9996;  // grid units
    for (double length_m : {100.0, 1000.0}) {
      for (double azimuth_deg : {90.0, 0.0, 30.0, 200.0, 300.0}) {
        SCOPED_TRACE("anchor " + test::num(anchor.lat_deg) + " " + test::num(anchor.lon_deg) + " azimuth " +
                     test::num(azimuth_deg) + " length " + test::num(length_m));
        const double grid_bearing_rad = azimuth_deg * kDegToRad - gamma_rad;
        const Eigen::Vector2d straight = grid_length_m(w, anchor, azimuth_deg, length_m) *
                                         Eigen::Vector2d(std::sin(grid_bearing_rad), std::cos(grid_bearing_rad));
        const Eigen::Vector2d got = w.to_local_m(geodesic_direct(anchor, azimuth_deg, length_m));
        const double delta_rad = got.y() * (2.0 * x1_m + (x1_m + got.x())) / (6.0 * r_m * r_m);
        const double arc_to_chord_m = std::abs(delta_rad) * length_m;
        // The sideways offset between the chord and the straight line at the initial bearing.
        const Eigen::Vector2d d = got - straight;
        const double along_m = d.dot(straight.normalized());
        const double across_m = std::sqrt(std::max(0.0, d.squaredNorm() - along_m * along_m));
        EXPECT_LT(std::abs(along_m), 1e-4);
        EXPECT_NEAR(across_m, arc_to_chord_m, 1e-4);
        max_residual_m = std::max({max_residual_m, std::abs(along_m), std::abs(across_m - arc_to_chord_m)});
        max_arc_to_chord_m = std::max(max_arc_to_chord_m, arc_to_chord_m);
      }
    }
  }
  // The simplest case spelled out: 1 km due east of Monaco lands at x = 1000·k·cos γ, and as
  // γ ≈ -1.09° there (west of 9°E), true east points grid-south of grid east.
  const WorldFrame w(kMonaco);
  const auto east = w.to_local_m(geodesic_direct(kMonaco, 90.0, 1000.0));
  EXPECT_NEAR(east.x(), grid_length_m(w, kMonaco, 90.0, 1000.0) * std::cos(w.grid_convergence_rad(kMonaco)), 1e-4);
  EXPECT_LT(east.y(), -15.0);
  std::cout << "WorldFrame geodesics (100 m, 1 km): max residual " << max_residual_m * 1e3
            << " mm after the arc-to-chord correction (up to " << max_arc_to_chord_m * 1e3 << " mm)\n";
}

// GeographicLib's γ: the bearing of grid north clockwise from true north. It is positive east of
// the central meridian in the northern hemisphere and west of it in the southern one.
TEST(WorldFrame, GridConvergenceSignAndValueMatchGeoConvert) {
  struct Case {
    Geodetic p;
    double sign;
  };
  const Case cases[] = {
      {kMonaco, -1.0},        // north, west of 9°E
      {{43.7, 10.5}, +1.0},   // north, east of 9°E
      {{-31.95, 115.86}, +1.0},  // south, west of 117°E
      {{-31.95, 118.5}, -1.0},   // south, east of 117°E
  };
  const bool have_geoconvert = ave::test::program_available("GeoConvert");
  for (const auto& c : cases) {
    const WorldFrame w(c.p);
    const double gamma_rad = w.grid_convergence_rad(c.p);
    EXPECT_GT(gamma_rad * c.sign, 0.0) << c.p.lat_deg << " " << c.p.lon_deg;
    // |γ| ≈ |Δλ| sin φ to first order.
    const double cm_deg = -183.0 + 6.0 * w.projection().zone().zone;
    EXPECT_NEAR(gamma_rad, (c.p.lon_deg - cm_deg) * kDegToRad * std::sin(c.p.lat_deg * kDegToRad), 2e-4);
    if (have_geoconvert) {
      const auto out = test::run_filter("GeoConvert -c -p 8", {test::num(c.p.lat_deg) + " " + test::num(c.p.lon_deg)});
      ASSERT_EQ(out.size(), 1U);
      EXPECT_NEAR(gamma_rad, std::stod(test::fields(out.at(0)).at(0)) * kDegToRad, 1e-11);
    }
  }
  if (!have_geoconvert) GTEST_SKIP() << "sign checked; GeoConvert (geographiclib-tools) is not installed for the values";
}

// A world near the equator keeps its hemisphere: across the equator y stays continuous.
TEST(WorldFrame, HemisphereCrossingInAForcedZone) {
  const Geodetic north_anchor{0.3, 9.2}, south_point{-0.3, 9.2};
  const WorldFrame north(north_anchor);
  ASSERT_EQ(north.projection().zone(), (UtmZone{32, true}));
  const auto y_south = north.to_local_m(south_point);
  EXPECT_NEAR(y_south.y(), -2.0 * 0.3 * 110'574.0, 50.0);  // ~110.574 km per degree at the equator
  const auto back = north.to_geodetic(y_south);
  EXPECT_NEAR(back.lat_deg, south_point.lat_deg, 1e-11);
  EXPECT_NEAR(back.lon_deg, south_point.lon_deg, 1e-11);

  // The mirror world, anchored in the south: by the projection's symmetry y flips sign exactly.
  const WorldFrame south(south_point);
  ASSERT_EQ(south.projection().zone(), (UtmZone{32, false}));
  const auto y_north = south.to_local_m(north_anchor);
  EXPECT_NEAR(y_north.y(), -y_south.y(), 1e-6);
  EXPECT_NEAR(y_north.x(), y_south.x(), 1e-6);

  // A forced zone: the point in the southern hemisphere, projected in 32N, against GeoConvert.
  if (!ave::test::program_available("GeoConvert")) GTEST_SKIP() << "GeoConvert (geographiclib-tools) is not installed";
  const WorldFrame forced(north_anchor, UtmZone{32, true});
  const auto out = test::run_filter("GeoConvert -u -p 6 -z 32n", {"-0.3 9.2", "0.3 9.2"});
  ASSERT_EQ(out.size(), 2U);
  const double dn_ref = std::stod(test::fields(out[0]).at(2)) - std::stod(test::fields(out[1]).at(2));
  EXPECT_NEAR(forced.to_local_m(south_point).y(), dn_ref, 1e-5);
  EXPECT_LT(std::stod(test::fields(out[0]).at(2)), 0.0);  // GeoConvert agrees: a negative northing
}

TEST(WorldFrame, ZoneBoundaryStraddleStaysInTheAnchorsZone) {
  // Anchor just east of 12°E (zone 33); a point 20 km west of it lies in zone 32 but is still
  // projected in 33, with the same scale as its neighbours.
  const Geodetic anchor{45.0, 12.05};
  const WorldFrame w(anchor);
  ASSERT_EQ(w.projection().zone(), (UtmZone{33, true}));
  const Geodetic west = geodesic_direct(anchor, 270.0, 20'000.0);
  ASSERT_EQ(UtmProjection::standard_zone(west).zone, 32);
  const auto xy = w.to_local_m(west);
  EXPECT_NEAR(xy.norm(), grid_length_m(w, anchor, 270.0, 20'000.0), 2e-3);
  const auto back = w.to_geodetic(xy);
  EXPECT_NEAR(back.lat_deg, west.lat_deg, 1e-11);
  EXPECT_NEAR(back.lon_deg, west.lon_deg, 1e-11);
}

TEST(WorldFrame, InvalidInputThrows) {
  EXPECT_THROW(WorldFrame({90.5, 0.0}), std::invalid_argument);
  EXPECT_THROW(WorldFrame({NAN, 0.0}), std::invalid_argument);
  EXPECT_THROW(WorldFrame({0.0, NAN}), std::invalid_argument);
  EXPECT_THROW(WorldFrame({NAN, 0.0}, UtmZone{32, true}), std::invalid_argument);
  EXPECT_THROW(WorldFrame(kMonaco, UtmZone{33, true}), std::invalid_argument);  // easting < 0
  EXPECT_THROW(WorldFrame(kMonaco, UtmZone{61, true}), std::invalid_argument);
  const WorldFrame w(kMonaco);
  EXPECT_THROW(w.to_local_m({91.0, 7.0}), std::invalid_argument);
  EXPECT_THROW(w.to_local_m({NAN, 7.0}), std::invalid_argument);
  EXPECT_THROW(w.to_geodetic({NAN, 0.0}), std::invalid_argument);
  EXPECT_THROW(w.to_geodetic({-500'000.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(w.grid_convergence_rad({NAN, 7.0}), std::invalid_argument);
  const WorldFrame polar({88.0, 0.0});
  EXPECT_THROW(polar.to_local_m({-88.0, 0.0}), std::invalid_argument);
}

TEST(FloatOffset, WithinRangeIsAccurateBeyondItThrows) {
  const Eigen::Vector3d origin(1'234.5, -6'789.25, 12.0);
  const Eigen::Vector3d near_p = origin + Eigen::Vector3d(10.125, -3.5, 0.25);
  EXPECT_EQ(float_offset(near_p, origin), Eigen::Vector3f(10.125f, -3.5f, 0.25f));  // exact in binary
  // Near the limit the float error stays within half a float ulp at 100 km (3.9 mm).
  const Eigen::Vector3d far_d(99'999.123456, -99'999.987654, 54'321.0123);
  const Eigen::Vector3f f = float_offset(origin + far_d, origin);
  EXPECT_LT((f.cast<double>() - far_d).cwiseAbs().maxCoeff(), 3.91e-3);
  EXPECT_THROW(float_offset(origin + Eigen::Vector3d(100'000.001, 0, 0), origin), std::out_of_range);
  EXPECT_THROW(float_offset(origin + Eigen::Vector3d(0, -100'000.001, 0), origin), std::out_of_range);
  EXPECT_THROW(float_offset(origin + Eigen::Vector3d(0, 0, 1e6), origin), std::out_of_range);
  EXPECT_THROW(float_offset(Eigen::Vector3d(NAN, 0, 0), origin), std::out_of_range);
  EXPECT_THROW(float_offset(Eigen::Vector3d(0, 0, NAN), origin), std::out_of_range);
  EXPECT_THROW(float_offset(Eigen::Vector3d(INFINITY, 0, 0), origin), std::out_of_range);
  // A tighter range, as a tile origin would use.
  EXPECT_NO_THROW(float_offset(origin + Eigen::Vector3d(999.0, 0, 0), origin, 1'000.0));
  EXPECT_THROW(float_offset(origin + Eigen::Vector3d(1'001.0, 0, 0), origin, 1'000.0), std::out_of_range);
}

} // namespace
} // namespace ave::base::geo
