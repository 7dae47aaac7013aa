#include "fusion/placement/placement.hpp"

#include "test_support.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>

namespace ave::fusion::placement {
namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using world::camera::CameraIntrinsics;
using world::camera::CameraPose;
using world::raycast::WorldRaycaster;

constexpr double kDeg = std::numbers::pi / 180.0;

// A 1280×720, 60° camera at (0, 0, height) looking grid north, pitched down.
struct Rig {
  CameraIntrinsics intrinsics = CameraIntrinsics::from_hfov(1280, 720, 60.0);
  CameraPose pose;
  Rig(double height_m, double pitch_deg) {
    pose.q_W_C = world::camera::rotation_from_people_angles({0.0, pitch_deg, 0.0}, 0.0);
    pose.p_W_m = Eigen::Vector3d(0, 0, height_m);
  }
  PinholePixelCamera camera() const { return PinholePixelCamera(intrinsics, pose); }
  Eigen::Vector2d project(const Eigen::Vector3d& p_W) const { return *intrinsics.project(pose.to_camera(p_W)); }
  // The box an upright object of height_m standing at foot_W would have (width 0.4 h).
  perception::detect::BoxPx box_of(const Eigen::Vector3d& foot_W, double height_m) const {
    const Eigen::Vector2d foot = project(foot_W), head = project(foot_W + Eigen::Vector3d(0, 0, height_m));
    perception::detect::BoxPx b;
    b.h_px = foot.y() - head.y();
    b.w_px = 0.4 * b.h_px;
    b.x_px = foot.x() - 0.5 * b.w_px;
    b.y_px = head.y();
    return b;
  }
};

// A box scaled about its foot point (the same ground contact, a taller object).
perception::detect::BoxPx scaled_about_foot(const perception::detect::BoxPx& b, double s) {
  perception::detect::BoxPx r = b;
  r.w_px = b.w_px * s;
  r.h_px = b.h_px * s;
  r.x_px = b.foot_x_px() - 0.5 * r.w_px;
  r.y_px = b.foot_y_px() - r.h_px;
  return r;
}

Matrix6d pose_cov(double rot_sigma_rad, double pos_sigma_m) {
  Matrix6d c = Matrix6d::Zero();
  c.diagonal().head<3>().setConstant(rot_sigma_rad * rot_sigma_rad);
  c.diagonal().tail<3>().setConstant(pos_sigma_m * pos_sigma_m);
  return c;
}

PlacementOptions no_pixel_noise() {
  PlacementOptions o;
  o.foot_sigma_fraction_of_height = 0.0;
  o.foot_sigma_floor_px = 0.0;
  return o;
}

TEST(Placement, PersonOnTheGroundPlaneIsPlacedWhereItStands) {
  const Rig rig(10.0, -20.0);
  const WorldRaycaster ground = WorldRaycaster::ground_plane(0.0);
  const Eigen::Vector3d truth(3.0, 25.0, 0.0);
  const perception::detect::BoxPx box = rig.box_of(truth, 1.7);
  const Placement p = place(rig.camera(), Matrix6d::Zero(), box, "person", ground);
  ASSERT_EQ(p.status, PlacementStatus::placed);
  ASSERT_TRUE(p.p_W_m);
  EXPECT_LT((*p.p_W_m - truth).norm(), 1e-9);
  EXPECT_EQ(p.hit->kind, world::raycast::SurfaceKind::ground_plane);
  EXPECT_NEAR(p.range_m, (truth - rig.pose.p_W_m).norm(), 1e-9);
  EXPECT_NEAR(p.foot_sigma_px, 0.05 * box.h_px + 1.0, 1e-12);
  EXPECT_TRUE(p.covariance_valid);
  EXPECT_EQ(p.range_consistent, RangeConsistency::consistent);
  EXPECT_NEAR(p.implied_height_m, 1.7, 1e-6);
  EXPECT_LE(p.implied_range_min_m, p.range_m);
  EXPECT_GE(p.implied_range_max_m, p.range_m);
  // The overloads agree with the generic call.
  const Placement q = place(rig.intrinsics, rig.pose, Matrix6d::Zero(), box, "person", ground);
  EXPECT_TRUE(q.covariance_m2.isApprox(p.covariance_m2, 1e-12));
  perception::detect::Detection det;
  det.label = "person";
  det.box = box;
  const Placement r = place(rig.camera(), Matrix6d::Zero(), det, ground);
  EXPECT_EQ(r.range_consistent, RangeConsistency::consistent);
}

// Monte Carlo: sample the pose (camera-side rotation error) and the foot pixel, intersect z = 0
// by hand, and compare the sample covariance with the propagated one.
TEST(Placement, CovarianceMatchesMonteCarlo) {
  const Rig rig(10.0, -20.0);
  const WorldRaycaster ground = WorldRaycaster::ground_plane(0.0);
  const Eigen::Vector3d truth(-4.0, 30.0, 0.0);
  const perception::detect::BoxPx box = rig.box_of(truth, 1.7);
  Matrix6d cov = pose_cov(0.2 * kDeg, 0.1);
  cov(0, 2) = cov(2, 0) = 0.5 * cov(0, 0);  // correlated rotation errors
  cov(3, 4) = cov(4, 3) = -0.3 * cov(3, 3);
  const Placement p = place(rig.camera(), cov, box, "person", ground);
  ASSERT_EQ(p.status, PlacementStatus::placed);

  Eigen::Matrix<double, 8, 8> input = Eigen::Matrix<double, 8, 8>::Zero();
  input.topLeftCorner<6, 6>() = cov;
  input(6, 6) = input(7, 7) = p.foot_sigma_px * p.foot_sigma_px;
  const Eigen::Matrix<double, 8, 8> L = input.llt().matrixL();
  std::mt19937 rng(42);
  std::normal_distribution<double> g;
  const Eigen::Matrix3d R = rig.pose.q_W_C.toRotationMatrix();
  const int n = 40000;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix<double, 8, 1> z;
    for (int k = 0; k < 8; ++k) z(k) = g(rng);
    const Eigen::Matrix<double, 8, 1> x = L * z;
    const double angle = x.head<3>().norm();
    const Eigen::Matrix3d dR = angle > 0 ? Eigen::AngleAxisd(angle, x.head<3>() / angle).toRotationMatrix()
                                         : Eigen::Matrix3d::Identity();
    const Eigen::Vector3d c = rig.pose.p_W_m + x.segment<3>(3);
    const Eigen::Vector3d d = R * dR * rig.intrinsics.unproject(p.foot_px + x.segment<2>(6));
    const Eigen::Vector3d hit = c + (-c.z() / d.z()) * d;
    mean += hit;
    second += hit * hit.transpose();
  }
  mean /= n;
  const Eigen::Matrix3d sample = second / n - mean * mean.transpose();
  const Eigen::Matrix2d a = p.covariance_m2.topLeftCorner<2, 2>(), b = sample.topLeftCorner<2, 2>();
  EXPECT_LT((a - b).norm() / b.norm(), 0.05) << "propagated\n" << a << "\nsampled\n" << b;
  EXPECT_NEAR(p.covariance_m2(2, 2), 0.0, 1e-12);  // on the plane
  RecordProperty("propagated_xy_sigma_m", std::to_string(std::sqrt(a.trace())));
}

