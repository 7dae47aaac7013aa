#include "track_mot_command.hpp"

#include "commands.hpp"

#include "fusion/camera_tracking/camera_tracking.hpp"
#include "ave/base/core/error.hpp"
#include "fusion/mot/mot_file.hpp"
#include "ave/world/camera/tsai_camera.hpp"

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <fstream>
#include <memory>
#include <sstream>

namespace ave::app::cli {

namespace {

struct TrackMotArgs {
  std::string frames_dir, calib, model, out, world_out, tracker_config, stats_json;
  int input_size_px = 0;
  double confidence = 0.3;
  double fps = 0;
  int workers = 2;
  int max_gap_frames = 10;
  bool keep_range_inconsistent = false;
  bool report_truncated = false;
  // A calibrated camera has no pose error to allow for: the band around a person's 1.5-2.0 m
  // is only the detector's box error.
  double height_tolerance = 0.1;
};

// MOTChallenge keeps the frame rate in seqinfo.ini beside img1/ (frameRate=7).
std::optional<double> frame_rate_from_seqinfo(const std::filesystem::path& frames_dir) {
  for (const auto& candidate : {frames_dir / "seqinfo.ini", frames_dir.parent_path() / "seqinfo.ini",
                                frames_dir.parent_path().parent_path() / "gt" / "seqinfo.ini"}) {
    std::ifstream in(candidate);
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind("frameRate=", 0) == 0) {
        try {
          return std::stod(line.substr(10));
        } catch (const std::exception&) {
          throw base::core::InputError(candidate.string(), "frameRate is not a number: " + line);
        }
      }
    }
  }
  return std::nullopt;
}

void run_track_mot(const TrackMotArgs& args) {
  const world::camera::TsaiCamera tsai = world::camera::TsaiCamera::from_xml_file(args.calib);
  const auto frames = fusion::camera_tracking::list_numbered_frames(args.frames_dir);

  fusion::camera_tracking::CameraTrackingOptions options;
  if (args.fps > 0) {
    options.fps = args.fps;
  } else if (const auto fps = frame_rate_from_seqinfo(args.frames_dir)) {
    options.fps = *fps;
  } else {
    spdlog::warn("{}: no seqinfo.ini with frameRate found; assuming {} frames per second (set --fps)",
                 args.frames_dir, options.fps);
  }
  options.max_interpolation_gap_frames = args.max_gap_frames;
  options.drop_range_inconsistent = !args.keep_range_inconsistent;
  options.report_truncated = args.report_truncated;
  options.placement.range_tolerance_fraction = args.height_tolerance;
  if (!args.tracker_config.empty()) {
    std::ifstream in(args.tracker_config);
    if (!in) throw base::core::InputError(args.tracker_config, "cannot read the tracker configuration");
    try {
      options.tracker = fusion::tracking::TrackerOptions::from_json(nlohmann::json::parse(in), options.tracker);
    } catch (const std::exception& e) {
      throw base::core::InputError(args.tracker_config, e.what());
    }
  }

  perception::detect::DetectorOptions detector;
  detector.model_path = args.model;
  detector.input_size_px = args.input_size_px;
  detector.confidence_threshold = args.confidence;
  detector.class_agnostic_nms = true;
  detector.classes = {"person"};
  if (args.model.empty()) spdlog::warn("no --model: OpenCV's HOG people detector runs instead (slower, fewer people found)");

  spdlog::info("{}: {} frames ({}..{}), {} fps, camera {} ({}x{})", args.frames_dir, frames.size(), frames.front().frame,
               frames.back().frame, options.fps, args.calib, tsai.width_px(), tsai.height_px());
  const auto t0 = std::chrono::steady_clock::now();
  std::size_t last_logged = 0;
  const auto detections = fusion::camera_tracking::detect_frames(frames, detector, args.workers, [&](std::size_t done, std::size_t total) {
    if (done == total || done >= last_logged + 25) {
      spdlog::info("detect: {}/{} frames", done, total);
      last_logged = done;
    }
  });
  const double detect_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const fusion::placement::TsaiPixelCamera camera(tsai);
  const auto ground = world::raycast::WorldRaycaster::ground_plane(0.0);
  const auto output = fusion::camera_tracking::track_camera_frames(camera, Eigen::Matrix<double, 6, 6>::Zero(), ground,
                                                           detections, options);

  std::vector<fusion::mot::MotRow> image_rows, world_rows;
  for (const auto& b : output.boxes) {
    fusion::mot::MotRow row;
    row.frame = b.frame;
    row.id = static_cast<int>(b.track_id);
    row.left_px = b.box.x_px;
    row.top_px = b.box.y_px;
    row.width_px = b.box.w_px;
    row.height_px = b.box.h_px;
    row.conf = b.confidence;
    image_rows.push_back(row);
    row.x_m = b.p_W_m.x();
    row.y_m = b.p_W_m.y();
    row.z_m = b.p_W_m.z();
    row.has_world = true;
    world_rows.push_back(row);
  }
  fusion::mot::write_mot_file(args.out, image_rows);
  if (!args.world_out.empty()) fusion::mot::write_mot_file(args.world_out, world_rows);

  nlohmann::json stats = output.stats.to_json();
  stats["detect_seconds"] = detect_s;
  stats["options"] = options.to_json();
  stats["detector"] = perception::detect::to_json(detector);
  spdlog::info("{} tracks, {} boxes ({} interpolated, {} cut by the border left out) from {} detections in {} frames ({:.1f} s detecting); wrote {}{}{}",
               output.stats.tracks, output.boxes.size(), output.stats.interpolated, output.stats.truncated, output.stats.detections,
               output.stats.frames, detect_s, args.out, args.world_out.empty() ? "" : " and ", args.world_out);
  spdlog::debug("track mot statistics: {}", stats.dump());
  if (!args.stats_json.empty()) {
    std::ofstream s(args.stats_json);
    s << stats.dump(2) << '\n';
    if (!s) throw base::core::OutputError(args.stats_json, "cannot write the statistics");
  }
}

} // namespace

