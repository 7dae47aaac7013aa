#pragma once
// How a Detector is set up: which model, how its input is made, how its output is filtered.
// One struct, parsed from and printed to JSON by the same pair of functions, so a configuration
// file, the command line and a log line all speak the same keys:
//   {"model": "", "config": "", "names": "", "format": "auto", "input_size_px": 0,
//    "resize": "auto", "confidence_threshold": 0.25, "nms_iou_threshold": 0.45,
//    "class_agnostic_nms": false, "classes": []}
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace ave::perception::detect {

// What the network's output looks like (and, through it, what input it expects).
//   darknet  cfg + weights; OpenCV's region layer decodes the boxes (normalised cx, cy, w, h),
//            class scores already multiplied by objectness. Input: stretch, RGB, 0..1.
//   yolov5   ONNX 1 x N x (5 + classes): cx, cy, w, h in input pixels, objectness, class
//            probabilities. Input: centred letterbox (grey 114), RGB, 0..1.
//   yolov8   ONNX 1 x (4 + classes) x N (also YOLO11: the same head): cx, cy, w, h in input
//            pixels, class probabilities, no objectness. Input as yolov5.
//   yolox    ONNX 1 x N x (5 + classes), N = sum over strides 8, 16, 32 of (S/stride)^2, raw grid
//            offsets and log sizes (exported without the in-graph decode; an export with it is
//            recognised too). Input: top-left letterbox (grey 114), BGR, 0..255.
//   automatic  darknet for .weights/.cfg; for .onnx, from the output of a probe run (see
//            detect_onnx_format in decode.hpp for the rule).
enum class ModelFormat { automatic, darknet, yolov5, yolov8, yolox };

// How the image becomes the network input. automatic = what the format was trained with:
// darknet stretch, yolox top-left letterbox, yolov5/yolov8 centred letterbox.
enum class ResizeMode { automatic, letterbox, stretch };

const char* to_string(ModelFormat f);
const char* to_string(ResizeMode r);
// "auto", "darknet", "yolov5", "yolov8" (also "yolov11", "yolo11"), "yolox"; throws
// ave::base::core::InputError naming `input` for anything else.
ModelFormat model_format_from_string(std::string_view s, const std::string& input);
// "auto", "letterbox", "stretch".
ResizeMode resize_mode_from_string(std::string_view s, const std::string& input);

struct DetectorOptions {
  // Empty: no model, OpenCV's HOG people detector runs instead (with a warning).
  // .weights (darknet; the .cfg beside it unless config_path is set), .cfg (the .weights beside
  // it), or .onnx.
  std::filesystem::path model_path;
  std::filesystem::path config_path;  // darknet .cfg; empty: <model stem>.cfg beside the weights
  // One class name per line, in the model's class order. Empty: coco.names beside the model if
  // it exists, else the built-in COCO-80 list (coco80_class_names()).
  std::filesystem::path names_path;
  ModelFormat format = ModelFormat::automatic;
  // Square network input side; 0 = the model's default (darknet: [net] width/height of the cfg;
  // yolox 416; yolov5/yolov8 640). A multiple of 32.
  int input_size_px = 0;
  ResizeMode resize = ResizeMode::automatic;
  double confidence_threshold = 0.25;  // [0, 1]; keep a box whose score is at least this
  double nms_iou_threshold = 0.45;     // [0, 1]; suppress a box overlapping a better one by more
  // false: NMS per class (a dog and a cat box on the same animal both survive); true: across
  // classes (only the better of the two survives), usually right for a camera pipeline.
  bool class_agnostic_nms = false;
  // Labels to keep (e.g. {"person", "car"}); empty = all. Applied to each box's best class before
  // NMS, so a box whose best class is filtered out never suppresses one that is kept.
  std::vector<std::string> classes;
};

// Throws ave::base::core::InputError naming `input` (e.g. the configuration file) for an out-of-range value.
void validate(const DetectorOptions& options, const std::string& input);

nlohmann::json to_json(const DetectorOptions& options);
// Missing keys keep their defaults; unknown keys and wrong types throw ave::base::core::InputError naming `input`.
DetectorOptions detector_options_from_json(const nlohmann::json& j, const std::string& input);

// The 80 COCO class names in darknet/YOLO order (0 = person, 1 = bicycle, 2 = car, ...), the same
// list as the shared models' coco.names.
const std::vector<std::string>& coco80_class_names();

} // namespace ave::perception::detect