TEST(Placement, CovarianceGrowsWithRangeAndWithPoseCovariance) {
  const Rig rig(10.0, -15.0);
  const WorldRaycaster ground = WorldRaycaster::ground_plane(0.0);
  double previous = 0.0;
  for (const double y : {10.0, 20.0, 40.0, 80.0}) {
    const Eigen::Vector3d truth(1.0, y, 0.0);
    const perception::detect::BoxPx box = rig.box_of(truth, 1.7);
    const Placement p = place(rig.camera(), pose_cov(0.5 * kDeg, 0.2), box, "person", ground);
    ASSERT_EQ(p.status, PlacementStatus::placed) << y;
    const double trace = p.covariance_m2.trace();
    EXPECT_GT(trace, 2.0 * previous) << y;  // faster than linear in range along the ground
    previous = trace;
    // With more pose uncertainty the covariance grows: the difference is positive semi-definite.
    const Placement none = place(rig.camera(), Matrix6d::Zero(), box, "person", ground);
    const Placement more = place(rig.camera(), pose_cov(1.0 * kDeg, 0.5), box, "person", ground);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> e1(p.covariance_m2 - none.covariance_m2);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> e2(more.covariance_m2 - p.covariance_m2);
    EXPECT_GT(e1.eigenvalues().minCoeff(), -1e-9);
    EXPECT_GT(e2.eigenvalues().minCoeff(), -1e-9);
    EXPECT_GT(more.covariance_m2.trace(), p.covariance_m2.trace());
    EXPECT_GT(p.covariance_m2.trace(), none.covariance_m2.trace());
  }
}

