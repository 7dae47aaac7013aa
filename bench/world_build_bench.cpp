// The world build against its baseline: reading the same OSM file through libosmium alone.
// Target (issue 2): the whole build (read, assemble, mesh, terrain, export) within 3x of reading.
// Prints Google Benchmark's table, then per-stage seconds and the ratio to the baseline, both
// measured in this run.
#include "ave/base/core/shared_data.hpp"
#include "ave/world/files/gltf_export.hpp"
#include "ave/world/build/world_builder.hpp"

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wold-style-cast"
#pragma GCC diagnostic ignored "-Wnull-dereference"
#pragma GCC diagnostic ignored "-Wcast-align"
#include <osmium/io/any_input.hpp>
#include <osmium/io/reader.hpp>
#pragma GCC diagnostic pop

#include <benchmark/benchmark.h>

#include <cstdio>
#include <filesystem>
#include <map>
#include <string>

namespace {

namespace fs = std::filesystem;

struct Input {
  std::string name;
  fs::path osm;
  fs::path dem;
};

std::vector<Input> inputs() {
  std::vector<Input> out;
  const auto shared = ave::base::core::find_shared_dir(AVE_SOURCE_DIR);
  if (!shared) return out;
  const fs::path geo = *shared / "data/geo";
  for (const auto& [name, file] : {std::pair{"monaco", "monaco-latest.osm.pbf"}, std::pair{"monaco_osrm_2016", "monaco-osrm-2016.osm.pbf"}})
    if (fs::exists(geo / file) && fs::exists(geo / "N43E007.hgt")) out.push_back({name, geo / file, geo / "N43E007.hgt"});
  return out;
}

void osmium_read_only(benchmark::State& state, const Input& in) {
  std::size_t objects = 0;
  for (auto _ : state) {
    osmium::io::Reader reader(in.osm.string());
    while (osmium::memory::Buffer buffer = reader.read()) objects += static_cast<std::size_t>(std::distance(buffer.begin(), buffer.end()));
    reader.close();
  }
  state.counters["objects"] = static_cast<double>(objects) / static_cast<double>(state.iterations());
}

void world_build(benchmark::State& state, const Input& in) {
  const fs::path out = fs::temp_directory_path() / ("ave-bench-" + in.name + ".glb");
  std::map<std::string, double> stage_s;
  std::size_t buildings = 0;
  for (auto _ : state) {
    ave::world::build::WorldBuildOptions options;
    options.osm_file = in.osm;
    options.dem_file = in.dem;
    ave::world::build::WorldBuildResult built = ave::world::build::build_world(options);
    const auto t0 = std::chrono::steady_clock::now();
    (void)ave::world::files::write_glb(built.world, out);
    built.stats.add_stage("export", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    for (const auto& s : built.stats.stages) stage_s[s.stage] += s.seconds;
    buildings = built.stats.buildings;
  }
  for (const auto& [stage, s] : stage_s) state.counters[stage + "_s"] = s / static_cast<double>(state.iterations());
  state.counters["buildings"] = static_cast<double>(buildings);
  std::error_code ec;
  fs::remove(out, ec);
}

// Collects each run's wall time so the ratios can be printed after the table.
class RatioReporter : public benchmark::ConsoleReporter {
public:
  void ReportRuns(const std::vector<Run>& runs) override {
    // Names carry a "/real_time" suffix; the time is in the benchmark's unit (ms here).
    for (const Run& r : runs) {
      std::string name = r.benchmark_name();
      if (const auto slash = name.rfind("/real_time"); slash != std::string::npos) name.erase(slash);
      seconds_[name] = r.GetAdjustedRealTime() / 1e3;
    }
    ConsoleReporter::ReportRuns(runs);
  }
  const std::map<std::string, double>& seconds() const { return seconds_; }

private:
  std::map<std::string, double> seconds_;
};

} // namespace

int main(int argc, char** argv) {
  const std::vector<Input> all = inputs();
  if (all.empty()) {
    std::fprintf(stderr, "bench_world_build: ../shared/data/geo is absent (set AVE_SHARED_DIR); nothing to measure\n");
    return 0;
  }
  for (const Input& in : all) {
    benchmark::RegisterBenchmark(("osmium_read_only/" + in.name).c_str(), osmium_read_only, in)->Unit(benchmark::kMillisecond)->UseRealTime();
    benchmark::RegisterBenchmark(("world_build/" + in.name).c_str(), world_build, in)->Unit(benchmark::kMillisecond)->UseRealTime();
  }
  benchmark::Initialize(&argc, argv);
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  std::printf("\nratio of the whole build to reading the file through libosmium alone (target <= 3.0):\n");
  for (const Input& in : all) {
    const auto& s = reporter.seconds();
    const auto read = s.find("osmium_read_only/" + in.name), build = s.find("world_build/" + in.name);
    if (read == s.end() || build == s.end()) continue;
    std::printf("  %-18s read %.3f s, build %.3f s, ratio %.2f\n", in.name.c_str(), read->second, build->second, build->second / read->second);
  }
  benchmark::Shutdown();
  return 0;
}
