#include "ave/perception/detect/detector.hpp"
#include "tensor_text.hpp"

#include "darknet_cfg.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <fstream>
#include <optional>

namespace ave::perception::detect {
namespace {

namespace fs = std::filesystem;

const std::string options_input = "detector options";

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

void require_readable_file(const fs::path& p, const char* what) {
  std::error_code ec;
  const auto st = fs::status(p, ec);
  if (ec || !fs::exists(st)) throw base::core::InputError(p.string(), fmt::format("{} does not exist", what));
  if (!fs::is_regular_file(st)) throw base::core::InputError(p.string(), fmt::format("{} is not a regular file", what));
  std::ifstream in(p, std::ios::binary);
  if (!in) throw base::core::InputError(p.string(), fmt::format("cannot open {}", what));
}

std::vector<std::string> read_names(const fs::path& p) {
  require_readable_file(p, "class names file");
  std::ifstream in(p);
  std::vector<std::string> names;
  std::string line;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) line.pop_back();
    names.push_back(line);
  }
  if (in.bad()) throw base::core::InputError(p.string(), "read error");
  // Trailing blank lines are an editor's, not classes.
  while (!names.empty() && names.back().empty()) names.pop_back();
  if (names.empty()) throw base::core::InputError(p.string(), "class names file is empty");
  return names;
}

int default_input_size(ModelFormat f) {
  switch (f) {
    case ModelFormat::yolox: return 416;
    case ModelFormat::yolov5:
    case ModelFormat::yolov8: return 640;
    default: return 0;
  }
}

std::int64_t since_ns(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count();
}

std::size_t largest_output(const std::vector<cv::Mat>& outs) {
  std::size_t best = 0;
  for (std::size_t i = 1; i < outs.size(); ++i)
    if (outs[i].total() > outs[best].total()) best = i;
  return best;
}

} // namespace

double hog_confidence(double svm_weight) { return 1.0 - std::exp(-std::max(svm_weight, 0.0)); }

struct Detector::Impl {
  DetectorOptions options;  // resolved
  bool hog = false;
  cv::dnn::Net net;
  std::vector<std::string> output_names;
  cv::HOGDescriptor hog_descriptor;
  bool decoded_in_graph = false;  // yolox exported with its decode: rows decode as yolov5
  cv::Size input;
  std::vector<std::string> names;
  std::vector<char> keep_class;  // empty: every class
  std::string model_name;        // file name, for messages
  std::string description;
  StageTimes times;

  // net.setInput + net.forward; cv::Exception becomes InputError naming the model.
  std::vector<cv::Mat> run(const cv::Mat& blob) {
    std::vector<cv::Mat> outs;
    try {
      net.setInput(blob);
      net.forward(outs, output_names);
    } catch (const cv::Exception& e) {
      throw base::core::InputError(options.model_path.string(), fmt::format("OpenCV forward pass failed at {}x{}: {}", input.width, input.height, e.what()));
    }
    return outs;
  }

  // A grey image through the whole preprocessing and the net: proves the model runs and shows
  // its output layout.
  std::vector<cv::Mat> probe(const Detector& self) {
    const cv::Mat grey(input.height, input.width, CV_8UC3, cv::Scalar::all(114));
    return run(self.preprocess(grey).blob);
  }

  void load_darknet(const fs::path& cfg_path, const fs::path& weights_path) {
    require_readable_file(cfg_path, "darknet cfg");
    require_readable_file(weights_path, "darknet weights");
    const auto cfg = internal::read_darknet_cfg(cfg_path);
    if (cfg.weight_floats) {
      const std::int64_t need = internal::darknet_weights_header_bytes(weights_path) + 4 * *cfg.weight_floats;
      const auto have = static_cast<std::int64_t>(fs::file_size(weights_path));
      if (have < need)
        throw base::core::InputError(weights_path.string(), fmt::format("darknet weights are truncated: {} needs {} bytes, the file has {}",
                                                            cfg_path.filename().string(), need, have));
      if (have > need)
        spdlog::warn("{}: {} bytes more than {} needs; darknet ignores them", weights_path.string(), have - need,
                     cfg_path.filename().string());
    } else {
      spdlog::info("{}: layer [{}] is not counted, weights size not checked", cfg_path.string(), cfg.uncounted_layer);
    }
    try {
      net = cv::dnn::readNetFromDarknet(cfg_path.string(), weights_path.string());
    } catch (const cv::Exception& e) {
      throw base::core::InputError(weights_path.string(), fmt::format("OpenCV cannot load it with {}: {}", cfg_path.string(), e.what()));
    }
    if (net.empty()) throw base::core::InputError(weights_path.string(), "OpenCV loaded an empty network");
    if (options.input_size_px == 0)
      input = cv::Size(cfg.width_px, cfg.height_px);
    options.config_path = cfg_path;
  }

