// Scene renderer frame times on whatever EGL gives (Mesa llvmpipe on a machine without a GPU).
// The world is AVE's synthetic town (36 blocks, terrain). The view sees the whole town; every
// projector looks at the town centre from a ring around it, so none is culled: the worst case for
// per-fragment projection. Each benchmark first times frames with no projectors in the same
// process and reports `ratio_to_none` = its frame time / that.
#include "ave/app/render/gl_context.hpp"
#include "ave/app/render/scene_renderer.hpp"
#include "ave/world/synth/synth_town.hpp"
#include "ave/world/build/world_builder.hpp"

#include <benchmark/benchmark.h>
#include <epoxy/gl.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <numbers>
#include <optional>
#include <string>
#include <unistd.h>

namespace {

using namespace ave;

constexpr int width = 1920, height = 1080;

struct Fixture {
  app::render::OffscreenContext context;
  world::model::WorldModel world;
  std::unique_ptr<app::render::SceneRenderer> renderer;
  GLuint fbo = 0, colour = 0, depth = 0;
  app::render::ViewCamera view;

  Fixture(app::render::OffscreenContext c, const app::render::RendererOptions& renderer_options) : context(std::move(c)) {
    const auto dir = std::filesystem::temp_directory_path() / ("ave_bench_render_" + std::to_string(::getpid()));
    const world::synth::SynthTownManifest town = world::synth::write_synth_town(dir);
    world::build::WorldBuildOptions options;
    options.osm_file = town.osm_file;
    options.dem_file = town.dem_file;
    world = world::build::build_world(options).world;
    std::filesystem::remove_all(dir);
    renderer = std::make_unique<app::render::SceneRenderer>(world, renderer_options);
    glGenFramebuffers(1, &fbo);
    glGenRenderbuffers(1, &colour);
    glGenRenderbuffers(1, &depth);
    glBindRenderbuffer(GL_RENDERBUFFER, colour);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
    glBindRenderbuffer(GL_RENDERBUFFER, depth);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colour);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth);
    Eigen::AlignedBox3d town_box;
    for (const auto& b : world.buildings)
      for (const auto& v : b.volumes)
        for (const auto& p : v.mesh.positions_m) town_box.extend(p);
    view = app::render::fit_view(town_box, width, height, 60.0, -30.0, 20.0);
  }
  Fixture(const Fixture&) = delete;
  Fixture& operator=(const Fixture&) = delete;
  ~Fixture() {
    renderer.reset();
    glDeleteFramebuffers(1, &fbo);
    glDeleteRenderbuffers(1, &colour);
    glDeleteRenderbuffers(1, &depth);
  }

  // Overlapping: every projector looks at the town centre from a ring 110 m out (each sees the
  // whole town). Spread: projector k looks at building k from 35 m (each sees a part of the view).
  app::render::Projector projector(std::int64_t id, int index, int count, bool spread = false) {
    const double a = 2.0 * std::numbers::pi * index / std::max(count, 1);
    const Eigen::AlignedBox3d b = renderer->world_bounds_W();
    Eigen::Vector3d centre = b.center();
    Eigen::Vector3d from = centre + Eigen::Vector3d(110 * std::cos(a), 110 * std::sin(a), 0) +
                           Eigen::Vector3d(0, 0, 15.0 + 2.0 * (index % 5) - centre.z() + b.min().z() + 10);
    if (spread) {
      const auto& building = world.buildings[static_cast<std::size_t>(index) % world.buildings.size()];
      Eigen::AlignedBox3d box;
      for (const auto& v : building.volumes)
        for (const auto& p : v.mesh.positions_m) box.extend(p);
      centre = box.center();
      from = centre + Eigen::Vector3d(35 * std::cos(a * 3), 35 * std::sin(a * 3), 8);
    }
    app::render::ViewCamera cam;
    cam.intrinsics = world::camera::CameraIntrinsics::from_hfov(1280, 960, 70);
    const Eigen::Vector3d f = (centre - from).normalized();
    const Eigen::Vector3d right = f.cross(Eigen::Vector3d::UnitZ()).normalized();
    Eigen::Matrix3d r;
    r.col(0) = right, r.col(1) = f.cross(right).normalized(), r.col(2) = f;
    cam.pose.q_W_C = Eigen::Quaterniond(r).normalized();
    cam.pose.p_W_m = from;
    app::render::DrawOptions facades;
    facades.style = app::render::SurfaceStyle::procedural_facades;
    facades.projectors = false;
    app::render::Projector p;
    p.frame_id = id;
    p.time_ns = id * 1'000'000'000;
    p.intrinsics = cam.intrinsics;
    p.pose = cam.pose;
    p.image = renderer->render_image(cam, facades);
    return p;
  }

  void frame() {
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    app::render::DrawOptions opt;
    opt.style = app::render::SurfaceStyle::plain;
    renderer->draw(view, opt, width, height);
    glFinish();
  }

  double seconds_per_frame(int frames) {
    frame();
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < frames; ++i) frame();
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / frames;
  }
};