void register_track_mot_command(CLI::App& track_cmd) {
  auto args = std::make_shared<TrackMotArgs>();
  auto* cmd = track_cmd.add_subcommand(
      "mot", "Detect people in a calibrated camera's numbered frames, place them on the ground plane, track them "
             "in world coordinates and write MOTChallenge result files");
  cmd->add_option("--frames", args->frames_dir, "Directory of frames named by number (000001.jpg = frame 1)")
      ->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--calib", args->calib, "Tsai calibration XML (PETS 2009) of the camera")->required();
  cmd->add_option("--model", args->model, "Detector model (.weights with its .cfg, or .onnx); none: HOG people detector");
  cmd->add_option("--input-size", args->input_size_px, "Network input side in pixels (0: the model's own)");
  cmd->add_option("--conf", args->confidence, "Detector confidence threshold")->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--out", args->out, "MOTChallenge result file (image boxes)")->required();
  cmd->add_option("--world-out", args->world_out, "MOTChallenge result file with world x, y, z in metres");
  cmd->add_option("--fps", args->fps, "Frame rate (default: seqinfo.ini's frameRate, else 7)");
  cmd->add_option("--workers", args->workers, "Detection threads")->check(CLI::Range(1, 64));
  cmd->add_option("--max-gap", args->max_gap_frames, "Fill track gaps up to this many frames (0: none)")
      ->check(CLI::Range(0, 1000));
  cmd->add_flag("--keep-range-inconsistent", args->keep_range_inconsistent,
                "Keep detections whose box height contradicts their ground range");
  cmd->add_option("--height-tolerance", args->height_tolerance,
                  "Fraction by which a box's implied height may leave the class's range (person 1.5-2.0 m)")
      ->check(CLI::Range(0.0, 2.0));
  cmd->add_flag("--report-truncated", args->report_truncated, "Also report boxes cut by the image border");
  cmd->add_option("--tracker-config", args->tracker_config, "JSON file of tracker options (keys of TrackerOptions)");
  cmd->add_option("--stats-json", args->stats_json, "Write the run's statistics and options as JSON");
  cmd->callback([args] { run_track_mot(*args); });
}

} // namespace ave::app::cli
