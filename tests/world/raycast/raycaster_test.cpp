#include "ave/world/raycast/raycaster.hpp"

#include "ave/world/synth/synth_town.hpp"
#include "ave/world/build/world_builder.hpp"
#include "test_support.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <cstdio>
#include <cmath>
#include <memory>
#include <numbers>
#include <random>

namespace ave::world {
namespace {

// A closed axis-aligned box, counter-clockwise seen from outside (outward normals).
model::Mesh box_mesh(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  model::Mesh m;
  const auto quad = [&m](const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                         const Eigen::Vector3d& d) {
    const auto base = static_cast<std::uint32_t>(m.positions_m.size());
    m.positions_m.insert(m.positions_m.end(), {a, b, c, d});
    m.indices.insert(m.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
  };
  const double x0 = lo.x(), y0 = lo.y(), z0 = lo.z(), x1 = hi.x(), y1 = hi.y(), z1 = hi.z();
  using V = Eigen::Vector3d;
  quad(V(x0, y0, z0), V(x0, y1, z0), V(x1, y1, z0), V(x1, y0, z0));  // floor, -z
  quad(V(x0, y0, z1), V(x1, y0, z1), V(x1, y1, z1), V(x0, y1, z1));  // roof, +z
  quad(V(x0, y0, z0), V(x1, y0, z0), V(x1, y0, z1), V(x0, y0, z1));  // -y
  quad(V(x1, y0, z0), V(x1, y1, z0), V(x1, y1, z1), V(x1, y0, z1));  // +x
  quad(V(x1, y1, z0), V(x0, y1, z0), V(x0, y1, z1), V(x1, y1, z1));  // +y
  quad(V(x0, y1, z0), V(x0, y0, z0), V(x0, y0, z1), V(x0, y1, z1));  // -x
  return m;
}

// A flat square of terrain at height z, facing up.
model::Mesh flat_terrain(double half_size_m, double z) {
  model::Mesh m;
  m.positions_m = {{-half_size_m, -half_size_m, z}, {half_size_m, -half_size_m, z},
                   {half_size_m, half_size_m, z}, {-half_size_m, half_size_m, z}};
  m.indices = {0, 1, 2, 0, 2, 3};
  return m;
}

model::BuiltBuilding building(std::int64_t id, model::Mesh mesh, std::int64_t part_id = 0) {
  model::BuiltBuilding b;
  b.id = model::OsmId{model::OsmType::way, id};
  model::BuiltVolume v;
  v.id = model::OsmId{model::OsmType::way, part_id == 0 ? id : part_id};
  v.mesh = std::move(mesh);
  b.volumes.push_back(std::move(v));
  return b;
}

// Terrain at z = 0 (200 m square), a box building w10 over x in [10, 20], y in [-5, 5], z in
// [0, 8], and a gabled roof w20 (slopes of ±40°) and an overhang (a part w31 of w30 starting 3 m
// up, so its floor faces down).
model::WorldModel hand_made_world() {
  model::WorldModel w;
  w.terrain = flat_terrain(100.0, 0.0);
  w.buildings.push_back(building(10, box_mesh({10, -5, 0}, {20, 5, 8})));
  // Gable: two slopes meeting at a ridge along y at x = -20, 4 m wide each side, ridge 3.36 m
  // above the eaves at z = 6 (tan 40° · 4 m).
  const double ridge = 6.0 + 4.0 * std::tan(40.0 * std::numbers::pi / 180.0);
  model::Mesh gable;
  gable.positions_m = {{-24, -5, 6}, {-20, -5, ridge}, {-20, 5, ridge}, {-24, 5, 6},
                       {-20, -5, ridge}, {-16, -5, 6}, {-16, 5, 6}, {-20, 5, ridge}};
  // Counter-clockwise from above-outside: west slope faces -x/+z, east slope +x/+z.
  gable.indices = {0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7};
  // Check the winding gives upward normals (the test builds its own truth).
  for (std::size_t t = 0; t < gable.indices.size(); t += 3) {
    const Eigen::Vector3d n = (gable.positions_m[gable.indices[t + 1]] - gable.positions_m[gable.indices[t]])
                                  .cross(gable.positions_m[gable.indices[t + 2]] - gable.positions_m[gable.indices[t]]);
    if (n.z() < 0) std::swap(gable.indices[t + 1], gable.indices[t + 2]);
  }
  w.buildings.push_back(building(20, std::move(gable)));
  w.buildings.push_back(building(30, box_mesh({-5, 30, 3}, {5, 40, 6}), 31));
  return w;
}

TEST(Raycaster, HitsAKnownWallAtTheKnownDistance) {
  const raycast::WorldRaycaster rc(hand_made_world());
  EXPECT_EQ(rc.stats().triangles, 2U + 12U + 4U + 12U);
  const auto hit = rc.cast({0, 0, 1.5}, {1, 0, 0});
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->distance_m, 10.0, 1e-12);
  EXPECT_TRUE(hit->point_W_m.isApprox(Eigen::Vector3d(10, 0, 1.5), 1e-12));
  EXPECT_TRUE(hit->normal_W.isApprox(Eigen::Vector3d(-1, 0, 0), 1e-12));
  EXPECT_EQ(hit->kind, raycast::SurfaceKind::building_wall);
  EXPECT_TRUE(hit->front_face);
  ASSERT_TRUE(hit->building);
  EXPECT_EQ(hit->building->to_string(), "w10");
  // A non-unit direction gives the same distance in metres; an oblique one the cosine law.
  const auto scaled = rc.cast({0, 0, 1.5}, {7, 0, 0});
  ASSERT_TRUE(scaled);
  EXPECT_NEAR(scaled->distance_m, 10.0, 1e-12);
  const auto oblique = rc.cast({0, 0, 1.5}, {1, 0.3, 0});
  ASSERT_TRUE(oblique);
  EXPECT_NEAR(oblique->distance_m, 10.0 * std::hypot(1.0, 0.3), 1e-9);
}

TEST(Raycaster, ClassifiesRoofWallTerrainAndFloor) {
  const raycast::WorldRaycaster rc(hand_made_world());
  const Eigen::Vector3d down(0, 0, -1);
  // Straight down onto the flat roof.
  auto h = rc.cast({15, 0, 50}, down);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->kind, raycast::SurfaceKind::building_roof);
  EXPECT_NEAR(h->distance_m, 42.0, 1e-12);
  EXPECT_TRUE(h->normal_W.isApprox(Eigen::Vector3d::UnitZ(), 1e-12));
  // Onto the 40° gable: a roof, normal tilted by 40° from up.
  h = rc.cast({-22, 0, 50}, down);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->kind, raycast::SurfaceKind::building_roof);
  EXPECT_EQ(h->building->to_string(), "w20");
  EXPECT_NEAR(std::acos(h->normal_W.z()) * 180.0 / std::numbers::pi, 40.0, 1e-9);
  EXPECT_NEAR(h->point_W_m.z(), 6.0 + 2.0 * std::tan(40.0 * std::numbers::pi / 180.0), 1e-9);
  // Next to the buildings: terrain at z = 0.
  h = rc.cast({0, -50, 30}, down);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->kind, raycast::SurfaceKind::terrain);
  EXPECT_FALSE(h->building);
  EXPECT_NEAR(h->point_W_m.z(), 0.0, 1e-12);
  // From under the overhang (part w31 of w30, 3 m up) upwards: its floor.
  h = rc.cast({0, 35, 1}, {0, 0, 1});
  ASSERT_TRUE(h);
  EXPECT_EQ(h->kind, raycast::SurfaceKind::building_floor);
  EXPECT_EQ(h->building->to_string(), "w30");
  EXPECT_EQ(h->volume->to_string(), "w31");
  EXPECT_NEAR(h->distance_m, 2.0, 1e-12);
  EXPECT_TRUE(h->front_face);
  // The threshold decides: with walls allowed up to |n.z| 0.8, the 40° gable (n.z 0.766) is a wall.
  raycast::RaycastOptions steep;
  steep.wall_max_abs_normal_z = 0.8;
  const raycast::WorldRaycaster rc_steep(hand_made_world(), steep);
  h = rc_steep.cast({-22, 0, 50}, down);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->kind, raycast::SurfaceKind::building_wall);
}

