#include "ave/base/core/error.hpp"
#include "ave/app/scene/opensfm.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <numbers>

namespace {

using namespace ave;
constexpr double opensfm_deg = std::numbers::pi / 180.0;

// The Berlin README's table: centre lat/lon/h and optical-axis azimuth (true north) / elevation.
struct Expected {
  const char* name;
  double lat, lon, h, azimuth_true_deg, elevation_deg;
};
constexpr Expected berlin[] = {
    {"01.jpg", 52.5189218, 13.4003335, 31.04, 34.4, 23.2},
    {"02.jpg", 52.5189549, 13.4003666, 31.17, 32.5, 17.9},
    {"03.jpg", 52.5190017, 13.4004188, 31.77, 34.7, 30.4},
};

TEST(OpenSfm, BerlinShotsLoadWithTheirPosesAndFrustaPointWhereTheReadmeSays) {
  AVE_REQUIRE_SHARED_FILE(json, "data/photos/posed/opensfm-berlin/reconstruction_example.json");
  const base::geo::WorldFrame world(base::geo::Geodetic{52.51896296296295, 13.400376851851851});
  const auto r = app::scene::read_opensfm(json, world);
  ASSERT_EQ(r.shots.size(), 3u);
  EXPECT_GT(r.points_W_m.size(), 1000u);
  for (std::size_t i = 0; i < 3; ++i) {
    const auto& s = r.shots[i];
    const auto& e = berlin[i];
    EXPECT_EQ(s.name, e.name);
    const auto g = world.to_geodetic(s.pose_W.p_W_m.head<2>());
    EXPECT_NEAR(g.lat_deg, e.lat, 2e-7) << s.name;  // the README rounds to 1e-7 degrees
    EXPECT_NEAR(g.lon_deg, e.lon, 2e-7) << s.name;
    EXPECT_NEAR(s.pose_W.p_W_m.z(), e.h, 0.01) << s.name;
    const auto axis = world::camera::optical_axis_direction(s.pose_W);
    const double true_azimuth = axis.azimuth_grid_deg + world.grid_convergence_rad(g) / opensfm_deg;
    EXPECT_NEAR(true_azimuth, e.azimuth_true_deg, 0.06) << s.name;
    EXPECT_NEAR(axis.elevation_deg, e.elevation_deg, 0.06) << s.name;
    EXPECT_NEAR(s.intrinsics.fx_px, 0.8696658484855359 * 3264, 1e-6);
    EXPECT_EQ(s.intrinsics.width_px, 3264);
    EXPECT_NEAR(s.intrinsics.k1, 0.0885146, 1e-6);
    ASSERT_TRUE(s.capture_utc_ns);
    ASSERT_TRUE(s.compass_true_deg);
  }
  // The README: the phone compass reads about 20-27° clockwise of the SfM viewing direction.
  for (const auto& s : r.shots) {
    const auto g = world.to_geodetic(s.pose_W.p_W_m.head<2>());
    const double sfm = world::camera::optical_axis_direction(s.pose_W).azimuth_grid_deg + world.grid_convergence_rad(g) / opensfm_deg;
    EXPECT_GT(*s.compass_true_deg - sfm, 19.0);
    EXPECT_LT(*s.compass_true_deg - sfm, 28.0);
  }
  // Triangulated points lie in front of the cameras that see them: most points are ahead of 02.
  int ahead = 0;
  for (const auto& p : r.points_W_m) ahead += r.shots[1].pose_W.to_camera(p).z() > 0 ? 1 : 0;
  EXPECT_GT(ahead, static_cast<int>(r.points_W_m.size() * 9 / 10));
}

TEST(OpenSfm, BadFilesAreNamed) {
  test::ScratchDir dir;
  const base::geo::WorldFrame world(base::geo::Geodetic{52.5, 13.4});
  EXPECT_THROW(app::scene::read_opensfm(dir / "missing.json", world), base::core::InputError);
  const auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir / name) << text;
    return dir / name;
  };
  const auto garbage = write("g.json", "{not json");
  try {
    app::scene::read_opensfm(garbage, world);
    FAIL();
  } catch (const base::core::InputError& e) {
    EXPECT_EQ(e.input(), garbage.string());
  }
  EXPECT_THROW(app::scene::read_opensfm(write("a.json", "[]"), world), base::core::InputError);
  EXPECT_THROW(app::scene::read_opensfm(write("b.json", R"([{"reference_lla":{"latitude":52,"longitude":13,"altitude":0},
      "cameras":{"c":{"projection_type":"fisheye","width":10,"height":10,"focal":1}},
      "shots":{"x.jpg":{"camera":"c","rotation":[0,0,0],"translation":[0,0,0]}}}])"), world),
               base::core::InputError);
  EXPECT_THROW(app::scene::read_opensfm(write("c.json", R"([{"reference_lla":{"latitude":52,"longitude":13,"altitude":0},
      "cameras":{"c":{"width":10,"height":10,"focal":1}},
      "shots":{"x.jpg":{"camera":"c","rotation":[0,0],"translation":[0,0,0]}}}])"), world),
               base::core::InputError);
  EXPECT_THROW(app::scene::read_opensfm(write("d.json", R"([{"reference_lla":{"latitude":52,"longitude":13,"altitude":0},
      "cameras":{"c":{"width":10,"height":10,"focal":1}},
      "shots":{"x.jpg":{"camera":"nope","rotation":[0,0,0],"translation":[0,0,0]}}}])"), world),
               base::core::InputError);
}

} // namespace