std::unique_ptr<Fixture> make_fixture(benchmark::State& state, const app::render::RendererOptions& options = {}) {
  try {
    return std::make_unique<Fixture>(app::render::OffscreenContext::create(), options);
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return nullptr;
  }
}

void frame_benchmark(benchmark::State& state, const app::render::RendererOptions& options, bool spread = false) {
  auto fx = make_fixture(state, options);
  if (!fx) return;
  const int n = static_cast<int>(state.range(0));
  const double none_s = fx->seconds_per_frame(5);
  for (int i = 0; i < n; ++i) fx->renderer->set_projector(fx->projector(i + 1, i, n, spread));
  fx->frame();  // depth maps rendered here, once
  const std::uint64_t depth_before = fx->renderer->depth_map_renders();
  double total = 0;
  std::int64_t frames = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    fx->frame();
    total += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++frames;
  }
  state.counters["projectors"] = n;
  state.counters["ms_per_frame"] = 1e3 * total / static_cast<double>(frames);
  state.counters["ms_none"] = 1e3 * none_s;
  state.counters["ratio_to_none"] = total / static_cast<double>(frames) / none_s;
  state.counters["depth_renders_in_loop"] = static_cast<double>(fx->renderer->depth_map_renders() - depth_before);
}
void BM_Frame1080p(benchmark::State& state) { frame_benchmark(state, {}); }
BENCHMARK(BM_Frame1080p)->Arg(0)->Arg(1)->Arg(8)->Arg(32)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

// Projectors spread over the town, each seeing a part of the view (as photos along streets do).
void BM_Frame1080pSpread(benchmark::State& state) { frame_benchmark(state, {}, true); }
BENCHMARK(BM_Frame1080pSpread)->Arg(8)->Arg(32)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

// The same with at most 4 projectors (the newest) blended per fragment.
void BM_Frame1080pAtMost4PerFragment(benchmark::State& state) {
  app::render::RendererOptions options;
  options.max_projectors_per_fragment = 4;
  frame_benchmark(state, options);
}
BENCHMARK(BM_Frame1080pAtMost4PerFragment)->Arg(8)->Arg(32)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

// A new projector (new frame id, new image, new pose) arrives while 31 are live; the time until
// the first frame that shows it has finished (image downsampling and upload, its depth map, the frame).
void BM_NewProjectorToFirstFrame(benchmark::State& state) {
  auto fx = make_fixture(state);
  if (!fx) return;
  for (int i = 0; i < 31; ++i) fx->renderer->set_projector(fx->projector(i + 1, i, 32));
  fx->frame();
  std::vector<app::render::Projector> arrivals;
  for (int i = 0; i < 4; ++i) arrivals.push_back(fx->projector(100 + i, 31, 32));
  std::size_t k = 0;
  std::int64_t next_id = 1000;
  for (auto _ : state) {
    app::render::Projector p = arrivals[k++ % arrivals.size()];
    p.frame_id = next_id++;
    p.time_ns = p.frame_id * 1'000'000'000;
    p.pose.p_W_m.z() += 0.01 * static_cast<double>(k);  // a new pose: a new depth map
    fx->renderer->set_projector(std::move(p));
    fx->frame();
    state.PauseTiming();
    fx->renderer->remove_projector(next_id - 1);
    state.ResumeTiming();
  }
  state.counters["depth_renders"] = static_cast<double>(fx->renderer->depth_map_renders());
}
BENCHMARK(BM_NewProjectorToFirstFrame)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

} // namespace

BENCHMARK_MAIN();
