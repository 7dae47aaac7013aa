// Multi-camera world tracking on a simulated crowd in Monaco (OSM buildings + SRTM terrain):
// people and cars on open ground, fixed street cameras and a walking phone, detections from the
// ground truth through the stated detector error model (fusion/crowd_sim), then placement →
// WorldTracker → MOTA / MOTP / IDF1 in world coordinates (1 m) and placement error per camera kind.
//
//   build/<dir>/bench/tracking/bench_monaco_tracking [--seed N] [--people N] [--cars N]
//       [--fixed N] [--phones N] [--radius M] [--duration S] [--half-size M]
//
// Not a Google Benchmark: its output is a table of scores (and the wall time of each stage).
#include "ave/base/core/shared_data.hpp"
#include "fusion/crowd_sim/crowd_sim.hpp"
#include "fusion/crowd_sim/pipeline.hpp"
#include "ave/world/build/world_builder.hpp"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace {

using namespace ave;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

} // namespace

int main(int argc, char** argv) {
  fusion::crowd_sim::ScenarioOptions so;
  so.seed = 2026;
  so.people = 60;
  so.cars = 15;
  so.fixed_cameras = 4;
  so.phones = 1;
  so.area_radius_m = 160.0;
  so.fixed_rates_hz = {5.0, 2.0, 5.0, 2.0};
  world::build::SquareAreaOptions area;
  area.centre_lat_deg = fusion::crowd_sim::kMonacoCentreLatDeg;
  area.centre_lon_deg = fusion::crowd_sim::kMonacoCentreLonDeg;
  area.half_size_m = 300.0;
  std::uint64_t detector_seed = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "bench_monaco_tracking: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    try {
      if (a == "--seed") so.seed = std::stoull(next()), detector_seed = so.seed + 1;
      else if (a == "--people") so.people = std::stoi(next());
      else if (a == "--cars") so.cars = std::stoi(next());
      else if (a == "--fixed") so.fixed_cameras = std::stoi(next());
      else if (a == "--phones") so.phones = std::stoi(next());
      else if (a == "--radius") so.area_radius_m = std::stod(next());
      else if (a == "--duration") so.duration_s = std::stod(next());
      else if (a == "--half-size") area.half_size_m = std::stod(next());
      else {
        std::fprintf(stderr, "bench_monaco_tracking: unknown argument %s\n", a.c_str());
        return 2;
      }
    } catch (const std::exception&) {
      std::fprintf(stderr, "bench_monaco_tracking: bad value for %s\n", a.c_str());
      return 2;
    }
  }
  const auto shared = base::core::find_shared_dir(std::filesystem::current_path());
  if (!shared) {
    std::fprintf(stderr, "bench_monaco_tracking: ../shared not found (set AVE_SHARED_DIR)\n");
    return 1;
  }
  area.osm_file = *shared / "data/geo/monaco-latest.osm.pbf";
  area.dem_file = *shared / "data/geo/N43E007.hgt";
  try {
    auto t0 = std::chrono::steady_clock::now();
    const world::model::WorldModel world = world::build::build_square_area(area);
    const world::raycast::WorldRaycaster rc(world);
    const double t_world = seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    const fusion::crowd_sim::Scenario sc = fusion::crowd_sim::make_scenario(rc, so);
    const double t_scenario = seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    const fusion::crowd_sim::DetectorErrorModel model;
    const fusion::crowd_sim::Simulation sim = fusion::crowd_sim::simulate(sc, rc, model, detector_seed);
    const double t_sim = seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    const fusion::crowd_sim::PipelineOptions options;
    const fusion::crowd_sim::PipelineResult r = fusion::crowd_sim::run_pipeline(sc, sim, rc, model, options);
    const double t_pipe = seconds_since(t0);
    std::printf("Monaco (%.4f N, %.4f E), %.0f m square: %zu buildings, %zu triangles; open ground within %.0f m: %zu "
                "points (3 m grid), %zu seen by a fixed camera\n",
                area.centre_lat_deg, area.centre_lon_deg, 2 * area.half_size_m, world.buildings.size(),
                rc.stats().triangles, so.area_radius_m, sc.walkable_points, sc.covered_points);
    for (const fusion::crowd_sim::SimCamera& c : sc.cameras) {
      const auto p = c.true_pose_at(0.0);
      const auto ax = world::camera::optical_axis_direction(p);
      std::printf("  %-7s %-5s %.0f Hz  at (%.1f, %.1f, %.1f) m, axis %.0f deg grid, %.1f deg elevation\n", c.name.c_str(),
                  fusion::crowd_sim::to_string(c.kind), c.rate_hz, p.p_W_m.x(), p.p_W_m.y(), p.p_W_m.z(), ax.azimuth_grid_deg,
                  ax.elevation_deg);
    }
    std::printf("%s", fusion::crowd_sim::format_report(sc, sim, r).c_str());
    std::printf("time: world %.1f s, scenario %.1f s, simulation %.1f s, placement + tracking + scoring %.1f s\n", t_world,
                t_scenario, t_sim, t_pipe);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_monaco_tracking: %s\n", e.what());
    return 1;
  }
  return 0;
}
