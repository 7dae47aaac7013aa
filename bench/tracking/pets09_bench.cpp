// PETS 2009 S2.L1 (View_001) scored with the MOTChallenge rules, beside the published figures.
//
//   build/release/bench/tracking/bench_pets09 [--model PATH ...] [--cache DIR] [--tracker-config F]
//
// For each model: detect people in every frame the shared folder holds, place them on the ground
// plane through the Tsai calibration, track them in world coordinates (the code `ave track mot`
// runs), then score the image boxes (IoU >= 0.5) and the world positions (<= 1 m) against the
// folder's ground truth over the frames that exist. --cache keeps each model's detections so that
// a tracker change can be scored without detecting again.
#include "fusion/camera_tracking/camera_tracking.hpp"
#include "ave/base/core/shared_data.hpp"
#include "fusion/mot/mot_metrics.hpp"
#include "ave/world/camera/tsai_camera.hpp"

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

namespace {

using namespace ave;

nlohmann::json to_json(const std::vector<fusion::camera_tracking::FrameDetections>& frames) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& f : frames) {
    nlohmann::json dets = nlohmann::json::array();
    for (std::size_t i = 0; i < f.detections.size(); ++i) {
      const auto& d = f.detections[i];
      dets.push_back({{"class_id", d.class_id}, {"label", d.label}, {"confidence", d.confidence},
                      {"box", {d.box.x_px, d.box.y_px, d.box.w_px, d.box.h_px}}, {"appearance", f.appearance[i]}});
    }
    j.push_back({{"frame", f.frame}, {"detect_ns", f.detect_ns}, {"detections", dets}});
  }
  return j;
}

std::vector<fusion::camera_tracking::FrameDetections> from_json(const nlohmann::json& j) {
  std::vector<fusion::camera_tracking::FrameDetections> out;
  for (const auto& jf : j) {
    fusion::camera_tracking::FrameDetections f;
    f.frame = jf.at("frame").get<int>();
    f.detect_ns = jf.at("detect_ns").get<std::int64_t>();
    for (const auto& jd : jf.at("detections")) {
      perception::detect::Detection d;
      d.class_id = jd.at("class_id").get<int>();
      d.label = jd.at("label").get<std::string>();
      d.confidence = jd.at("confidence").get<double>();
      const auto b = jd.at("box");
      d.box = {b[0].get<double>(), b[1].get<double>(), b[2].get<double>(), b[3].get<double>()};
      f.detections.push_back(d);
      f.appearance.push_back(jd.at("appearance").get<std::vector<float>>());
    }
    out.push_back(std::move(f));
  }
  return out;
}

struct Args {
  std::vector<std::string> models;
  std::vector<int> input_sizes;
  std::string cache_dir;
  std::string tracker_config;
  std::string out_dir;
  double confidence = 0.3;
  int max_gap = 10;
  double height_tolerance = 0.1;
  int smooth = 2;
  bool keep_inconsistent = false;
};

} // namespace