  void load_onnx(const fs::path& onnx) {
    require_readable_file(onnx, "ONNX model");
    try {
      net = cv::dnn::readNetFromONNX(onnx.string());
    } catch (const cv::Exception& e) {
      throw base::core::InputError(onnx.string(), fmt::format("OpenCV cannot load this ONNX model: {}", e.what()));
    }
    if (net.empty()) throw base::core::InputError(onnx.string(), "OpenCV loaded an empty network");
  }
};

Detector::Detector(DetectorOptions options) : impl_(std::make_unique<Impl>()) {
  validate(options, options_input);
  Impl& d = *impl_;
  d.options = std::move(options);
  DetectorOptions& o = d.options;

  if (o.model_path.empty()) {
    d.hog = true;
    d.hog_descriptor.setSVMDetector(cv::HOGDescriptor::getDefaultPeopleDetector());
    d.input = d.hog_descriptor.winSize;
    d.names = {"person"};
    o.format = ModelFormat::automatic;
    o.resize = ResizeMode::automatic;
    o.names_path.clear();
    spdlog::warn("no detection model configured: using OpenCV's HOG people detector (people only, at least {}x{} px tall)",
                 d.input.width, d.input.height);
  } else {
    d.model_name = o.model_path.filename().string();
    require_readable_file(o.model_path, "model file");
    const std::string ext = lower(o.model_path.extension().string());
    const bool darknet_file = ext == ".weights" || ext == ".cfg";
    if (!darknet_file && ext != ".onnx")
      throw base::core::InputError(o.model_path.string(), fmt::format("unsupported model file type '{}' (expected .weights with its .cfg, or .onnx)", ext));
    if (darknet_file && o.format != ModelFormat::automatic && o.format != ModelFormat::darknet)
      throw base::core::InputError(o.model_path.string(), fmt::format("format {} needs an ONNX model, this is a darknet file", to_string(o.format)));
    if (!darknet_file && o.format == ModelFormat::darknet)
      throw base::core::InputError(o.model_path.string(), "format darknet needs a .weights file with its .cfg, this is ONNX");
    if (o.input_size_px > 0) d.input = cv::Size(o.input_size_px, o.input_size_px);

    if (darknet_file) {
      o.format = ModelFormat::darknet;
      fs::path weights = o.model_path, cfg = o.config_path;
      if (ext == ".cfg") {
        cfg = o.model_path;
        weights = fs::path(o.model_path).replace_extension(".weights");
      } else if (cfg.empty()) {
        cfg = fs::path(o.model_path).replace_extension(".cfg");
      }
      d.load_darknet(cfg, weights);
      o.model_path = weights;
    } else {
      d.load_onnx(o.model_path);
    }
    try {
      d.net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
      d.net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
      d.output_names = d.net.getUnconnectedOutLayersNames();
    } catch (const cv::Exception& e) {
      throw base::core::InputError(o.model_path.string(), fmt::format("OpenCV cannot prepare the network: {}", e.what()));
    }

    // Probe run: settles the ONNX format and input size, and checks the output shape.
    std::vector<cv::Mat> outs;
    if (o.format == ModelFormat::automatic) {
      // The output layout is known only after a forward pass, and the default input size only
      // once the format is known: probe at 640 (ultralytics' fixed-size exports need it), then
      // 416 and 320 (fixed-size YOLOX exports), and re-probe at the format's default size.
      std::vector<int> sizes = o.input_size_px > 0 ? std::vector<int>{o.input_size_px} : std::vector<int>{640, 416, 320};
      const ResizeMode asked_resize = o.resize;
      std::string failures;
      for (int s : sizes) {
        d.input = cv::Size(s, s);
        o.resize = ResizeMode::stretch;  // any layout works for the probe
        try {
          outs = d.probe(*this);
          break;
        } catch (const base::core::InputError& e) {
          failures += fmt::format("\n  {}x{}: {}", s, s, e.what());
        }
      }
      if (outs.empty()) throw base::core::InputError(o.model_path.string(), "the network does not run at any probe size:" + failures);
      const auto guess = guess_onnx_format(outs, d.input);
      if (guess.format == ModelFormat::automatic)
        throw base::core::InputError(o.model_path.string(),
                         fmt::format("cannot tell the output format ({}); set the format explicitly (yolov5, yolov8, yolox)", guess.reason));
      spdlog::info("{}: format {} ({})", o.model_path.string(), to_string(guess.format), guess.reason);
      o.format = guess.format;
      d.decoded_in_graph = guess.decoded_in_graph;
      o.resize = asked_resize;
      if (o.input_size_px == 0 && d.input.width != default_input_size(o.format)) {
        const cv::Size probed = d.input;
        d.input = cv::Size(default_input_size(o.format), default_input_size(o.format));
        try {
          outs = d.probe(*this);
        } catch (const base::core::InputError& e) {
          spdlog::info("{}: does not run at its format's default {}x{}, staying at {}x{}", o.model_path.string(), d.input.width,
                       d.input.height, probed.width, probed.height);
          d.input = probed;
          outs = d.probe(*this);
        }
      }
    } else {
      if (d.input.width == 0) d.input = cv::Size(default_input_size(o.format), default_input_size(o.format));
      outs = d.probe(*this);
      if (o.format == ModelFormat::yolox) d.decoded_in_graph = guess_onnx_format(outs, d.input).decoded_in_graph;
    }

    // Class count from the output, checked against what the format says it looks like.
    int classes = -1;
    const cv::Mat& main = outs[largest_output(outs)];
    const auto wrong = [&](const std::string& expected) {
      return base::core::InputError(o.model_path.string(), fmt::format("output {} at {}x{} input does not look like {} ({})", shape_text(main),
                                                           d.input.width, d.input.height, to_string(o.format), expected));
    };
    switch (o.format) {
      case ModelFormat::darknet:
        for (const auto& m : outs) {
          if (m.dims != 2 || m.size[1] < 6) throw wrong("2-D rows x (5 + classes) per [yolo] layer");
          if (classes >= 0 && classes != m.size[1] - 5) throw wrong("the same class count in every [yolo] layer");
          classes = m.size[1] - 5;
        }
        break;
      case ModelFormat::yolov5:
      case ModelFormat::yolox:
        if (main.dims != 3 || main.size[0] != 1 || main.size[2] < 6) throw wrong("1 x N x (5 + classes)");
        classes = main.size[2] - 5;
        break;
      case ModelFormat::yolov8:
        if (main.dims != 3 || main.size[0] != 1 || main.size[1] < 5 || main.size[1] >= main.size[2]) throw wrong("1 x (4 + classes) x N");
        classes = main.size[1] - 4;
        break;
      case ModelFormat::automatic: break;
    }
    try {  // a decoder's own shape check, e.g. yolox rows vs grid cells
      (void)decode(outs, stretch_transform(d.input, d.input));
    } catch (const base::core::InputError& e) {
      throw base::core::InputError(o.model_path.string(), e.what());
    }

    // Class names: explicit file, else coco.names beside the model, else built-in COCO-80.
    if (o.names_path.empty()) {
      const fs::path beside = o.model_path.parent_path() / "coco.names";
      std::error_code ec;
      if (fs::is_regular_file(beside, ec)) o.names_path = beside;
    }
    if (!o.names_path.empty()) {
      d.names = read_names(o.names_path);
      if (static_cast<int>(d.names.size()) != classes)
        throw base::core::InputError(o.names_path.string(), fmt::format("has {} class names, but {} has {} classes", d.names.size(),
                                                            d.model_name, classes));
    } else if (classes == static_cast<int>(coco80_class_names().size())) {
      d.names = coco80_class_names();
    } else {
      spdlog::warn("{}: {} classes and no names file; labels are class_<n>", o.model_path.string(), classes);
      for (int i = 0; i < classes; ++i) d.names.push_back(fmt::format("class_{}", i));
    }
  }

  if (!o.classes.empty()) {
    d.keep_class.assign(d.names.size(), 0);
    for (const auto& c : o.classes) {
      const auto it = std::find(d.names.begin(), d.names.end(), c);
      if (it == d.names.end())
        throw base::core::InputError(options_input, fmt::format("class '{}' is not one of the {} classes of {}", c, d.names.size(),
                                                    d.hog ? std::string("the HOG people detector (only 'person')") : d.model_name));
      d.keep_class[static_cast<std::size_t>(it - d.names.begin())] = 1;
    }
  }

  if (d.hog) {
    d.description = fmt::format("HOG people detector (OpenCV default people SVM, {}x{} window)", d.input.width, d.input.height);
  } else {
    const bool letterbox = o.resize == ResizeMode::letterbox || (o.resize == ResizeMode::automatic && o.format != ModelFormat::darknet);
    d.description = fmt::format("{}: {}{} {}x{} {}", d.model_name, to_string(o.format), d.decoded_in_graph ? " (decoded in graph)" : "",
                                d.input.width, d.input.height,
                                letterbox ? (o.format == ModelFormat::yolox ? "letterbox (top-left)" : "letterbox (centred)") : "stretch");
  }
  d.description += fmt::format(", conf {:g}, NMS {:g} {}", o.confidence_threshold, o.nms_iou_threshold,
                               o.class_agnostic_nms ? "class-agnostic" : "per class");
  if (!o.classes.empty()) d.description += fmt::format(", classes {}", fmt::join(o.classes, ","));
  if (o.input_size_px == 0) o.input_size_px = d.input.width == d.input.height ? d.input.width : 0;
  if (o.resize == ResizeMode::automatic && !d.hog)
    o.resize = o.format == ModelFormat::darknet ? ResizeMode::stretch : ResizeMode::letterbox;
}

