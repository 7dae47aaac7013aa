// `ave detect`: see detect_command.hpp.
#include "detect_command.hpp"

#include "commands.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/json_text.hpp"
#include "ave/perception/detect/detector.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace ave::app::cli {
namespace {

struct DetectArgs {
  std::vector<std::string> images;
  std::string model, config, names;
  std::string format = "auto", resize = "auto";
  int input_size_px = 0;
  double confidence = 0.25, nms = 0.45;
  bool agnostic = false;
  std::vector<std::string> classes;
  bool json = false;
};

double rounded(double v, double unit) { return std::round(v / unit) * unit; }

perception::detect::DetectorOptions options_of(const DetectArgs& a) {
  perception::detect::DetectorOptions o;
  o.model_path = a.model;
  o.config_path = a.config;
  o.names_path = a.names;
  o.format = perception::detect::model_format_from_string(a.format, "--format");
  o.resize = perception::detect::resize_mode_from_string(a.resize, "--resize");
  o.input_size_px = a.input_size_px;
  o.confidence_threshold = a.confidence;
  o.nms_iou_threshold = a.nms;
  o.class_agnostic_nms = a.agnostic;
  o.classes = a.classes;
  return o;
}

std::string table(const std::string& image, const cv::Mat& img, const std::vector<perception::detect::Detection>& dets) {
  std::string s = fmt::format("{} ({}x{}): {} detection{}\n", image, img.cols, img.rows, dets.size(), dets.size() == 1 ? "" : "s");
  if (dets.empty()) return s;
  s += fmt::format("  {:<16} {:>6} {:>8} {:>8} {:>8} {:>8}\n", "class", "conf", "x", "y", "w", "h");
  for (const auto& d : dets)
    s += fmt::format("  {:<16} {:>6.3f} {:>8.1f} {:>8.1f} {:>8.1f} {:>8.1f}\n", d.label, d.confidence, d.box.x_px, d.box.y_px,
                     d.box.w_px, d.box.h_px);
  return s;
}

nlohmann::json entry(const std::string& image, const cv::Mat& img, const std::vector<perception::detect::Detection>& dets) {
  nlohmann::json list = nlohmann::json::array();
  for (const auto& d : dets)
    list.push_back({{"class", d.label},
                    {"class_id", d.class_id},
                    {"confidence", rounded(d.confidence, 1e-4)},
                    {"box", {rounded(d.box.x_px, 0.01), rounded(d.box.y_px, 0.01), rounded(d.box.w_px, 0.01), rounded(d.box.h_px, 0.01)}}});
  return {{"image", image}, {"width", img.cols}, {"height", img.rows}, {"detections", list}};
}

cv::Mat read_image(const std::string& file) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) throw base::core::InputError(file, "no such image file");
  cv::Mat img;
  try {
    img = cv::imread(file, cv::IMREAD_COLOR);
  } catch (const cv::Exception& e) {
    throw base::core::InputError(file, fmt::format("cannot decode image: {}", e.what()));
  }
  if (img.empty()) throw base::core::InputError(file, "cannot decode image (not a format OpenCV reads, or corrupt)");
  return img;
}

void run_detect(const DetectArgs& args) {
  // A bad model, config, names file or option is an InputError that main reports (exit 3)
  // before any image is read.
  perception::detect::Detector detector(options_of(args));
  spdlog::info("detector: {}", detector.description());
  bool any_error = false;
  nlohmann::json all = nlohmann::json::array();
  for (const auto& file : args.images) {
    try {
      const cv::Mat img = read_image(file);
      const auto dets = detector.detect(img);
      if (args.json) {
        all.push_back(entry(file, img, dets));
      } else {
        std::fputs(table(file, img, dets).c_str(), stdout);
        std::fflush(stdout);
      }
    } catch (const base::core::InputError& e) {
      any_error = true;
      spdlog::error("{}", e.what());
      if (args.json)
        all.push_back({{"image", file}, {"width", nullptr}, {"height", nullptr}, {"detections", nlohmann::json::array()}, {"error", e.what()}});
      else
        std::fputs(fmt::format("{}: error: {}\n", file, e.what()).c_str(), stdout);
    }
  }
  if (args.json) std::fputs((ave::base::core::json_text(all, 2) + "\n").c_str(), stdout);
  std::fflush(stdout);
  if (any_error) throw CommandExit{base::core::ExitCode::bad_input};
}

}  // namespace

void register_detect_command(CLI::App& app) {
  auto args = std::make_shared<DetectArgs>();
  CLI::App* cmd = app.add_subcommand("detect", "Detect objects (people, cars, ...) in images with a YOLO model (OpenCV DNN), or people with HOG");
  cmd->add_option("images", args->images, "Image files (JPEG, PNG, ...)")->required();
  cmd->add_option("--model", args->model, "Model: darknet .weights (with its .cfg beside it) or .onnx; none: OpenCV's HOG people detector");
  cmd->add_option("--config", args->config, "Darknet .cfg, when it is not <model>.cfg beside the weights");
  cmd->add_option("--names", args->names, "Class names, one per line (default: coco.names beside the model, else COCO-80)");
  cmd->add_option("--format", args->format, "Output format of the model")
      ->check(CLI::IsMember({"auto", "darknet", "yolov5", "yolov8", "yolov11", "yolo11", "yolox"}))
      ->capture_default_str();
  cmd->add_option("--input-size", args->input_size_px, "Square network input in px, a multiple of 32 (0: the model's default)")
      ->check(CLI::Validator(
          [](const std::string& s) {
            int v = -1;
            try {
              v = std::stoi(s);
            } catch (const std::exception&) {
            }
            return v >= 0 && v <= 4096 && v % 32 == 0 ? std::string() : std::string("must be 0 or a multiple of 32 up to 4096");
          },
          "0|32k"))
      ->capture_default_str();
  cmd->add_option("--resize", args->resize, "How the image becomes the network input (auto: what the format expects)")
      ->check(CLI::IsMember({"auto", "letterbox", "stretch"}))
      ->capture_default_str();
  cmd->add_option("--conf", args->confidence, "Confidence threshold")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  cmd->add_option("--nms", args->nms, "NMS IoU threshold")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  cmd->add_flag("--agnostic", args->agnostic, "Class-agnostic NMS (one box per object even when two classes fit it)");
  cmd->add_option("--classes", args->classes, "Only these classes, comma-separated (e.g. person,car)")->delimiter(',');
  cmd->add_flag("--json", args->json, "Print one JSON array instead of tables");
  cmd->callback([args] { run_detect(*args); });
}

}  // namespace ave::app::cli
