#include "ave/world/camera/tsai_camera.hpp"

#include "ave/base/core/error.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace ave::world {
namespace {

constexpr const char* kCalibration = "data/tracking/pets09-s2l1/calibration/View_00";
constexpr const char* kGroundTruth = "data/tracking/pets09-s2l1/gt/gt.txt";

std::string view_path(int n) { return std::string(kCalibration) + std::to_string(n) + ".xml"; }

struct GtRow {
  int frame = 0, id = 0;
  double left = 0, top = 0, w = 0, h = 0;
  Eigen::Vector3d world_m = Eigen::Vector3d::Zero();
};

std::vector<GtRow> read_gt(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::vector<GtRow> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream s(line);
    GtRow r;
    int flag = 0;
    double x = 0, y = 0, z = 0;
    s >> r.frame >> r.id >> r.left >> r.top >> r.w >> r.h >> flag >> x >> y >> z;
    if (!s) continue;
    r.world_m = Eigen::Vector3d(x, y, z);
    rows.push_back(r);
  }
  return rows;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}

TEST(TsaiCamera, ReproducesThePetsCheckNumbers) {
  AVE_REQUIRE_SHARED_FILE(xml, view_path(1));
  const camera::TsaiCamera cam = camera::TsaiCamera::from_xml_file(xml);
  EXPECT_EQ(cam.name(), "View_001");
  EXPECT_EQ(cam.width_px(), 768);
  EXPECT_EQ(cam.height_px(), 576);
  EXPECT_NEAR(cam.parameters().dpx_mm, 5.1273271277e-03, 1e-12);
  // Frame 1 of gt.txt, README "Check run".
  const auto expect_pixel = [&](const Eigen::Vector3d& w, double u, double v) {
    const auto px = cam.project(w);
    ASSERT_TRUE(px) << w.transpose();
    EXPECT_NEAR(px->x(), u, 0.2) << w.transpose();
    EXPECT_NEAR(px->y(), v, 0.2) << w.transpose();
  };
  expect_pixel({-4.1554, -7.3591, 0}, 513.0, 232.0);    // id 9
  expect_pixel({-4.1554, -7.3591, 1.75}, 512.3, 159.1);  // id 9, head height
  expect_pixel({-11.306, -5.5995, 0}, 273.0, 306.0);    // id 15
  expect_pixel({-9.0323, -12.587, 0}, 653.0, 322.0);    // id 19
  // Behind the camera: nothing.
  const Eigen::Vector3d behind = cam.centre_W_m() - 10.0 * cam.ray_direction_W({384, 288});
  EXPECT_FALSE(cam.project(behind));
}

TEST(TsaiCamera, CameraCentresOfAllEightViews) {
  AVE_REQUIRE_SHARED_FILE(first, view_path(1));
  // The README's table, metres.
  const double centres[8][3] = {{-28.94, -19.53, 7.07}, {-3.70, -24.28, 5.01}, {-34.27, -37.50, 5.98},
                                {26.10, 75.64, 5.82},   {-14.64, -1.67, 2.11}, {-15.86, -12.99, 2.24},
                                {-2.78, -16.58, 2.16},  {-0.17, -3.53, 1.79}};
  const int widths[8] = {768, 768, 768, 768, 720, 720, 720, 720};
  for (int n = 1; n <= 8; ++n) {
    AVE_REQUIRE_SHARED_FILE(xml, view_path(n));
    const camera::TsaiCamera cam = camera::TsaiCamera::from_xml_file(xml);
    const Eigen::Vector3d c = cam.centre_W_m();
    const double* t = centres[n - 1];
    // The table is rounded to 1 cm: agreement within 0.5 cm plus rounding.
    EXPECT_LT((c - Eigen::Vector3d(t[0], t[1], t[2])).cwiseAbs().maxCoeff(), 0.01) << "View_00" << n << ": " << c.transpose();
    EXPECT_EQ(cam.width_px(), widths[n - 1]);
    EXPECT_EQ(cam.height_px(), 576);
    // The pose agrees with the model: the centre projects nowhere, the optical axis to the
    // principal point.
    const camera::CameraPose pose = cam.pose_W_C();
    EXPECT_TRUE(pose.p_W_m.isApprox(c, 1e-12));
    const auto pp = cam.project(c + pose.optical_axis_W());
    ASSERT_TRUE(pp);
    EXPECT_NEAR(pp->x(), cam.parameters().cx_px, 1e-9);
    EXPECT_NEAR(pp->y(), cam.parameters().cy_px, 1e-9);
  }
}