Detector::~Detector() = default;
Detector::Detector(Detector&&) noexcept = default;
Detector& Detector::operator=(Detector&&) noexcept = default;

const std::string& Detector::description() const { return impl_->description; }
const DetectorOptions& Detector::options() const { return impl_->options; }
bool Detector::uses_hog() const { return impl_->hog; }
cv::Size Detector::input_size() const { return impl_->input; }
const std::vector<std::string>& Detector::class_names() const { return impl_->names; }
const StageTimes& Detector::last_stage_times() const { return impl_->times; }

PreparedInput Detector::preprocess(const cv::Mat& image) const {
  const Impl& d = *impl_;
  if (image.empty()) throw base::core::InputError("image", "empty image");
  cv::Mat bgr;
  switch (image.type()) {
    case CV_8UC3: bgr = image; break;
    case CV_8UC1: cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR); break;
    case CV_8UC4: cv::cvtColor(image, bgr, cv::COLOR_BGRA2BGR); break;
    default: throw base::core::InputError("image", fmt::format("unsupported pixel type {} (expected 8-bit BGR, grey or BGRA)", image.type()));
  }
  PreparedInput p;
  if (d.hog) {
    p.blob = bgr;
    p.transform = stretch_transform(bgr.size(), bgr.size());
    return p;
  }
  const ModelFormat f = d.options.format;
  const ResizeMode r = d.options.resize == ResizeMode::automatic
                           ? (f == ModelFormat::darknet ? ResizeMode::stretch : ResizeMode::letterbox)
                           : d.options.resize;
  if (r == ResizeMode::stretch) {
    p.transform = stretch_transform(bgr.size(), d.input);
  } else {
    // darknet's own letterbox_image fills with 0.5 grey; the ONNX exporters' with 114.
    p.transform = letterbox_transform(bgr.size(), d.input, f == ModelFormat::yolox ? LetterboxPlacement::top_left : LetterboxPlacement::centred,
                                      f == ModelFormat::darknet ? 128 : 114);
  }
  const cv::Mat placed = apply_transform(bgr, p.transform);
  // YOLOX was trained on raw BGR 0..255; darknet and ultralytics on RGB 0..1.
  if (f == ModelFormat::yolox)
    p.blob = cv::dnn::blobFromImage(placed, 1.0, cv::Size(), cv::Scalar(), false, false);
  else
    p.blob = cv::dnn::blobFromImage(placed, 1.0 / 255.0, cv::Size(), cv::Scalar(), true, false);
  return p;
}

