// Photos per second: ave::perception::photo::read_photo_metadata over the whole shared photo corpus vs
// `exiftool -j -n` over the same files in one invocation (as a user would run it), in the same
// run. Build the release preset and run from the project root:
//   build/release/bench/exif/bench_exif
// The ratio is printed as the "speedup_vs_exiftool" counter.
#include "ave/base/core/error.hpp"
#include "ave/perception/photo/photo_metadata.hpp"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;

fs::path shared_photos() {
  if (const char* env = std::getenv("AVE_SHARED_DIR")) return fs::path(env) / "data/photos";
  return fs::path(AVE_SOURCE_DIR) / "../shared/data/photos";
}

std::vector<fs::path> corpus() {
  std::vector<fs::path> files;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(shared_photos(), ec), end; !ec && it != end; it.increment(ec)) {
    auto ext = it->path().extension().string();
    for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (it->is_regular_file() && (ext == ".jpg" || ext == ".jpeg")) files.push_back(it->path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// Seconds for one `exiftool -j -n` over all files (0 when exiftool is missing).
double exiftool_seconds(const std::vector<fs::path>& files) {
  if (std::system("exiftool -ver >/dev/null 2>&1") != 0) return 0.0;
  std::string cmd = "exiftool -j -n -q -q";
  for (const auto& f : files) cmd += " '" + f.string() + "'";
  cmd += " >/dev/null 2>&1";
  const auto t0 = std::chrono::steady_clock::now();
  (void)std::system(cmd.c_str());
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void BM_ReadCorpus(benchmark::State& state) {
  const auto files = corpus();
  if (files.empty()) {
    state.SkipWithError("../shared/data/photos is absent (set AVE_SHARED_DIR)");
    return;
  }
  std::size_t errors = 0;
  double ours_s = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    for (const auto& f : files) {
      try {
        benchmark::DoNotOptimize(ave::perception::photo::read_photo_metadata(f));
      } catch (const ave::base::core::InputError&) {
        ++errors;
      }
    }
    ours_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  state.counters["photos_per_s"] =
      benchmark::Counter(static_cast<double>(files.size()) * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["files"] = static_cast<double>(files.size());
  state.counters["errors_per_pass"] = static_cast<double>(errors) / static_cast<double>(state.iterations());
  // exiftool once, after our timing, on the same files.
  const double ex_s = exiftool_seconds(files);
  if (ex_s > 0) {
    const double ours_per_s = static_cast<double>(files.size()) * static_cast<double>(state.iterations()) / ours_s;
    const double exiftool_per_s = static_cast<double>(files.size()) / ex_s;
    state.counters["exiftool_photos_per_s"] = exiftool_per_s;
    state.counters["speedup_vs_exiftool"] = ours_per_s / exiftool_per_s;
  }
}
BENCHMARK(BM_ReadCorpus)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