TEST(TsaiCamera, ProjectInvertsRayDirectionInEveryView) {
  AVE_REQUIRE_SHARED_FILE(first, view_path(1));
  for (int n = 1; n <= 8; ++n) {
    AVE_REQUIRE_SHARED_FILE(xml, view_path(n));
    const camera::TsaiCamera cam = camera::TsaiCamera::from_xml_file(xml);
    double worst_px = 0.0;
    std::size_t pixels = 0, folded = 0;
    for (int v = 0; v <= cam.height_px(); v += 16) {
      for (int u = 0; u <= cam.width_px(); u += 16) {
        const Eigen::Vector2d px(u, v);
        ++pixels;
        if (!cam.pixel_in_valid_region(px)) {
          // Only View_007 (κ1 < 0) has such pixels: its top-left corner lies beyond the radius
          // where its distortion folds over (r_d = 2.36 mm > 1/√(−3κ1) = 2.32 mm).
          EXPECT_LT(cam.parameters().kappa1_per_mm2, 0.0) << "View_00" << n << " " << px.transpose();
          ++folded;
          continue;
        }
        const Eigen::Vector3d d = cam.ray_direction_W(px);
        EXPECT_NEAR(d.norm(), 1.0, 1e-12);
        for (const double range_m : {0.5, 20.0, 500.0}) {
          const auto back = cam.project(cam.centre_W_m() + range_m * d);
          ASSERT_TRUE(back) << "View_00" << n << " " << px.transpose();
          worst_px = std::max(worst_px, (*back - px).norm());
        }
        // The C-frame ray rotated by the pose is the W-frame ray.
        EXPECT_TRUE((cam.pose_W_C().q_W_C * cam.ray_direction_C(px)).isApprox(d, 1e-12));
      }
    }
    EXPECT_LT(worst_px, 1e-6) << "View_00" << n;
    EXPECT_LT(folded, pixels / 100) << "View_00" << n;
  }
}

TEST(TsaiCamera, NegativeKappaHasAValidRegion) {
  camera::TsaiParameters p;
  p.width_px = 720;
  p.height_px = 576;
  p.dpx_mm = p.dpy_mm = p.dx_mm = p.dy_mm = 4.65e-3;
  p.ncx = p.nfx = 1600;
  p.focal_mm = 3.69;
  p.kappa1_per_mm2 = -0.062;
  p.cx_px = 360;
  p.cy_px = 288;
  p.tz_mm = 0;
  const camera::TsaiCamera cam(p);
  // The distortion's largest undistorted radius: r_u = 2/3·r_max, r_max = 1/sqrt(-3κ1).
  const double r_max = 1.0 / std::sqrt(3.0 * 0.062);
  const double ru_limit = r_max * 2.0 / 3.0;
  // A point just inside maps; just beyond has no distorted image.
  const auto point_at = [&](double ru) { return Eigen::Vector3d(ru / p.focal_mm, 0, 1); };
  const auto inside = cam.project_C(point_at(0.99 * ru_limit));
  ASSERT_TRUE(inside);
  EXPECT_LT((inside->x() - p.cx_px) * p.dpx_mm, r_max);
  EXPECT_FALSE(cam.project_C(point_at(1.01 * ru_limit)));
  EXPECT_FALSE(cam.pixel_in_valid_region({p.cx_px + 1.01 * r_max / p.dpx_mm, p.cy_px}));
  EXPECT_TRUE(cam.pixel_in_valid_region({p.cx_px + 0.99 * r_max / p.dpx_mm, p.cy_px}));
  // Round trip inside the region.
  const Eigen::Vector2d px(p.cx_px + 0.9 * r_max / p.dpx_mm, p.cy_px + 10);
  const auto back = cam.project_C(cam.ray_direction_C(px));
  ASSERT_TRUE(back);
  EXPECT_LT((*back - px).norm(), 1e-6);
  EXPECT_THROW(camera::TsaiCamera(camera::TsaiParameters{}), std::invalid_argument);
}

TEST(TsaiCamera, GroundTruthWorldPointsFallInTheirBoxes) {
  AVE_REQUIRE_SHARED_FILE(xml, view_path(1));
  AVE_REQUIRE_SHARED_FILE(gt, kGroundTruth);
  const camera::TsaiCamera cam = camera::TsaiCamera::from_xml_file(xml);
  const std::vector<GtRow> rows = read_gt(gt);
  ASSERT_EQ(rows.size(), 4650U);
  std::size_t inside = 0;
  std::vector<double> to_foot_px;
  for (const GtRow& r : rows) {
    const auto px = cam.project(r.world_m);
    ASSERT_TRUE(px) << r.frame << "/" << r.id;
    if (px->x() >= r.left && px->x() <= r.left + r.w && px->y() >= r.top && px->y() <= r.top + r.h) ++inside;
    to_foot_px.push_back((*px - Eigen::Vector2d(r.left + 0.5 * r.w, r.top + r.h)).norm());
  }
  EXPECT_EQ(inside, rows.size());
  const double med = median(to_foot_px);
  EXPECT_NEAR(med, 2.15, 0.1);  // README: median 2.15 px, max 2.82 px
  EXPECT_LT(*std::max_element(to_foot_px.begin(), to_foot_px.end()), 3.0);
  RecordProperty("median_projection_to_foot_px", std::to_string(med));
}

