// Projective texturing: the closed loop (a photo of the procedural world projected back onto the
// plain world equals the procedural world seen from elsewhere), occlusion, lens distortion,
// opacity, timeline filtering and the depth-map cache.
#include "render_test_support.hpp"

#include "test_support.hpp"

#include <cmath>
#include <cstdio>

namespace ave::app::render::test {
namespace {

// What a projector sees of the surface behind a view pixel.
enum class Seen { visible, hidden, unsure };

struct ProjectorTruth {
  ViewCamera camera;
  std::vector<float> depth;  // render_depth_m of the projector's camera
};

// The world point behind view pixel (x, y) from its linear depth.
Eigen::Vector3d point_at(const ViewCamera& view, int x, int y, float depth) {
  const Eigen::Vector3d ray = view.intrinsics.unproject(Eigen::Vector2d(x + 0.5, y + 0.5));
  return view.pose.to_world(ray / ray.z() * static_cast<double>(depth));
}

// Visibility decided from the projector's own depth image (geometry), not from the projection.
Seen seen_by(const ProjectorTruth& p, const Eigen::Vector3d& X) {
  const auto& k = p.camera.intrinsics;
  const Eigen::Vector3d pc = p.camera.pose.to_camera(X);
  if (pc.z() <= 0.1) return Seen::hidden;
  const auto px = k.project(pc);
  if (!px) return Seen::hidden;
  const double margin = 2.5;
  if (px->x() < -margin || px->y() < -margin || px->x() > k.width_px + margin || px->y() > k.height_px + margin)
    return Seen::hidden;
  if (px->x() < margin || px->y() < margin || px->x() > k.width_px - margin || px->y() > k.height_px - margin)
    return Seen::unsure;  // at the image border
  const int cx = static_cast<int>(px->x()), cy = static_cast<int>(px->y());
  // The neighbourhood must be one smooth surface, else we are at a depth edge of the projector.
  float lo = std::numeric_limits<float>::infinity(), hi = 0;
  for (int dy = -2; dy <= 2; ++dy)
    for (int dx = -2; dx <= 2; ++dx) {
      const float d = p.depth[static_cast<std::size_t>(cy + dy) * k.width_px + (cx + dx)];
      lo = std::min(lo, d), hi = std::max(hi, d);
    }
  const double z = pc.z();
  if (!std::isfinite(hi) || hi - lo > 0.03 * z + 0.1) return Seen::unsure;
  if (std::abs(z - lo) < 0.02 * z + 0.1) return Seen::visible;
  if (z > hi + 0.5) return Seen::hidden;
  return Seen::unsure;
}

// A view pixel at a depth edge of the view itself.
bool near_view_edge(const std::vector<float>& depth, int w, int h, int x, int y) {
  const float d0 = depth[static_cast<std::size_t>(y) * w + x];
  for (int dy = -2; dy <= 2; ++dy)
    for (int dx = -2; dx <= 2; ++dx) {
      const int xx = x + dx, yy = y + dy;
      if (xx < 0 || yy < 0 || xx >= w || yy >= h) return true;
      const float d = depth[static_cast<std::size_t>(yy) * w + xx];
      if (!std::isfinite(d) || std::abs(d - d0) > 0.03f * d0 + 0.1f) return true;
    }
  return false;
}

struct LoopResult {
  std::size_t visible = 0, hidden = 0, hidden_wrong = 0;
  double mae[3] = {0, 0, 0};
};

// Renders the facade world from each projector pose (lighting off), sets the images as
// projectors on the plain world, and compares the view from `view` with the facade world from it.
LoopResult closed_loop(const std::vector<ViewCamera>& projector_cams, const ViewCamera& view, const std::string& name) {
  const world::model::WorldModel world = block_world();
  RendererOptions ro;
  ro.depth_map_size_px = 2048;
  SceneRenderer renderer(world, ro);
  DrawOptions facades;
  facades.style = SurfaceStyle::procedural_facades;
  facades.lighting = false;
  facades.projectors = false;
  std::vector<ProjectorTruth> truth;
  for (std::size_t i = 0; i < projector_cams.size(); ++i) {
    Projector p;
    p.frame_id = static_cast<std::int64_t>(i + 1);
    p.time_ns = static_cast<std::int64_t>(i) * 1'000'000'000;
    p.intrinsics = projector_cams[i].intrinsics;
    p.pose = projector_cams[i].pose;
    p.image = renderer.render_image(projector_cams[i], facades);
    truth.push_back({projector_cams[i], renderer.render_depth_m(projector_cams[i])});
    renderer.set_projector(std::move(p));
  }
  const Rgba8Image expected = renderer.render_image(view, facades);
  DrawOptions plain;
  plain.style = SurfaceStyle::plain;
  plain.lighting = false;
  const Rgba8Image actual = renderer.render_image(view, plain);
  const std::vector<float> depth = renderer.render_depth_m(view);
  const int w = view.intrinsics.width_px, h = view.intrinsics.height_px;
  LoopResult r;
  Rgba8Image mask(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float d = depth[static_cast<std::size_t>(y) * w + x];
      if (!std::isfinite(d) || near_view_edge(depth, w, h, x, y)) continue;
      const Eigen::Vector3d X = point_at(view, x, y, d);
      bool any_visible = false, any_unsure = false;
      for (const auto& t : truth) {
        const Seen s = seen_by(t, X);
        any_visible = any_visible || s == Seen::visible;
        any_unsure = any_unsure || s == Seen::unsure;
      }
      if (any_unsure) continue;
      const std::uint8_t* a = actual.pixel(x, y);
      const std::uint8_t* e = expected.pixel(x, y);
      if (any_visible) {
        ++r.visible;
        for (int c = 0; c < 3; ++c) r.mae[c] += std::abs(a[c] - e[c]);
        mask.pixel(x, y)[1] = 255;
      } else {
        ++r.hidden;
        if (a[0] != 204 || a[1] != 204 || a[2] != 204) ++r.hidden_wrong;
        mask.pixel(x, y)[2] = 255;
      }
      mask.pixel(x, y)[3] = 255;
    }
  for (double& m : r.mae) m /= static_cast<double>(std::max<std::size_t>(r.visible, 1));
  std::printf("closed loop '%s': %zu visible px (MAE %.3f %.3f %.3f), %zu hidden px (%zu not plain)\n", name.c_str(),
              r.visible, r.mae[0], r.mae[1], r.mae[2], r.hidden, r.hidden_wrong);
  if (r.mae[0] > 2 || r.mae[1] > 2 || r.mae[2] > 2 || r.hidden_wrong > 0) {
    const auto dir = std::filesystem::current_path();
    write_png(dir / (name + "_actual.png"), actual);
    write_png(dir / (name + "_expected.png"), expected);
    write_png(dir / (name + "_diff.png"), diff_image(actual, expected));
    write_png(dir / (name + "_mask.png"), mask);
    std::printf("closed loop '%s' failed; images in %s/%s_*.png\n", name.c_str(), dir.c_str(), name.c_str());
  }
  return r;
}

TEST_F(RenderTest, ClosedLoopSingleProjector) {
  // The projector photo is rendered at twice the view's pixel density.
  const ViewCamera p = look_at({-45, -50, 12}, {0, 0, 6}, 1280, 960, 70);
  const ViewCamera q = look_at({-25, -60, 22}, {2, 0, 4}, 480, 360, 60);
  const LoopResult r = closed_loop({p}, q, "closed_loop_single");
  EXPECT_GT(r.visible, 480u * 360u / 5);  // the check covers a large part of the view
  EXPECT_GT(r.hidden, 480u * 360u / 50);  // and hidden surfaces too
  for (int c = 0; c < 3; ++c) EXPECT_LE(r.mae[c], 2.0) << "channel " << c;
  EXPECT_EQ(r.hidden_wrong, 0u) << "hidden surfaces must keep exactly the plain colour";
}

TEST_F(RenderTest, ClosedLoopFourProjectorsInOnePass) {
  const std::vector<ViewCamera> ps{look_at({-45, -50, 12}, {0, 0, 6}, 1280, 960, 70),
                                   look_at({50, -40, 16}, {0, 0, 6}, 1280, 960, 70),
                                   look_at({45, 50, 9}, {0, 0, 6}, 1280, 960, 70),
                                   look_at({-55, 35, 20}, {0, 0, 6}, 1280, 960, 70)};
  const ViewCamera q = look_at({-10, -70, 40}, {0, 0, 0}, 480, 360, 65);
  const LoopResult r = closed_loop(ps, q, "closed_loop_four");
  EXPECT_GT(r.visible, 480u * 360u / 4);
  for (int c = 0; c < 3; ++c) EXPECT_LE(r.mae[c], 2.0) << "channel " << c;
  EXPECT_EQ(r.hidden_wrong, 0u);
}

world::model::WorldModel wall_world() {
  world::model::WorldModel w;
  w.buildings.push_back(box_building(7, -60, 30, 60, 40, 60));  // a big wall facing south at y = 30
  return w;
}

Rgba8Image solid_image(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  Rgba8Image img(w, h);
  for (int i = 0; i < w * h; ++i) {
    img.rgba[4 * static_cast<std::size_t>(i)] = r;
    img.rgba[4 * static_cast<std::size_t>(i) + 1] = g;
    img.rgba[4 * static_cast<std::size_t>(i) + 2] = b;
    img.rgba[4 * static_cast<std::size_t>(i) + 3] = 255;
  }
  return img;
}

TEST_F(RenderTest, DistortedProjectorLandsWhereProjectSays) {
  SceneRenderer renderer(wall_world());
  Projector p;
  p.frame_id = 1;
  p.intrinsics = world::camera::CameraIntrinsics::from_hfov(640, 480, 80);
  p.intrinsics.k1 = -0.25;
  p.intrinsics.k2 = 0.05;
  const ViewCamera pc = look_at({0, 0, 20}, {0, 30, 20}, 640, 480, 80);
  p.pose = pc.pose;
  // A marker painted where the distorted camera sees a known wall point, far from the centre.
  const Eigen::Vector3d X(-17.0, 30.0, 9.0);
  const auto marker = p.intrinsics.project(p.pose.to_camera(X));
  ASSERT_TRUE(marker);
  p.image = solid_image(640, 480, 40, 40, 40);
  for (int y = -3; y <= 3; ++y)
    for (int x = -3; x <= 3; ++x) {
      std::uint8_t* px = p.image.pixel(static_cast<int>(marker->x()) + x, static_cast<int>(marker->y()) + y);
      px[0] = 255, px[1] = 0, px[2] = 0;
    }
  renderer.set_projector(p);
  // View: a pinhole camera from a different place.
  const ViewCamera view = look_at({5, 2, 18}, {0, 30, 15}, 800, 600, 75);
  DrawOptions opt;
  opt.style = SurfaceStyle::plain;
  opt.lighting = false;
  const Rgba8Image img = renderer.render_image(view, opt);
  double sx = 0, sy = 0, n = 0;
  for (int y = 0; y < 600; ++y)
    for (int x = 0; x < 800; ++x)
      if (img.pixel(x, y)[0] > 150 && img.pixel(x, y)[1] < 100) sx += x + 0.5, sy += y + 0.5, ++n;
  ASSERT_GT(n, 4);
  const auto expected = view.intrinsics.project(view.pose.to_camera(X));
  ASSERT_TRUE(expected);
  EXPECT_NEAR(sx / n, expected->x(), 1.0);
  EXPECT_NEAR(sy / n, expected->y(), 1.0);
  // Ignoring the distortion would put it far away: the test can tell.
  world::camera::CameraIntrinsics pinhole = p.intrinsics;
  pinhole.k1 = pinhole.k2 = 0;
  const Eigen::Vector3d ray_C = pinhole.unproject(*marker);
  const Eigen::Vector3d dir_W = p.pose.q_W_C * ray_C;
  const Eigen::Vector3d hit = p.pose.p_W_m + dir_W * ((30.0 - p.pose.p_W_m.y()) / dir_W.y());
  const auto wrong = view.intrinsics.project(view.pose.to_camera(hit));
  ASSERT_TRUE(wrong);
  EXPECT_GT((*wrong - *expected).norm(), 20.0);
}

TEST_F(RenderTest, OpacityZeroHasNoEffectAndHalfMixes) {
  SceneRenderer renderer(wall_world());
  const ViewCamera cam = look_at({0, 0, 20}, {0, 30, 20}, 320, 240, 60);
  DrawOptions opt;
  opt.style = SurfaceStyle::plain;
  opt.lighting = false;
  const Rgba8Image none = renderer.render_image(cam, opt);
  Projector p;
  p.frame_id = 5;
  p.intrinsics = world::camera::CameraIntrinsics::from_hfov(64, 48, 50);
  p.pose = cam.pose;
  p.image = solid_image(64, 48, 250, 0, 0);
  p.opacity = 0.0f;
  renderer.set_projector(p);
  EXPECT_EQ(renderer.render_image(cam, opt).rgba, none.rgba);
  renderer.set_projector_opacity(5, 1.0f);
  EXPECT_EQ(renderer.render_image(cam, opt).pixel(160, 120)[0], 250);
  renderer.set_projector_opacity(5, 0.5f);
  const std::array<int, 4> half = centre_rgba(renderer.render_image(cam, opt));
  EXPECT_NEAR(half[0], (250 + 204) / 2.0, 1.5);
  EXPECT_NEAR(half[1], 102, 1.5);
  // projectors = false ignores them.
  opt.projectors = false;
  renderer.set_projector_opacity(5, 1.0f);
  EXPECT_EQ(renderer.render_image(cam, opt).rgba, none.rgba);
}

TEST_F(RenderTest, AtTimeFiltersProjectorsAndRecencyFavoursNewer) {
  SceneRenderer renderer(wall_world());
  const ViewCamera cam = look_at({0, 0, 20}, {0, 30, 20}, 320, 240, 60);
  Projector red;
  red.frame_id = 1;
  red.time_ns = 0;
  red.intrinsics = world::camera::CameraIntrinsics::from_hfov(64, 48, 50);
  red.pose = cam.pose;
  red.image = solid_image(64, 48, 255, 0, 0);
  Projector blue = red;
  blue.frame_id = 2;
  blue.time_ns = 600'000'000'000;  // 10 minutes later: 10 half-lives
  blue.image = solid_image(64, 48, 0, 0, 255);
  renderer.set_projector(red);
  renderer.set_projector(blue);
  DrawOptions opt;
  opt.style = SurfaceStyle::plain;
  opt.lighting = false;
  opt.at_time_ns = 300'000'000'000;
  const std::array<int, 4> before = centre_rgba(renderer.render_image(cam, opt));
  EXPECT_EQ(before[0], 255);
  EXPECT_EQ(before[2], 0);
  opt.at_time_ns = std::nullopt;
  const Rgba8Image both = renderer.render_image(cam, opt);
  EXPECT_LE(both.pixel(160, 120)[0], 1);  // weight 2^-10
  EXPECT_GE(both.pixel(160, 120)[2], 254);
  opt.at_time_ns = -1;
  EXPECT_EQ(renderer.render_image(cam, opt).pixel(160, 120)[0], 204);  // none yet: plain
  // Equal times: an even mix.
  blue.time_ns = 0;
  renderer.set_projector(blue);
  opt.at_time_ns = std::nullopt;
  const std::array<int, 4> mix = centre_rgba(renderer.render_image(cam, opt));
  EXPECT_NEAR(mix[0], 127.5, 2);
  EXPECT_NEAR(mix[2], 127.5, 2);
}

TEST_F(RenderTest, BlendWeightsFollowResolutionAndViewingAngle) {
  SceneRenderer renderer(wall_world());
  const ViewCamera cam = look_at({0, 0, 20}, {0, 30, 20}, 320, 240, 60);
  DrawOptions opt;
  opt.style = SurfaceStyle::plain;
  opt.lighting = false;
  // Same direction, same image size; `near` is 4x closer to the wall: 4x the pixels per metre.
  Projector near_p;
  near_p.frame_id = 1;
  near_p.intrinsics = world::camera::CameraIntrinsics::from_hfov(64, 48, 50);
  near_p.pose = look_at({0, 20, 20}, {0, 30, 20}, 64, 48, 50).pose;
  near_p.image = solid_image(64, 48, 255, 0, 0);
  Projector far_p = near_p;
  far_p.frame_id = 2;
  far_p.pose = look_at({0, -10, 20}, {0, 30, 20}, 64, 48, 50).pose;
  far_p.image = solid_image(64, 48, 0, 0, 255);
  renderer.set_projector(near_p);
  renderer.set_projector(far_p);
  std::array<int, 4> px = centre_rgba(renderer.render_image(cam, opt));
  EXPECT_NEAR(px[0], 0.8 * 255, 2.0);  // weights 1 : (1/4)^1
  EXPECT_NEAR(px[2], 0.2 * 255, 2.0);
  BlendOptions flat;
  flat.resolution_power = 0;
  renderer.set_blend(flat);
  px = centre_rgba(renderer.render_image(cam, opt));
  EXPECT_NEAR(px[0], 127.5, 2.0);
  // Viewing angle: the far projector moved to look at the same spot from 60 degrees off the normal.
  const Eigen::Vector3d spot(0, 30, 20);
  far_p.pose = look_at(spot + 10.0 * Eigen::Vector3d(std::sin(M_PI / 3), -std::cos(M_PI / 3), 0), spot, 64, 48, 50).pose;
  near_p.pose = look_at(spot + Eigen::Vector3d(0, -10, 0), spot, 64, 48, 50).pose;
  renderer.set_projector(near_p);
  renderer.set_projector(far_p);
  px = centre_rgba(renderer.render_image(cam, opt));  // angle power 2: weights 1 : cos^2(60) = 1/4
  EXPECT_NEAR(px[0], 0.8 * 255, 2.5);
  EXPECT_NEAR(px[2], 0.2 * 255, 2.5);
}

TEST_F(RenderTest, DepthMapsAreCachedUntilPoseOrIntrinsicsChange) {
  SceneRenderer renderer(block_world());
  const ViewCamera view = look_at({-40, -60, 30}, {0, 0, 0}, 160, 120, 60);
  const ViewCamera pc = look_at({-45, -50, 12}, {0, 0, 6}, 128, 96, 70);
  Projector p;
  p.frame_id = 9;
  p.intrinsics = pc.intrinsics;
  p.pose = pc.pose;
  p.image = solid_image(128, 96, 10, 200, 10);
  renderer.set_projector(p);
  EXPECT_EQ(renderer.depth_map_renders(), 0u);  // rendered lazily, when first needed
  DrawOptions opt;
  for (int i = 0; i < 3; ++i) renderer.render_image(view, opt);
  EXPECT_EQ(renderer.depth_map_renders(), 1u);
  p.image = solid_image(128, 96, 200, 10, 10);  // a new image, same camera
  renderer.set_projector(p);
  renderer.set_projector_opacity(9, 0.7f);
  renderer.render_image(view, opt);
  EXPECT_EQ(renderer.depth_map_renders(), 1u);
  opt.style = SurfaceStyle::plain;
  const ViewCamera other_view = look_at({-30, -70, 20}, {0, 0, 0}, 200, 100, 50);
  renderer.render_image(other_view, opt);
  EXPECT_EQ(renderer.depth_map_renders(), 1u);  // view changes never re-render depth maps
  p.pose.p_W_m.x() += 0.5;
  renderer.set_projector(p);
  renderer.render_image(view, opt);
  EXPECT_EQ(renderer.depth_map_renders(), 2u);
  p.intrinsics.k1 = 0.01;
  renderer.set_projector(p);
  renderer.render_image(view, opt);
  EXPECT_EQ(renderer.depth_map_renders(), 3u);
  Projector second = p;
  second.frame_id = 10;
  renderer.set_projector(second);
  renderer.render_image(view, opt);
  renderer.render_image(view, opt);
  EXPECT_EQ(renderer.depth_map_renders(), 4u);
  EXPECT_EQ(renderer.projector_ids(), (std::vector<std::int64_t>{9, 10}));
  renderer.remove_projector(9);
  EXPECT_EQ(renderer.projector_ids(), (std::vector<std::int64_t>{10}));
  renderer.render_image(view, opt);
  EXPECT_EQ(renderer.depth_map_renders(), 4u);
}

TEST_F(RenderTest, ProjectorsOutsideTheViewAreCulledAndDrawNothing) {
  SceneRenderer renderer(block_world());
  const ViewCamera view = look_at({-40, -60, 30}, {0, 0, 0}, 160, 120, 60);
  // A projector behind the view camera, looking away from everything the view sees.
  const ViewCamera away = look_at({-45, -65, 32}, {-90, -130, 40}, 64, 48, 40);
  Projector p;
  p.frame_id = 3;
  p.intrinsics = away.intrinsics;
  p.pose = away.pose;
  p.image = solid_image(64, 48, 255, 0, 255);
  renderer.set_projector(p);
  DrawOptions opt;
  renderer.render_image(view, opt);
  EXPECT_EQ(renderer.depth_map_renders(), 0u);  // culled on the CPU: no depth map needed
}

} // namespace
} // namespace ave::app::render::test