TEST(Raycaster, MissesAndRangeLimits) {
  const raycast::WorldRaycaster rc(hand_made_world());
  EXPECT_FALSE(rc.cast({0, 0, 1.5}, {0, 0, 1}));          // sky
  EXPECT_FALSE(rc.cast({0, 0, 1.5}, {-1, 0, 0.01}));      // away from everything, slightly up
  EXPECT_FALSE(rc.cast({0, 0, 1.5}, {1, 0, 0}, 9.99));    // the wall is 10 m away
  EXPECT_TRUE(rc.cast({0, 0, 1.5}, {1, 0, 0}, 10.0));     // the range is inclusive
  // Starting past the near wall (min distance 10.5 m): the far wall at 20 m, from inside.
  const auto far = rc.cast({0, 0, 1.5}, {1, 0, 0}, 30.0, 10.5);
  ASSERT_TRUE(far);
  EXPECT_NEAR(far->distance_m, 20.0, 1e-12);
  EXPECT_FALSE(far->front_face);
  EXPECT_FALSE(rc.cast({0, 0, 1.5}, {1, 0, 0}, 19.9, 10.5));
  EXPECT_THROW((void)rc.cast({0, 0, 0}, {0, 0, 0}), std::invalid_argument);
  EXPECT_THROW((void)rc.cast({NAN, 0, 0}, {1, 0, 0}), std::invalid_argument);
}