int main(int argc, char** argv) {
  Args args;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--model") args.models.push_back(value());
    else if (a == "--input-size") args.input_sizes.push_back(std::stoi(value()));
    else if (a == "--cache") args.cache_dir = value();
    else if (a == "--tracker-config") args.tracker_config = value();
    else if (a == "--out-dir") args.out_dir = value();
    else if (a == "--conf") args.confidence = std::stod(value());
    else if (a == "--max-gap") args.max_gap = std::stoi(value());
    else if (a == "--height-tolerance") args.height_tolerance = std::stod(value());
    else if (a == "--smooth") args.smooth = std::stoi(value());
    else if (a == "--keep-range-inconsistent") args.keep_inconsistent = true;
    else {
      std::fprintf(stderr, "usage: bench_pets09 [--model PATH [--input-size N]]... [--conf X] [--cache DIR] "
                           "[--tracker-config F] [--max-gap N] [--keep-range-inconsistent] [--height-tolerance F] [--smooth N] [--out-dir DIR]\n");
      return 2;
    }
  }
  const auto shared = base::core::find_shared_dir(std::filesystem::current_path());
  if (!shared) {
    std::puts("bench_pets09: ../shared is absent (set AVE_SHARED_DIR); nothing to score");
    return 0;
  }
  const auto pets = *shared / "data/tracking/pets09-s2l1";
  if (args.models.empty())
    args.models = {(*shared / "models/yolox-nano/yolox_nano.onnx").string(),
                   (*shared / "models/yolo-fastest-1.1-xl/yolo-fastest-1.1-xl.weights").string(),
                   (*shared / "models/yolo-fastest-1.1/yolo-fastest-1.1.weights").string()};
  spdlog::set_level(std::getenv("AVE_BENCH_DEBUG") ? spdlog::level::debug : spdlog::level::warn);

  const auto tsai = world::camera::TsaiCamera::from_xml_file(pets / "calibration/View_001.xml");
  const auto frames = fusion::camera_tracking::list_numbered_frames(pets / "frames/View_001");
  const auto gt = fusion::mot::read_mot_file(pets / "gt/gt.txt");

  fusion::camera_tracking::CameraTrackingOptions options;
  options.max_interpolation_gap_frames = args.max_gap;
  options.drop_range_inconsistent = !args.keep_inconsistent;
  options.placement.range_tolerance_fraction = args.height_tolerance;
  options.smooth_box_half_window_frames = args.smooth;
  if (!args.tracker_config.empty()) {
    std::ifstream in(args.tracker_config);
    options.tracker = fusion::tracking::TrackerOptions::from_json(nlohmann::json::parse(in), options.tracker);
  }
  const fusion::placement::TsaiPixelCamera camera(tsai);
  const auto ground = world::raycast::WorldRaycaster::ground_plane(0.0);

  std::printf("PETS09-S2L1 View_001, frames %d-%d (%zu frames), MOTChallenge rules\n\n", frames.front().frame,
              frames.back().frame, frames.size());
  std::printf("| tracker / detections | MOTA | MOTP | IDF1 | Rcll | Prcn | FP | FN | IDs | world MOTA | world MOTP m | world IDF1 | detect ms/frame |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (std::size_t m = 0; m < args.models.size(); ++m) {
    perception::detect::DetectorOptions detector;
    detector.model_path = args.models[m];
    detector.input_size_px = m < args.input_sizes.size() ? args.input_sizes[m] : 0;
    detector.confidence_threshold = args.confidence;
    detector.class_agnostic_nms = true;
    detector.classes = {"person"};
    std::vector<fusion::camera_tracking::FrameDetections> detections;
    const std::string cache_name = std::filesystem::path(detector.model_path).stem().string() + "-" +
                                   std::to_string(detector.input_size_px) + "-" + std::to_string(args.confidence) + ".json";
    const auto cache = args.cache_dir.empty() ? std::filesystem::path() : std::filesystem::path(args.cache_dir) / cache_name;
    if (!cache.empty() && std::filesystem::exists(cache)) {
      std::ifstream in(cache);
      detections = from_json(nlohmann::json::parse(in));
    } else {
      detections = fusion::camera_tracking::detect_frames(frames, detector, 2);
      if (!cache.empty()) {
        std::filesystem::create_directories(cache.parent_path());
        std::ofstream(cache) << to_json(detections).dump();
      }
    }
    double detect_ms = 0;
    for (const auto& f : detections) detect_ms += double(f.detect_ns) * 1e-6;
    detect_ms /= double(detections.size());

    const auto output = fusion::camera_tracking::track_camera_frames(camera, Eigen::Matrix<double, 6, 6>::Zero(), ground,
                                                             detections, options);
    fusion::mot::MotSequence result{"ave", {}};
    for (const auto& b : output.boxes) {
      fusion::mot::MotRow r;
      r.frame = b.frame;
      r.id = int(b.track_id);
      r.left_px = b.box.x_px;
      r.top_px = b.box.y_px;
      r.width_px = b.box.w_px;
      r.height_px = b.box.h_px;
      r.conf = b.confidence;
      r.x_m = b.p_W_m.x();
      r.y_m = b.p_W_m.y();
      r.z_m = 0;
      r.has_world = true;
      result.rows.push_back(r);
    }
    if (!args.out_dir.empty())
      fusion::mot::write_mot_file(std::filesystem::path(args.out_dir) /
                              (std::filesystem::path(detector.model_path).stem().string() + ".txt"),
                          result.rows);
    fusion::mot::EvalOptions eval;
    eval.first_frame = frames.front().frame;
    eval.last_frame = frames.back().frame;
    const auto image = fusion::mot::evaluate_mot(gt, result, eval);
    eval.mode = fusion::mot::MatchMode::world;
    const auto world = fusion::mot::evaluate_mot(gt, result, eval);
    const std::string input = detector.input_size_px > 0 ? std::to_string(detector.input_size_px) : "model's own input";
    std::printf("| AVE, %s (%s) | %.1f | %.3f | %.1f | %.1f | %.1f | %d | %d | %d | %.1f | %.3f | %.1f | %.1f |\n",
                std::filesystem::path(detector.model_path).filename().c_str(), input.c_str(), 100 * image.mota, 1 - image.motp,
                100 * image.idf1, 100 * image.recall, 100 * image.precision, image.false_positives,
                image.false_negatives, image.id_switches, 100 * world.mota, world.motp, 100 * world.idf1, detect_ms);
    std::fflush(stdout);
    spdlog::warn("{}: {}", detector.model_path.string(), output.stats.to_json().dump());
  }
  std::printf("| published: FCOS + DeepSORT (private detections) | 72.8 | 0.238 | 56.6 | 89.1 | 85.2 | 693 | 489 | 36 | | | | |\n");
  std::printf("| published: a Deep SORT variant (MOT15 public detections) | 64.1 | 0.322 | 55.7 | | | 491 | 1067 | 50 | | | | |\n");
  std::printf("| published: SORT (MOT15 public detections) | 62.8 | 0.323 | 42.2 | 74.8 | 87.9 | 462 | 1127 | 77 | | | | |\n");
  std::printf("\nMOTP is 1 - mean IoU (py-motmetrics' distance, as the published rows give it). The published rows score all\n"
              "795 frames; AVE is scored on the frames whose pixels the shared folder holds. detect ms/frame is the\n"
              "wall time of detect() when the detections were made (with --cache, the run that filled it).\n");
  return 0;
}
