// Detection time per frame. For each shared model at its native input size (yolo-fastest 320,
// yolox 416): the whole Detector::detect() on dog.jpg (768x576) and on a 768x576 PETS 2009 frame,
// with its stages as counters (preprocess_ms, forward_ms, decode_ms) and overhead_ratio =
// detect / forward; and the bare OpenCV forward pass (net.setInput + net.forward on a blob made
// once), so the pipeline's cost over the network shows in the same run. Also the HOG people
// detector used when no model is configured. Build the release preset and run from the project
// root:
//   build/release/bench/detect/bench_detect
// Wall-clock time (UseRealTime): OpenCV runs its layers on its own threads.
#include "ave/base/core/shared_data.hpp"
#include "ave/perception/detect/detector.hpp"

#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using ave::perception::detect::Detector;
using ave::perception::detect::DetectorOptions;

struct Model {
  std::string name;
  fs::path path;
};

void detect_frames(benchmark::State& state, DetectorOptions options, cv::Mat image) {
  Detector det(std::move(options));
  det.detect(image);  // warm-up: first-run allocations
  double pre = 0, fwd = 0, dec = 0;
  std::size_t found = 0;
  for (auto _ : state) {
    auto d = det.detect(image);
    benchmark::DoNotOptimize(d.data());
    const auto& t = det.last_stage_times();
    pre += static_cast<double>(t.preprocess_ns);
    fwd += static_cast<double>(t.forward_ns);
    dec += static_cast<double>(t.decode_ns);
    found = d.size();
  }
  const auto avg_ms = benchmark::Counter::kAvgIterations;
  state.counters["preprocess_ms"] = benchmark::Counter(pre * 1e-6, avg_ms);
  state.counters["forward_ms"] = benchmark::Counter(fwd * 1e-6, avg_ms);
  state.counters["decode_ms"] = benchmark::Counter(dec * 1e-6, avg_ms);
  state.counters["overhead_ratio"] = fwd > 0 ? (pre + fwd + dec) / fwd : 0.0;
  state.counters["detections"] = static_cast<double>(found);
  state.SetLabel(det.description());
}

void forward_only(benchmark::State& state, DetectorOptions options, cv::Mat image) {
  Detector det(std::move(options));
  const auto prepared = det.preprocess(image);
  det.forward(prepared.blob);
  for (auto _ : state) {
    auto outs = det.forward(prepared.blob);
    benchmark::DoNotOptimize(outs.data());
  }
  state.SetLabel(fmt::format("{}x{} blob", det.input_size().width, det.input_size().height));
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  const auto shared = ave::base::core::find_shared_dir(fs::path(AVE_SOURCE_DIR));
  const fs::path dog = shared ? *shared / "data/detect/dog.jpg" : fs::path();
  const fs::path pets = shared ? *shared / "data/tracking/pets09-s2l1/frames/View_001/000001.jpg" : fs::path();
  std::error_code ec;
  if (!shared || !fs::exists(dog, ec) || !fs::exists(pets, ec)) {
    std::fprintf(stderr, "bench_detect: ../shared/data/detect/dog.jpg or the PETS frames are absent (set AVE_SHARED_DIR); nothing to run\n");
    benchmark::RegisterBenchmark("Detect/skipped", [](benchmark::State& s) {
      s.SkipWithError("../shared is absent (set AVE_SHARED_DIR)");
    });
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
  }
  const cv::Mat dog_img = cv::imread(dog.string()), pets_img = cv::imread(pets.string());
  const std::vector<Model> models = {
      {"yolo-fastest-1.1", *shared / "models/yolo-fastest-1.1/yolo-fastest-1.1.weights"},
      {"yolo-fastest-1.1-xl", *shared / "models/yolo-fastest-1.1-xl/yolo-fastest-1.1-xl.weights"},
      {"yolox-nano", *shared / "models/yolox-nano/yolox_nano.onnx"},
  };
  for (const auto& m : models) {
    if (!fs::exists(m.path, ec)) {
      std::fprintf(stderr, "bench_detect: %s is absent, skipped\n", m.path.string().c_str());
      continue;
    }
    DetectorOptions o;
    o.model_path = m.path;
    benchmark::RegisterBenchmark(("Detect/" + m.name + "/dog_768x576").c_str(), detect_frames, o, dog_img)
        ->Unit(benchmark::kMillisecond)->UseRealTime();
    benchmark::RegisterBenchmark(("Detect/" + m.name + "/pets_768x576").c_str(), detect_frames, o, pets_img)
        ->Unit(benchmark::kMillisecond)->UseRealTime();
    benchmark::RegisterBenchmark(("Forward/" + m.name).c_str(), forward_only, o, dog_img)
        ->Unit(benchmark::kMillisecond)->UseRealTime();
  }
  benchmark::RegisterBenchmark("Detect/hog/dog_768x576", detect_frames, DetectorOptions{}, dog_img)
      ->Unit(benchmark::kMillisecond)->UseRealTime();
  benchmark::RegisterBenchmark("Detect/hog/pets_768x576", detect_frames, DetectorOptions{}, pets_img)
      ->Unit(benchmark::kMillisecond)->UseRealTime();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