TEST(Placement, PoseCovarianceConventionIsAsDocumented) {
  const Rig rig(8.0, -20.0);
  const WorldRaycaster ground = WorldRaycaster::ground_plane(0.0);
  const Eigen::Vector3d truth(5.0, 20.0, 0.0);
  const perception::detect::BoxPx box = rig.box_of(truth, 1.7);
  const double horizontal_m = truth.head<2>().norm();
  const Eigen::Vector2d radial = truth.head<2>().normalized();
  const Eigen::Vector2d tangential(-radial.y(), radial.x());

  // A world-side yaw error turns the ray about the vertical through the camera: the point moves
  // sideways by σ·(horizontal distance) and not at all in range.
  PlacementOptions world_side = no_pixel_noise();
  world_side.rotation_error_side = RotationErrorSide::world;
  const double sigma = 0.01;
  Matrix6d yaw = Matrix6d::Zero();
  yaw(2, 2) = sigma * sigma;
  const Placement p = place(rig.camera(), yaw, box, "person", ground, world_side);
  ASSERT_EQ(p.status, PlacementStatus::placed);
  const Eigen::Matrix2d c = p.covariance_m2.topLeftCorner<2, 2>();
  EXPECT_NEAR(std::sqrt(tangential.dot(c * tangential)), sigma * horizontal_m, 1e-3 * sigma * horizontal_m);
  EXPECT_NEAR(radial.dot(c * radial), 0.0, 1e-8);

  // The same uncertainty in camera axes, Σ_C = Rᵀ Σ_W R, gives the same covariance.
  const Eigen::Matrix3d R = rig.pose.q_W_C.toRotationMatrix();
  Matrix6d yaw_C = Matrix6d::Zero();
  yaw_C.topLeftCorner<3, 3>() = R.transpose() * yaw.topLeftCorner<3, 3>() * R;
  const Placement q = place(rig.camera(), yaw_C, box, "person", ground, no_pixel_noise());
  EXPECT_LT((q.covariance_m2 - p.covariance_m2).norm(), 1e-6 * p.covariance_m2.norm());
  // ...while the world-side matrix read as camera-side (a roll) is not the same.
  const Placement r = place(rig.camera(), yaw, box, "person", ground, no_pixel_noise());
  EXPECT_GT((r.covariance_m2 - p.covariance_m2).norm(), 0.1 * p.covariance_m2.norm());

  // Translation: an east error moves the point east one to one; a height error moves it along
  // the ground by δz · horizontal distance / camera height.
  Matrix6d east = Matrix6d::Zero();
  east(3, 3) = 0.25;
  const Placement e = place(rig.camera(), east, box, "person", ground, no_pixel_noise());
  EXPECT_NEAR(e.covariance_m2(0, 0), 0.25, 1e-9);
  EXPECT_NEAR(e.covariance_m2(1, 1), 0.0, 1e-9);
  Matrix6d up = Matrix6d::Zero();
  up(5, 5) = 0.01;
  const Placement u = place(rig.camera(), up, box, "person", ground, no_pixel_noise());
  EXPECT_NEAR(std::sqrt(radial.dot(u.covariance_m2.topLeftCorner<2, 2>() * radial)), 0.1 * horizontal_m / 8.0, 1e-6);
}