std::vector<cv::Mat> Detector::forward(const cv::Mat& blob) {
  Impl& d = *impl_;
  if (!d.hog) return d.run(blob);
  std::vector<cv::Rect> found;
  std::vector<double> weights;
  // Window stride 8 and padding 32 as OpenCV's people detection sample; scale step 1.05;
  // groupRectangles with 2 neighbours merges the overlapping windows (keeping the best weight).
  d.hog_descriptor.detectMultiScale(blob, found, weights, 0.0, cv::Size(8, 8), cv::Size(32, 32), 1.05, 2.0, false);
  cv::Mat rows(static_cast<int>(found.size()), 5, CV_32F);
  for (std::size_t i = 0; i < found.size(); ++i) {
    float* row = rows.ptr<float>(static_cast<int>(i));
    row[0] = static_cast<float>(found[i].x);
    row[1] = static_cast<float>(found[i].y);
    row[2] = static_cast<float>(found[i].width);
    row[3] = static_cast<float>(found[i].height);
    row[4] = static_cast<float>(i < weights.size() ? weights[i] : 0.0);
  }
  return {rows};
}

std::vector<Detection> Detector::decode(const std::vector<cv::Mat>& outputs, const InputTransform& transform) const {
  const Impl& d = *impl_;
  const DetectorOptions& o = d.options;
  std::vector<Detection> candidates;
  if (d.hog) {
    if (outputs.empty() || outputs[0].cols != 5) throw base::core::InputError("network output", "HOG output must be N x 5");
    for (int r = 0; r < outputs[0].rows; ++r) {
      const float* row = outputs[0].ptr<float>(r);
      Detection det;
      det.class_id = 0;
      det.confidence = hog_confidence(row[4]);
      if (det.confidence < o.confidence_threshold) continue;
      // HOG windows include a margin around the person (the 64x128 window holds a 48x96 body):
      // shrink as OpenCV's sample does, to 80 % of width and height, 7 % down from the top.
      det.box.x_px = row[0] + 0.1 * row[2];
      det.box.y_px = row[1] + 0.07 * row[3];
      det.box.w_px = 0.8 * row[2];
      det.box.h_px = 0.8 * row[3];
      det.box = transform.to_image(det.box.x_px, det.box.y_px, det.box.w_px, det.box.h_px);
      candidates.push_back(std::move(det));
    }
  } else if (!outputs.empty()) {
    const cv::Mat& main = outputs[largest_output(outputs)];
    switch (o.format) {
      case ModelFormat::darknet: candidates = decode_darknet(outputs, transform, o.confidence_threshold); break;
      case ModelFormat::yolov5: candidates = decode_yolov5(main, transform, o.confidence_threshold); break;
      case ModelFormat::yolov8: candidates = decode_yolov8(main, transform, o.confidence_threshold); break;
      case ModelFormat::yolox:
        candidates = d.decoded_in_graph ? decode_yolov5(main, transform, o.confidence_threshold)
                                        : decode_yolox(main, transform, o.confidence_threshold);
        break;
      case ModelFormat::automatic: break;
    }
  }
  if (!d.keep_class.empty())
    std::erase_if(candidates, [&](const Detection& c) {
      return c.class_id < 0 || static_cast<std::size_t>(c.class_id) >= d.keep_class.size() || !d.keep_class[static_cast<std::size_t>(c.class_id)];
    });
  auto kept = non_maximum_suppression(std::move(candidates), o.nms_iou_threshold, o.class_agnostic_nms);
  for (auto& k : kept)
    k.label = k.class_id >= 0 && static_cast<std::size_t>(k.class_id) < d.names.size() ? d.names[static_cast<std::size_t>(k.class_id)]
                                                                                       : fmt::format("class_{}", k.class_id);
  return kept;
}

std::vector<Detection> Detector::detect(const cv::Mat& bgr) {
  using clock = std::chrono::steady_clock;
  StageTimes t;
  auto t0 = clock::now();
  const PreparedInput p = preprocess(bgr);
  t.preprocess_ns = since_ns(t0);
  t0 = clock::now();
  const auto outs = forward(p.blob);
  t.forward_ns = since_ns(t0);
  t0 = clock::now();
  auto dets = decode(outs, p.transform);
  t.decode_ns = since_ns(t0);
  impl_->times = t;
  return dets;
}

} // namespace ave::perception::detect