TEST(Raycaster, ParallelRaysDoNotHitTheFaceTheyRunAlong) {
  // A lone wall (one quad in the plane x = 0) and a ground plane: rays in their planes miss them.
  model::WorldModel w;
  model::Mesh wall;
  wall.positions_m = {{0, -5, 0}, {0, 5, 0}, {0, 5, 5}, {0, -5, 5}};
  wall.indices = {0, 1, 2, 0, 2, 3};
  w.buildings.push_back(building(1, wall));
  const raycast::WorldRaycaster rc(w);
  EXPECT_FALSE(rc.cast({0, -20, 2}, {0, 1, 0}));
  EXPECT_FALSE(rc.cast({0, -20, 2}, {0, 1, 0.01}));  // still in the plane x = 0
  ASSERT_TRUE(rc.cast({-1, -20, 2}, {0.05, 1, 0}));  // leaves the plane: hits at x = 0
  const raycast::WorldRaycaster plane = raycast::WorldRaycaster::ground_plane(0.0);
  EXPECT_FALSE(plane.cast({0, 0, 0}, {1, 0, 0}));
  EXPECT_FALSE(plane.cast({0, 0, 1}, {1, 1, 0}));
}

TEST(Raycaster, FromInsideABuildingTheWallIsHitFromBehind) {
  const raycast::WorldRaycaster rc(hand_made_world());
  const auto h = rc.cast({15, 0, 2}, {1, 0, 0});
  ASSERT_TRUE(h);
  EXPECT_NEAR(h->distance_m, 5.0, 1e-12);
  EXPECT_EQ(h->kind, raycast::SurfaceKind::building_wall);
  EXPECT_FALSE(h->front_face);
  EXPECT_TRUE(h->normal_W.isApprox(Eigen::Vector3d::UnitX(), 1e-12));  // outward, not towards the ray
  EXPECT_EQ(h->building->to_string(), "w10");
  EXPECT_TRUE(rc.occluded({15, 0, 2}, {30, 0, 2}));
  const auto up = rc.cast({15, 0, 2}, {0, 0, 1});
  ASSERT_TRUE(up);
  EXPECT_EQ(up->kind, raycast::SurfaceKind::building_roof);
  EXPECT_FALSE(up->front_face);
}