// Terrain at z = 0 and a building w7 across the view, x in [-30, 30], y in [40, 50], 20 m tall.
world::model::WorldModel street() {
  world::model::WorldModel w;
  world::model::Mesh t;
  t.positions_m = {{-200, -200, 0}, {200, -200, 0}, {200, 200, 0}, {-200, 200, 0}};
  t.indices = {0, 1, 2, 0, 2, 3};
  w.terrain = t;
  world::model::Mesh m;
  const auto quad = [&m](Eigen::Vector3d a, Eigen::Vector3d b, Eigen::Vector3d c, Eigen::Vector3d d) {
    const auto base = static_cast<std::uint32_t>(m.positions_m.size());
    m.positions_m.insert(m.positions_m.end(), {a, b, c, d});
    m.indices.insert(m.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
  };
  const double x0 = -30, x1 = 30, y0 = 40, y1 = 50, z1 = 20;
  quad({x0, y0, 0}, {x1, y0, 0}, {x1, y0, z1}, {x0, y0, z1});  // south wall, faces the camera
  quad({x0, y0, z1}, {x1, y0, z1}, {x1, y1, z1}, {x0, y1, z1});  // roof
  world::model::BuiltBuilding b;
  b.id = world::model::OsmId{world::model::OsmType::way, 7};
  b.volumes.push_back(world::model::BuiltVolume{b.id, {}, m});
  w.buildings.push_back(b);
  return w;
}

TEST(Placement, FootRayOnAWallIsAWallHitWithoutPosition) {
  const Rig rig(6.0, -10.0);
  const WorldRaycaster rc(street());
  // A "person" whose box bottom lies on the wall 3 m up (a poster, a reflection): no ground.
  const perception::detect::BoxPx on_wall = rig.box_of({2.0, 40.0, 3.0}, 1.7);
  const Placement w = place(rig.camera(), pose_cov(0.01, 0.1), on_wall, "person", rc);
  EXPECT_EQ(w.status, PlacementStatus::wall_hit);
  EXPECT_FALSE(w.p_W_m);
  ASSERT_TRUE(w.hit);
  EXPECT_EQ(w.hit->kind, world::raycast::SurfaceKind::building_wall);
  EXPECT_EQ(w.hit->building->to_string(), "w7");
  EXPECT_NEAR(w.hit->point_W_m.y(), 40.0, 1e-9);
  EXPECT_EQ(w.range_consistent, RangeConsistency::unknown);
  // In front of the wall on the street: placed on the terrain.
  const Eigen::Vector3d street_point(-2.0, 30.0, 0.0);
  const Placement s = place(rig.camera(), pose_cov(0.01, 0.1), rig.box_of(street_point, 1.7), "person", rc);
  ASSERT_EQ(s.status, PlacementStatus::placed);
  EXPECT_EQ(s.hit->kind, world::raycast::SurfaceKind::terrain);
  EXPECT_LT((*s.p_W_m - street_point).norm(), 1e-9);
  // On the roof, seen from a tower: placed, on the roof.
  const Rig tower(60.0, -45.0);
  const Eigen::Vector3d roof_point(0.0, 45.0, 20.0);
  const Placement r = place(tower.camera(), Matrix6d::Zero(), tower.box_of(roof_point, 1.7), "person", rc);
  ASSERT_EQ(r.status, PlacementStatus::placed);
  EXPECT_EQ(r.hit->kind, world::raycast::SurfaceKind::building_roof);
  EXPECT_LT((*r.p_W_m - roof_point).norm(), 1e-9);
  EXPECT_EQ(r.range_consistent, RangeConsistency::consistent);
}

TEST(Placement, SkyIsNoHitAndTheHorizonIsOutOfRange) {
  const Rig level(10.0, 0.0);  // horizon at v = 360
  const WorldRaycaster ground = WorldRaycaster::ground_plane(0.0);
  perception::detect::BoxPx sky{600, 100, 40, 100};  // foot at v = 200: above the horizon
  const Placement p = place(level.camera(), Matrix6d::Zero(), sky, "person", ground);
  EXPECT_EQ(p.status, PlacementStatus::no_hit);
  EXPECT_FALSE(p.p_W_m);
  EXPECT_FALSE(p.hit);
  EXPECT_EQ(p.range_consistent, RangeConsistency::unknown);
  // Without a hit the implied range is the pinhole one, fy·H/h.
  EXPECT_NEAR(p.implied_range_min_m, level.intrinsics.fy_px * 1.5 / 100.0, 1e-9);
  EXPECT_NEAR(p.implied_range_max_m, level.intrinsics.fy_px * 2.0 / 100.0, 1e-9);
  // Two pixels below the horizon the ground is 10 m / tan(2 px / f) ≈ 5.5 km away.
  perception::detect::BoxPx far{600, 342, 8, 20};
  const Placement q = place(level.camera(), Matrix6d::Zero(), far, "person", ground);
  EXPECT_EQ(q.status, PlacementStatus::out_of_range);
  EXPECT_FALSE(q.p_W_m);
  EXPECT_GT(q.range_m, 5000.0);
  PlacementOptions longer;
  longer.max_range_m = 1e4;
  EXPECT_EQ(place(level.camera(), Matrix6d::Zero(), far, "person", ground, longer).status, PlacementStatus::placed);
}

TEST(Placement, InvalidInputsAreReportedNotThrown) {
  const Rig rig(10.0, -20.0);
  const WorldRaycaster ground = WorldRaycaster::ground_plane(0.0);
  const perception::detect::BoxPx good = rig.box_of({0, 20, 0}, 1.7);
  perception::detect::BoxPx flat = good;
  flat.h_px = 0;
  perception::detect::BoxPx nan = good;
  nan.x_px = NAN;
  Matrix6d negative = Matrix6d::Zero();
  negative(4, 4) = -1;
  Matrix6d infinite = Matrix6d::Zero();
  infinite(0, 0) = INFINITY;
  EXPECT_EQ(place(rig.camera(), Matrix6d::Zero(), flat, "person", ground).status, PlacementStatus::invalid_input);
  EXPECT_EQ(place(rig.camera(), Matrix6d::Zero(), nan, "person", ground).status, PlacementStatus::invalid_input);
  EXPECT_EQ(place(rig.camera(), negative, good, "person", ground).status, PlacementStatus::invalid_input);
  EXPECT_EQ(place(rig.camera(), infinite, good, "person", ground).status, PlacementStatus::invalid_input);
  EXPECT_EQ(place(rig.camera(), Matrix6d::Zero(), good, "person", ground).status, PlacementStatus::placed);
}

TEST(Placement, RangeCheckFromBoxHeight) {
  const Rig rig(10.0, -20.0);
  const WorldRaycaster ground = WorldRaycaster::ground_plane(0.0);
  const Eigen::Vector3d at(2.0, 30.0, 0.0);
  const perception::detect::BoxPx person = rig.box_of(at, 1.8);
  EXPECT_EQ(place(rig.camera(), Matrix6d::Zero(), person, "person", ground).range_consistent, RangeConsistency::consistent);
  // Three times as tall at the same foot: a 5.4 m "person" — or a person 3× nearer, on no ground.
  const Placement tall = place(rig.camera(), Matrix6d::Zero(), scaled_about_foot(person, 3.0), "person", ground);
  EXPECT_EQ(tall.status, PlacementStatus::placed);
  EXPECT_EQ(tall.range_consistent, RangeConsistency::inconsistent);
  EXPECT_NEAR(tall.implied_height_m, 5.4, 0.05);
  EXPECT_LT(tall.implied_range_max_m, tall.range_m);
  // A third the size: a 0.6 m "person" (a child far off would still be over 1.2 m): inconsistent.
  EXPECT_EQ(place(rig.camera(), Matrix6d::Zero(), scaled_about_foot(person, 1.0 / 3.0), "person", ground).range_consistent,
            RangeConsistency::inconsistent);
  // No prior for the label: unknown, but placed.
  const Placement dog = place(rig.camera(), Matrix6d::Zero(), person, "dog", ground);
  EXPECT_EQ(dog.status, PlacementStatus::placed);
  EXPECT_EQ(dog.range_consistent, RangeConsistency::unknown);
  EXPECT_FALSE(dog.height_prior);
  // A 1.5 m car box is a car, not a bus.
  const perception::detect::BoxPx car = rig.box_of(at, 1.5);
  EXPECT_EQ(place(rig.camera(), Matrix6d::Zero(), car, "car", ground).range_consistent, RangeConsistency::consistent);
  EXPECT_EQ(place(rig.camera(), Matrix6d::Zero(), car, "bus", ground).range_consistent, RangeConsistency::inconsistent);
  EXPECT_EQ(place(rig.camera(), Matrix6d::Zero(), rig.box_of(at, 3.5), "truck", ground).range_consistent,
            RangeConsistency::consistent);
  // A box cut off by the image's bottom edge says nothing about range.
  perception::detect::BoxPx cut = person;
  cut.h_px = 720.0 - cut.y_px;
  const Placement c = place(rig.camera(), Matrix6d::Zero(), cut, "person", ground);
  EXPECT_TRUE(c.foot_at_image_edge);
  EXPECT_EQ(c.range_consistent, RangeConsistency::unknown);
  // A box from the image's top edge may be a taller object cut off: too small says nothing, too
  // tall is still too tall. At v ≈ 6..40 the ground is ~150 m away, where 1.7 m is ~11 px.
  const Placement small_cut = place(rig.camera(), Matrix6d::Zero(), perception::detect::BoxPx{600, 0, 3, 6}, "person", ground);
  ASSERT_EQ(small_cut.status, PlacementStatus::placed);
  EXPECT_TRUE(small_cut.top_at_image_edge);
  EXPECT_GT(small_cut.range_m, 100.0);
  EXPECT_LT(small_cut.implied_height_m, 1.5 / 1.2);
  EXPECT_EQ(small_cut.range_consistent, RangeConsistency::unknown);
  const Placement tall_cut = place(rig.camera(), Matrix6d::Zero(), perception::detect::BoxPx{600, 0, 16, 40}, "person", ground);
  ASSERT_EQ(tall_cut.status, PlacementStatus::placed);
  EXPECT_GT(tall_cut.implied_height_m, 2.0 * 1.2);
  EXPECT_EQ(tall_cut.range_consistent, RangeConsistency::inconsistent);
}

// --- PETS 2009 S2.L1: real boxes, a real calibration, world ground truth -----------------------

struct GtRow {
  int frame = 0, id = 0;
  perception::detect::BoxPx box;
  Eigen::Vector3d world_m = Eigen::Vector3d::Zero();
};

std::vector<GtRow> read_gt(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::vector<GtRow> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream s(line);
    GtRow r;
    int flag = 0;
    double x = 0, y = 0, z = 0;
    s >> r.frame >> r.id >> r.box.x_px >> r.box.y_px >> r.box.w_px >> r.box.h_px >> flag >> x >> y >> z;
    if (!s) continue;
    r.world_m = Eigen::Vector3d(x, y, z);
    rows.push_back(r);
  }
  return rows;
}

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