TEST(TsaiCamera, BoxFootPointsBackProjectOntoTheGroundTruth) {
  AVE_REQUIRE_SHARED_FILE(xml, view_path(1));
  AVE_REQUIRE_SHARED_FILE(gt, kGroundTruth);
  const camera::TsaiCamera cam = camera::TsaiCamera::from_xml_file(xml);
  std::vector<double> error_m;
  for (const GtRow& r : read_gt(gt)) {
    const Eigen::Vector3d d = cam.ray_direction_W({r.left + 0.5 * r.w, r.top + r.h});
    ASSERT_LT(d.z(), 0.0);
    const Eigen::Vector3d c = cam.centre_W_m();
    const Eigen::Vector3d ground = c + (-c.z() / d.z()) * d;
    error_m.push_back((ground - r.world_m).head<2>().norm());
  }
  const double med = median(error_m);
  EXPECT_LT(med, 0.2);
  EXPECT_GT(med, 0.05);  // README: 0.12 m, from the half-pixel convention of the annotation
  EXPECT_LT(*std::max_element(error_m.begin(), error_m.end()), 0.4);
  RecordProperty("median_ground_error_m", std::to_string(med));
}

TEST(TsaiCamera, BadFilesAreInputErrorsNamingTheFile) {
  test::ScratchDir dir;
  const auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir / name) << text;
    return dir / name;
  };
  const std::string good_geometry =
      R"(<Geometry width="768" height="576" ncx="795" nfx="752" dx="4.85e-03" dy="4.65e-03" dpx="5.1273271277e-03" dpy="4.65e-03"/>)";
  const std::string good_intrinsic = R"(<Intrinsic focal="5.55" kappa1="5.1e-03" cx="324" cy="282" sx="1.09"/>)";
  const std::string good_extrinsic = R"(<Extrinsic tx="828" ty="-3175" tz="35469" rx="2.04" ry="-0.89" rz="-0.43"/>)";
  const auto camera = [&](const std::string& g, const std::string& i, const std::string& e) {
    return "<?xml version=\"1.0\"?>\n<Camera name=\"x\">\n" + g + "\n" + i + "\n" + e + "\n</Camera>\n";
  };
  // The good one parses.
  EXPECT_NO_THROW((void)camera::TsaiCamera::from_xml_file(write("good.xml", camera(good_geometry, good_intrinsic, good_extrinsic))));
  const auto expect_error = [&](const std::filesystem::path& path, const std::string& fragment) {
    try {
      (void)camera::TsaiCamera::from_xml_file(path);
      ADD_FAILURE() << path << ": expected InputError";
    } catch (const base::core::InputError& e) {
      EXPECT_EQ(e.input(), path.string());
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  expect_error(dir / "missing.xml", "cannot open");
  expect_error(write("truncated.xml", "<Camera><Geometry width=\"7"), "malformed XML");
  expect_error(write("no_focal.xml", camera(good_geometry, R"(<Intrinsic kappa1="0" cx="1" cy="1" sx="1"/>)", good_extrinsic)),
               "focal");
  expect_error(write("no_extrinsic.xml", camera(good_geometry, good_intrinsic, "")), "Extrinsic");
  expect_error(write("nan.xml", camera(good_geometry, good_intrinsic,
                                       R"(<Extrinsic tx="abc" ty="0" tz="1" rx="0" ry="0" rz="0"/>)")),
               "tx");
  expect_error(write("bad_width.xml",
                     camera(R"(<Geometry width="-3" height="576" ncx="795" nfx="752" dx="4.85e-03" dy="4.65e-03"/>)",
                            good_intrinsic, good_extrinsic)),
               "width");
  expect_error(write("bad_dpx.xml",
                     camera(R"(<Geometry width="768" height="576" ncx="795" nfx="752" dx="4.85e-03" dy="4.65e-03" dpx="4.85e-03"/>)",
                            good_intrinsic, good_extrinsic)),
               "dpx");
  expect_error(write("zero_focal.xml", camera(good_geometry, R"(<Intrinsic focal="0" kappa1="0" cx="1" cy="1" sx="1"/>)",
                                              good_extrinsic)),
               "focal");
  expect_error(write("wrong_root.xml", "<Lens/>"), "Camera");
}

} // namespace
} // namespace ave::world
