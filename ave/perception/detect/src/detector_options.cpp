#include "ave/perception/detect/detector_options.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>

#include <cmath>
#include <set>

namespace ave::perception::detect {

const char* to_string(ModelFormat f) {
  switch (f) {
    case ModelFormat::automatic: return "auto";
    case ModelFormat::darknet: return "darknet";
    case ModelFormat::yolov5: return "yolov5";
    case ModelFormat::yolov8: return "yolov8";
    case ModelFormat::yolox: return "yolox";
  }
  return "?";
}

const char* to_string(ResizeMode r) {
  switch (r) {
    case ResizeMode::automatic: return "auto";
    case ResizeMode::letterbox: return "letterbox";
    case ResizeMode::stretch: return "stretch";
  }
  return "?";
}

ModelFormat model_format_from_string(std::string_view s, const std::string& input) {
  if (s == "auto") return ModelFormat::automatic;
  if (s == "darknet") return ModelFormat::darknet;
  if (s == "yolov5") return ModelFormat::yolov5;
  // YOLO11 kept YOLOv8's detection head (1 x (4 + classes) x N), so it decodes the same.
  if (s == "yolov8" || s == "yolov11" || s == "yolo11") return ModelFormat::yolov8;
  if (s == "yolox") return ModelFormat::yolox;
  throw base::core::InputError(input, fmt::format("unknown detector format '{}' (expected auto, darknet, yolov5, yolov8, yolov11 or yolox)", s));
}

ResizeMode resize_mode_from_string(std::string_view s, const std::string& input) {
  if (s == "auto") return ResizeMode::automatic;
  if (s == "letterbox") return ResizeMode::letterbox;
  if (s == "stretch") return ResizeMode::stretch;
  throw base::core::InputError(input, fmt::format("unknown resize mode '{}' (expected auto, letterbox or stretch)", s));
}

void validate(const DetectorOptions& o, const std::string& input) {
  if (!(o.confidence_threshold >= 0.0 && o.confidence_threshold <= 1.0))
    throw base::core::InputError(input, fmt::format("confidence_threshold {} is not in [0, 1]", o.confidence_threshold));
  if (!(o.nms_iou_threshold >= 0.0 && o.nms_iou_threshold <= 1.0))
    throw base::core::InputError(input, fmt::format("nms_iou_threshold {} is not in [0, 1]", o.nms_iou_threshold));
  // Every YOLO head here downsamples by 32; other sizes leave a partial grid cell that OpenCV
  // either rejects or decodes wrongly.
  if (o.input_size_px < 0 || o.input_size_px % 32 != 0 || o.input_size_px > 4096)
    throw base::core::InputError(input, fmt::format("input_size_px {} is not 0 (model default) or a multiple of 32 up to 4096", o.input_size_px));
  for (const auto& c : o.classes)
    if (c.empty()) throw base::core::InputError(input, "an empty class name in classes");
}

nlohmann::json to_json(const DetectorOptions& o) {
  return {{"model", o.model_path.string()},
          {"config", o.config_path.string()},
          {"names", o.names_path.string()},
          {"format", to_string(o.format)},
          {"input_size_px", o.input_size_px},
          {"resize", to_string(o.resize)},
          {"confidence_threshold", o.confidence_threshold},
          {"nms_iou_threshold", o.nms_iou_threshold},
          {"class_agnostic_nms", o.class_agnostic_nms},
          {"classes", o.classes}};
}

DetectorOptions detector_options_from_json(const nlohmann::json& j, const std::string& input) {
  if (!j.is_object()) throw base::core::InputError(input, "detector options must be a JSON object");
  static const std::set<std::string, std::less<>> known = {
      "model", "config", "names", "format", "input_size_px", "resize", "confidence_threshold",
      "nms_iou_threshold", "class_agnostic_nms", "classes"};
  for (const auto& [key, value] : j.items())
    if (!known.contains(key)) throw base::core::InputError(input, fmt::format("unknown detector option '{}'", key));
  DetectorOptions o;
  try {
    o.model_path = j.value("model", std::string());
    o.config_path = j.value("config", std::string());
    o.names_path = j.value("names", std::string());
    o.format = model_format_from_string(j.value("format", std::string("auto")), input);
    o.input_size_px = j.value("input_size_px", 0);
    o.resize = resize_mode_from_string(j.value("resize", std::string("auto")), input);
    o.confidence_threshold = j.value("confidence_threshold", o.confidence_threshold);
    o.nms_iou_threshold = j.value("nms_iou_threshold", o.nms_iou_threshold);
    o.class_agnostic_nms = j.value("class_agnostic_nms", false);
    if (j.contains("classes")) o.classes = j.at("classes").get<std::vector<std::string>>();
  } catch (const nlohmann::json::exception& e) {
    throw base::core::InputError(input, fmt::format("detector options: {}", e.what()));
  }
  validate(o, input);
  return o;
}

const std::vector<std::string>& coco80_class_names() {
  static const std::vector<std::string> names = {
      "person",        "bicycle",      "car",           "motorbike",     "aeroplane",   "bus",
      "train",         "truck",        "boat",          "traffic light", "fire hydrant", "stop sign",
      "parking meter", "bench",        "bird",          "cat",           "dog",         "horse",
      "sheep",         "cow",          "elephant",      "bear",          "zebra",       "giraffe",
      "backpack",      "umbrella",     "handbag",       "tie",           "suitcase",    "frisbee",
      "skis",          "snowboard",    "sports ball",   "kite",          "baseball bat", "baseball glove",
      "skateboard",    "surfboard",    "tennis racket", "bottle",        "wine glass",  "cup",
      "fork",          "knife",        "spoon",         "bowl",          "banana",      "apple",
      "sandwich",      "orange",       "broccoli",      "carrot",        "hot dog",     "pizza",
      "donut",         "cake",         "chair",         "sofa",          "pottedplant", "bed",
      "diningtable",   "toilet",       "tvmonitor",     "laptop",        "mouse",       "remote",
      "keyboard",      "cell phone",   "microwave",     "oven",          "toaster",     "sink",
      "refrigerator",  "book",         "clock",         "vase",          "scissors",    "teddy bear",
      "hair drier",    "toothbrush"};
  return names;
}

} // namespace ave::perception::detect