TEST(Raycaster, VisibilityOfSegments) {
  const raycast::WorldRaycaster rc(hand_made_world());
  EXPECT_TRUE(rc.occluded({0, 0, 1.5}, {30, 0, 1.5}));   // through the box
  EXPECT_TRUE(rc.visible({0, 10, 1.5}, {30, 10, 1.5}));  // beside it
  EXPECT_TRUE(rc.visible({0, 0, 1.5}, {9.5, 0, 1.5}));   // ends before the wall
  // A point on the ground or on a wall does not hide itself (end tolerance).
  EXPECT_TRUE(rc.visible({25, 20, 5}, {25, 0, 0}));
  EXPECT_TRUE(rc.visible({0, 0, 1.5}, {10, 0, 1.5}));
  EXPECT_TRUE(rc.occluded({0, 0, 1.5}, {10.05, 0, 1.5}));
  // Over the roof: seen; a person behind the building from a low camera: hidden.
  EXPECT_TRUE(rc.visible({0, 0, 30}, {30, 0, 1}));
  EXPECT_TRUE(rc.occluded({0, 0, 1.7}, {30, 0, 1.0}));
  // The ground plane occludes like any surface.
  const raycast::WorldRaycaster plane = raycast::WorldRaycaster::ground_plane(2.0);
  EXPECT_TRUE(plane.occluded({0, 0, 5}, {0, 0, -1}));
  EXPECT_TRUE(plane.visible({0, 0, 5}, {10, 0, 2}));
  EXPECT_FALSE(plane.occluded({0, 0, 5}, {0, 0, 5.001}));  // shorter than the tolerances
}

TEST(Raycaster, GroundPlaneAloneAndUnderAWorld) {
  const raycast::WorldRaycaster plane = raycast::WorldRaycaster::ground_plane(1.25);
  EXPECT_EQ(plane.stats().triangles, 0U);
  const Eigen::Vector3d c(0, 0, 7.25), target(3, 4, 1.25);
  auto h = plane.cast(c, target - c);
  ASSERT_TRUE(h);
  EXPECT_NEAR(h->distance_m, (target - c).norm(), 1e-12);
  EXPECT_TRUE(h->point_W_m.isApprox(target, 1e-12));
  EXPECT_EQ(h->point_W_m.z(), 1.25);
  EXPECT_EQ(h->kind, raycast::SurfaceKind::ground_plane);
  EXPECT_TRUE(h->front_face);
  EXPECT_FALSE(plane.cast(c, {1, 0, 0.001}));  // upwards: sky
  h = plane.cast({0, 0, -3}, {0, 0, 1});       // from below
  ASSERT_TRUE(h);
  EXPECT_FALSE(h->front_face);
  EXPECT_THROW((void)raycast::WorldRaycaster::ground_plane(NAN), std::invalid_argument);

  // Under a world: the plane catches what the meshes miss, and the meshes come first.
  model::WorldModel w = hand_made_world();
  w.terrain.reset();
  raycast::RaycastOptions o;
  o.ground_plane_z_m = 0.0;
  const raycast::WorldRaycaster rc(w, o);
  h = rc.cast({0, -50, 30}, {0, 0, -1});
  ASSERT_TRUE(h);
  EXPECT_EQ(h->kind, raycast::SurfaceKind::ground_plane);
  h = rc.cast({15, 0, 30}, {0, 0, -1});
  ASSERT_TRUE(h);
  EXPECT_EQ(h->kind, raycast::SurfaceKind::building_roof);
}

TEST(Raycaster, DegenerateTrianglesAreSkippedNotFatal) {
  model::WorldModel w;
  model::Mesh m;
  m.positions_m = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {0, 0, NAN}, {0, 1, 0}};
  m.indices = {0, 1, 2, 0, 1, 3, 0, 1, 99, 0, 1, 4};
  w.terrain = m;
  const raycast::WorldRaycaster rc(w);
  EXPECT_EQ(rc.stats().triangles, 1U);
  EXPECT_EQ(rc.stats().degenerate_skipped, 3U);
  EXPECT_TRUE(rc.cast({0.2, 0.2, 1}, {0, 0, -1}));
  const raycast::WorldRaycaster empty{model::WorldModel{}};
  EXPECT_FALSE(empty.cast({0, 0, 1}, {0, 0, -1}));
  EXPECT_FALSE(empty.occluded({0, 0, 1}, {0, 0, -1}));
}

// --- The synthetic town: tens of thousands of triangles with known terrain ---------------------

