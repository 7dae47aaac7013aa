#pragma once
// One object detector: a loaded network (or OpenCV's HOG people detector when no model is
// configured) and the decoding its format needs. detect() returns boxes in original-image pixels.
//
// Not thread-safe: a cv::dnn::Net keeps per-forward state. Use one Detector per worker thread
// (constructing one per thread from the same options is cheap next to running it).
#include "ave/perception/detect/decode.hpp"
#include "ave/perception/detect/detection.hpp"
#include "ave/perception/detect/detector_options.hpp"

#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace ave::perception::detect {

// Wall time of the three stages of the last detect() (steady clock), for benchmarks and logs.
struct StageTimes {
  std::int64_t preprocess_ns = 0;  // transform + blob (HOG: colour conversion)
  std::int64_t forward_ns = 0;     // net.setInput + net.forward (HOG: detectMultiScale)
  std::int64_t decode_ns = 0;      // decode + class filter + NMS + labels
  std::int64_t total_ns() const { return preprocess_ns + forward_ns + decode_ns; }
};

// A network input ready for forward(): the blob and how the image was placed in it.
struct PreparedInput {
  cv::Mat blob;  // 1 x 3 x H x W CV_32F (HOG: the 8-bit BGR image itself)
  InputTransform transform;
};

class Detector {
public:
  // Loads the model and runs one probe forward pass on a grey image (which also settles the
  // ONNX format when it is automatic, and the class count). Throws ave::base::core::InputError naming the
  // file at fault: a missing or unreadable model, config or names file; a file OpenCV cannot
  // parse; darknet weights shorter than the cfg needs (truncated); a format the output does not
  // match; class names that do not match the model's class count; an unknown class in
  // options.classes; out-of-range options.
  explicit Detector(DetectorOptions options);
  ~Detector();
  Detector(Detector&&) noexcept;
  Detector& operator=(Detector&&) noexcept;
  Detector(const Detector&) = delete;
  Detector& operator=(const Detector&) = delete;

  // Detections by descending confidence, boxes in the pixels of `bgr` (not clipped). `bgr` is
  // CV_8UC3 BGR; CV_8UC1 (grey) and CV_8UC4 (BGRA) are converted. An empty image or another
  // type throws ave::base::core::InputError ("image").
  std::vector<Detection> detect(const cv::Mat& bgr);

  // e.g. "yolox_nano.onnx: yolox 416x416 letterbox (top-left), conf 0.25, nms 0.45 per class".
  const std::string& description() const;
  // The options with everything automatic resolved: format, input size, resize, config and
  // names paths (names_path empty when the built-in COCO list is used).
  const DetectorOptions& options() const;
  bool uses_hog() const;
  cv::Size input_size() const;  // network input (HOG: 64 x 128, its window)
  const std::vector<std::string>& class_names() const;

  // The stages of detect(), public for benchmarks and tests:
  //   detect(bgr) == decode(forward(preprocess(bgr).blob), preprocess(bgr).transform).
  PreparedInput preprocess(const cv::Mat& bgr) const;
  std::vector<cv::Mat> forward(const cv::Mat& blob);
  std::vector<Detection> decode(const std::vector<cv::Mat>& outputs, const InputTransform& transform) const;
  // The stage times of the last detect().
  const StageTimes& last_stage_times() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// How a HOG SVM score (the signed distance to the people detector's hyperplane, >= 0 for every
// window it reports) becomes a confidence: 1 - exp(-max(weight, 0)). 0 at the decision boundary,
// 0.63 at the SVM margin (weight 1), 0.86 at weight 2; monotone, so ranking and thresholds keep
// their order. The default confidence threshold 0.25 drops weights below 0.29.
double hog_confidence(double svm_weight);

} // namespace ave::perception::detect