TEST(Placement, PetsGroundTruthBoxesLandOnTheWorldGroundTruth) {
  AVE_REQUIRE_SHARED_FILE(xml, "data/tracking/pets09-s2l1/calibration/View_001.xml");
  AVE_REQUIRE_SHARED_FILE(gt, "data/tracking/pets09-s2l1/gt/gt.txt");
  const world::camera::TsaiCamera cam = world::camera::TsaiCamera::from_xml_file(xml);
  const TsaiPixelCamera camera(cam);
  const WorldRaycaster ground = WorldRaycaster::ground_plane(0.0);
  const std::vector<GtRow> rows = read_gt(gt);
  ASSERT_EQ(rows.size(), 4650U);
  std::vector<double> error_m, implied_height_m;
  std::size_t consistent = 0, unknown = 0, inconsistent_scaled = 0, within_99 = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (const GtRow& r : rows) {
    const Placement p = place(camera, Matrix6d::Zero(), r.box, "person", ground);
    ASSERT_EQ(p.status, PlacementStatus::placed) << r.frame << "/" << r.id;
    const Eigen::Vector2d e = (*p.p_W_m - r.world_m).head<2>();
    error_m.push_back(e.norm());
    // The ground truth lies inside the propagated pixel-noise ellipse (99 %: χ²₂ = 9.21).
    if (e.dot(p.covariance_m2.topLeftCorner<2, 2>().inverse() * e) < 9.21) ++within_99;
    if (p.range_consistent == RangeConsistency::consistent) ++consistent;
    if (p.range_consistent == RangeConsistency::unknown) ++unknown;
    implied_height_m.push_back(p.implied_height_m);
    const Placement s = place(camera, Matrix6d::Zero(), scaled_about_foot(r.box, 3.0), "person", ground);
    if (s.range_consistent == RangeConsistency::inconsistent) ++inconsistent_scaled;
  }
  const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() /
                    (2.0 * static_cast<double>(rows.size()));
  const double median = quantile(error_m, 0.5), p95 = quantile(error_m, 0.95);
  const double n = static_cast<double>(rows.size());
  std::printf("PETS View_001, %zu GT boxes: error median %.3f m, p95 %.3f m, max %.3f m; implied height median %.2f m "
              "(p5 %.2f, p95 %.2f); consistent %.1f %% (unknown %zu), x3 inconsistent %.1f %%; within 99 %% ellipse "
              "%.1f %%; %.1f us/placement\n",
              rows.size(), median, p95, quantile(error_m, 1.0), quantile(implied_height_m, 0.5),
              quantile(implied_height_m, 0.05), quantile(implied_height_m, 0.95), 100.0 * static_cast<double>(consistent) / n, unknown,
              100.0 * static_cast<double>(inconsistent_scaled) / n, 100.0 * static_cast<double>(within_99) / n, us);
  EXPECT_LT(median, 0.2);  // README: 0.12 m from the annotation's half-pixel convention
  EXPECT_LT(p95, 0.25);
  EXPECT_GT(consistent, static_cast<std::size_t>(0.9 * n));
  EXPECT_GT(inconsistent_scaled, static_cast<std::size_t>(0.98 * n));
  EXPECT_GT(within_99, static_cast<std::size_t>(0.95 * n));
  RecordProperty("median_error_m", std::to_string(median));
  RecordProperty("p95_error_m", std::to_string(p95));
}

} // namespace
} // namespace ave::fusion::placement