class SynthTownRaycast : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<test::ScratchDir>();
    town_ = synth::write_synth_town(dir_->path());
    build::WorldBuildOptions options;
    options.osm_file = town_.osm_file;
    options.dem_file = town_.dem_file;
    options.terrain_spacing_m = 2.0;
    built_ = std::make_unique<build::WorldBuildResult>(build::build_world(options));
    rc_ = std::make_unique<raycast::WorldRaycaster>(built_->world);
  }
  static void TearDownTestSuite() {
    rc_.reset();
    built_.reset();
    dir_.reset();
  }
  static std::unique_ptr<test::ScratchDir> dir_;
  static synth::SynthTownManifest town_;
  static std::unique_ptr<build::WorldBuildResult> built_;
  static std::unique_ptr<raycast::WorldRaycaster> rc_;
};
std::unique_ptr<test::ScratchDir> SynthTownRaycast::dir_;
synth::SynthTownManifest SynthTownRaycast::town_;
std::unique_ptr<build::WorldBuildResult> SynthTownRaycast::built_;
std::unique_ptr<raycast::WorldRaycaster> SynthTownRaycast::rc_;

// Random rays from around and inside the town in all directions.
std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> random_rays(const raycast::WorldRaycaster& rc, std::size_t n,
                                                                     std::uint32_t seed) {
  std::mt19937 rng(seed);
  const Eigen::Vector3d lo = rc.bounds_min_m(), hi = rc.bounds_max_m();
  std::uniform_real_distribution<double> ux(lo.x(), hi.x()), uy(lo.y(), hi.y()), uz(lo.z(), hi.z() + 30.0);
  std::normal_distribution<double> g;
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> rays;
  rays.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Vector3d d(g(rng), g(rng), g(rng));
    if (d.norm() < 1e-6) d = Eigen::Vector3d::UnitX();
    rays.emplace_back(Eigen::Vector3d(ux(rng), uy(rng), uz(rng)), d.normalized());
  }
  return rays;
}

TEST_F(SynthTownRaycast, BvhAgreesWithBruteForce) {
  EXPECT_EQ(rc_->stats().triangles, built_->stats.triangles);
  EXPECT_GT(rc_->stats().triangles, 10000U);
  std::size_t hits = 0, kind_differs = 0;
  for (const auto& [o, d] : random_rays(*rc_, 1000, 7)) {
    const auto a = rc_->cast(o, d);
    const auto b = rc_->cast_brute_force(o, d);
    ASSERT_EQ(a.has_value(), b.has_value()) << o.transpose() << " / " << d.transpose();
    if (!a) continue;
    ++hits;
    EXPECT_NEAR(a->distance_m, b->distance_m, 1e-9);
    // At a shared edge two triangles meet the ray at the same distance; either may be reported.
    if (a->kind != b->kind || a->building != b->building) ++kind_differs;
  }
  std::printf("BVH vs brute force: %zu of 1000 rays hit, %zu differ in kind or building at shared edges\n", hits, kind_differs);
  EXPECT_GT(hits, 300U);
  EXPECT_LE(kind_differs, 2U);
  RecordProperty("rays_hit", std::to_string(hits));
}

TEST_F(SynthTownRaycast, TerrainHitsLieOnTheTrueTerrain) {
  const model::WorldAnchor& a = built_->world.anchor;
  std::mt19937 rng(3);
  const Eigen::Vector3d lo = rc_->bounds_min_m(), hi = rc_->bounds_max_m();
  std::uniform_real_distribution<double> ux(lo.x() + 5, hi.x() - 5), uy(lo.y() + 5, hi.y() - 5);
  std::size_t terrain_hits = 0;
  double worst_m = 0.0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d o(ux(rng), uy(rng), hi.z() + 10.0);
    const auto h = rc_->cast(o, {0, 0, -1});
    ASSERT_TRUE(h);
    if (h->kind != raycast::SurfaceKind::terrain) continue;
    ++terrain_hits;
    EXPECT_FALSE(h->building);
    EXPECT_GT(h->normal_W.z(), 0.0);
    const double truth = synth::synth_terrain_height_m(town_, h->point_W_m.x() + a.easting_m, h->point_W_m.y() + a.northing_m);
    worst_m = std::max(worst_m, std::abs(h->point_W_m.z() - truth));
  }
  EXPECT_GT(terrain_hits, 1000U);
  // A 2 m grid of a smooth surface, linearly interpolated inside each triangle.
  std::printf("terrain: %zu vertical rays on terrain, worst height error %.4f m\n", terrain_hits, worst_m);
  EXPECT_LT(worst_m, 0.1);
  RecordProperty("worst_terrain_error_m", std::to_string(worst_m));
}

