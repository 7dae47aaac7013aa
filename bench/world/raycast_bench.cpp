// WorldRaycaster on the synthetic town (the unit tests' world, terrain every 2 m): time per cast()
// of a random ray and per occluded() of a random segment, the same rays as the raycaster tests'
// former timing check. Run from the project root:
//   build/release/bench/world/bench_world_raycast
#include "ave/base/core/temp_dir.hpp"
#include "ave/world/raycast/raycaster.hpp"
#include "ave/world/synth/synth_town.hpp"
#include "ave/world/build/world_builder.hpp"

#include <benchmark/benchmark.h>

#include <Eigen/Core>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <random>
#include <utility>
#include <vector>

namespace {

using Ray = std::pair<Eigen::Vector3d, Eigen::Vector3d>;

// Built once for all benchmarks: building the town takes seconds, a cast microseconds.
struct Town {
  ave::world::build::WorldBuildResult built;
  std::unique_ptr<ave::world::raycast::WorldRaycaster> raycaster;
  std::vector<Ray> rays;
};

// Random rays from around and inside the town's bounds, in all directions.
std::vector<Ray> random_rays(const ave::world::raycast::WorldRaycaster& rc, std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  const Eigen::Vector3d lo = rc.bounds_min_m(), hi = rc.bounds_max_m();
  std::uniform_real_distribution<double> ux(lo.x(), hi.x()), uy(lo.y(), hi.y()), uz(lo.z(), hi.z() + 30.0);
  std::normal_distribution<double> g;
  std::vector<Ray> rays;
  rays.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Vector3d d(g(rng), g(rng), g(rng));
    if (d.norm() < 1e-6) d = Eigen::Vector3d::UnitX();
    rays.emplace_back(Eigen::Vector3d(ux(rng), uy(rng), uz(rng)), d.normalized());
  }
  return rays;
}

const Town& town() {
  // In place (the raycaster is built from the world it indexes), once.
  static const std::unique_ptr<Town> t = [] {
    auto out = std::make_unique<Town>();
    const std::filesystem::path dir = ave::base::core::make_temporary_directory("ave-raycast-bench-");
    const auto manifest = ave::world::synth::write_synth_town(dir);
    ave::world::build::WorldBuildOptions options;
    options.osm_file = manifest.osm_file;
    options.dem_file = manifest.dem_file;
    options.terrain_spacing_m = 2.0;
    out->built = ave::world::build::build_world(options);
    std::filesystem::remove_all(dir);
    out->raycaster = std::make_unique<ave::world::raycast::WorldRaycaster>(out->built.world);
    out->rays = random_rays(*out->raycaster, 100000, 5);
    return out;
  }();
  return *t;
}

void BM_Cast(benchmark::State& state) {
  const Town& t = town();
  std::size_t i = 0, hits = 0;
  for (auto _ : state) {
    const auto& [o, d] = t.rays[i];
    const auto hit = t.raycaster->cast(o, d);
    hits += hit ? 1 : 0;
    benchmark::DoNotOptimize(hit);
    if (++i == t.rays.size()) i = 0;
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["hit_fraction"] = static_cast<double>(hits) / static_cast<double>(state.iterations());
  state.counters["triangles"] = static_cast<double>(t.raycaster->stats().triangles);
}
BENCHMARK(BM_Cast);

void BM_Occluded(benchmark::State& state) {
  const Town& t = town();
  std::size_t i = 0, blocked = 0;
  for (auto _ : state) {
    const bool occ = t.raycaster->occluded(t.rays[i].first, t.rays[i + 1].first);
    blocked += occ ? 1 : 0;
    benchmark::DoNotOptimize(occ);
    if (++i + 1 == t.rays.size()) i = 0;
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["blocked_fraction"] = static_cast<double>(blocked) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_Occluded);

} // namespace

BENCHMARK_MAIN();