TEST_F(SynthTownRaycast, EveryBuildingsRoofAndWallsAreHitAsSuch) {
  std::size_t roofs = 0, walls = 0;
  for (const model::BuiltBuilding& b : built_->world.buildings) {
    for (const model::BuiltVolume& v : b.volumes) {
      // The largest upward and the largest vertical triangle of this volume, as the truth.
      double best_roof = 0, best_wall = 0;
      Eigen::Vector3d roof_c, wall_c, wall_n;
      for (std::size_t t = 0; t + 2 < v.mesh.indices.size(); t += 3) {
        const Eigen::Vector3d& p0 = v.mesh.positions_m[v.mesh.indices[t]];
        const Eigen::Vector3d& p1 = v.mesh.positions_m[v.mesh.indices[t + 1]];
        const Eigen::Vector3d& p2 = v.mesh.positions_m[v.mesh.indices[t + 2]];
        const Eigen::Vector3d n = (p1 - p0).cross(p2 - p0);
        const double area = 0.5 * n.norm();
        if (area <= 0) continue;
        const Eigen::Vector3d u = n.normalized();
        if (u.z() > 0.3 && area > best_roof) {
          best_roof = area;
          roof_c = (p0 + p1 + p2) / 3.0;
        } else if (std::abs(u.z()) < 0.01 && area > best_wall) {
          best_wall = area;
          wall_c = (p0 + p1 + p2) / 3.0;
          wall_n = u;
        }
      }
      if (best_roof > 0.5) {
        // From straight above: this building's roof, unless a higher part of the same building covers it.
        const auto h = rc_->cast(roof_c + Eigen::Vector3d(0, 0, 200), {0, 0, -1});
        ASSERT_TRUE(h);
        EXPECT_EQ(h->kind, raycast::SurfaceKind::building_roof) << v.id.to_string();
        EXPECT_EQ(h->building, b.id) << v.id.to_string();
        if (h->volume == v.id) {
          EXPECT_NEAR(h->point_W_m.z(), roof_c.z(), 1e-6);
        }
        ++roofs;
      }
      if (best_wall > 1.0) {
        // From 2 m in front of the wall, towards it: the wall at 2 m, front face.
        const auto h = rc_->cast(wall_c + 2.0 * wall_n, -wall_n);
        ASSERT_TRUE(h);
        if (h->volume == v.id) {
          EXPECT_NEAR(h->distance_m, 2.0, 1e-6) << v.id.to_string();
          EXPECT_EQ(h->kind, raycast::SurfaceKind::building_wall) << v.id.to_string();
          EXPECT_TRUE(h->front_face);
          ++walls;
        } else {
          // Another part of the same building stands in front (parts touch): still this building.
          EXPECT_EQ(h->building, b.id) << v.id.to_string();
        }
      }
    }
  }
  std::printf("synth town: %zu buildings, %zu roofs and %zu walls hit as such\n", built_->world.buildings.size(), roofs, walls);
  EXPECT_GE(roofs, built_->world.buildings.size());
  EXPECT_GE(walls, built_->world.buildings.size() * 3 / 4);
}

TEST_F(SynthTownRaycast, OcclusionAgreesWithCast) {
  std::size_t blocked = 0;
  const auto rays = random_rays(*rc_, 3000, 11);
  for (std::size_t i = 0; i + 1 < rays.size(); i += 2) {
    const Eigen::Vector3d a = rays[i].first, b = rays[i + 1].first;
    const double tol = 0.01;
    const bool occ = rc_->occluded(a, b, tol);
    const auto h = rc_->cast(a, b - a, (b - a).norm() - tol, tol);
    EXPECT_EQ(occ, h.has_value());
    blocked += occ ? 1 : 0;
  }
  std::printf("occlusion: %zu of 1500 random segments blocked, all agreeing with cast\n", blocked);
  EXPECT_GT(blocked, 100U);
  EXPECT_LT(blocked, 1400U);
}

} // namespace
} // namespace ave::world
