#pragma once
// The steps between a network's raw output and Detections in original-image pixels, each a free
// function so it can be tested on a hand-made tensor: the input transform (stretch or
// letterbox, and its inverse), one decoder per output format, NMS, and the rule that tells
// ONNX output formats apart.
#include "ave/perception/detect/detection.hpp"
#include "ave/perception/detect/detector_options.hpp"

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace ave::perception::detect {

// How the original image was placed into the network input: input = image * scale + pad, per
// axis. Stretch: scale_x = input_w / image_w, scale_y = input_h / image_h, no pad. Letterbox:
// one scale r for both axes, the resized image (resized_w x resized_h) pasted at (pad_x, pad_y)
// on a canvas filled with pad_value.
struct InputTransform {
  int image_w_px = 0, image_h_px = 0;
  int input_w_px = 0, input_h_px = 0;
  int resized_w_px = 0, resized_h_px = 0;
  double scale_x = 1, scale_y = 1;
  int pad_x_px = 0, pad_y_px = 0;
  int pad_value = 114;

  // A box given in network-input pixels, in original-image pixels.
  BoxPx to_image(double x_in_px, double y_in_px, double w_in_px, double h_in_px) const;
};

enum class LetterboxPlacement {
  top_left,  // YOLOX: the resized image at (0, 0), so only the scale is undone
  centred,   // YOLOv5/v8 (ultralytics LetterBox): padding split evenly
};

InputTransform stretch_transform(cv::Size image, cv::Size input);
// r = min(input_w / image_w, input_h / image_h). top_left: resized = floor(image * r), as
// YOLOX's preproc; centred: resized = round(image * r), pad = round(slack / 2 - 0.1), as
// ultralytics' LetterBox, so boxes map back exactly as those projects map them.
InputTransform letterbox_transform(cv::Size image, cv::Size input, LetterboxPlacement placement, int pad_value = 114);

// The network-input image (input_w x input_h, CV_8UC3, still BGR 0..255) that `t` describes.
cv::Mat apply_transform(const cv::Mat& bgr, const InputTransform& t);

// The decoders. Each returns every prediction whose score is >= confidence_threshold, with its
// best class (class_id set, label left empty) and its box in original-image pixels through `t`,
// unsorted and before NMS. Output tensors are CV_32F; a wrong shape throws ave::base::core::InputError with
// input "network output".

// Darknet through OpenCV's region layer: one 2-D Mat per [yolo] layer, rows x (5 + classes):
// cx, cy, w, h normalised to the input, objectness, class scores already times objectness.
// score = max class score (not multiplied again).
std::vector<Detection> decode_darknet(const std::vector<cv::Mat>& outputs, const InputTransform& t,
                                      double confidence_threshold);
// YOLOX without in-graph decode: 1 x N x (5 + classes) (or N x (5 + classes)), rows grouped by
// stride 8, 16, 32, row-major within a level. cx = (dx + gx) * s, w = exp(lw) * s; objectness and
// class probabilities already sigmoided; score = obj * max class.
std::vector<Detection> decode_yolox(const cv::Mat& output, const InputTransform& t, double confidence_threshold);
// YOLOv5 (and YOLOX with in-graph decode): 1 x N x (5 + classes), cx, cy, w, h in input pixels,
// objectness, class probabilities; score = obj * max class.
std::vector<Detection> decode_yolov5(const cv::Mat& output, const InputTransform& t, double confidence_threshold);
// YOLOv8 / YOLO11: 1 x (4 + classes) x N (one column per prediction), cx, cy, w, h in input
// pixels, then class probabilities; score = max class.
std::vector<Detection> decode_yolov8(const cv::Mat& output, const InputTransform& t, double confidence_threshold);

// Greedy NMS as cv::dnn::NMSBoxes does it (best score first; a box is dropped when its IoU with a
// kept box is above iou_threshold), per class unless class_agnostic. Returns the kept boxes by
// descending confidence (ties keep their input order).
std::vector<Detection> non_maximum_suppression(std::vector<Detection> candidates, double iou_threshold,
                                               bool class_agnostic);

// What a probe run's output says about an ONNX model's format, for an S_w x S_h input.
struct OnnxFormatGuess {
  ModelFormat format = ModelFormat::automatic;  // automatic: could not tell
  bool decoded_in_graph = false;  // yolox exported with decode_in_inference (decode as yolov5)
  std::string reason;             // why, for the log or the error message
};
// The rule, with G = sum over strides 8, 16, 32 of (S_w/s)*(S_h/s) (and G6 including stride 64):
//  - 3-D 1 x C x N with C < N, C >= 5 and N == G: yolov8 (transposed head, no objectness).
//  - 3-D 1 x N x C with C >= 6: look at the box-centre columns 0 and 1 over all rows. If their
//    largest magnitude is >= S/4 the boxes are decoded (input pixels): N == 3G or 3G6 (three
//    anchors per cell) -> yolov5; N == G -> a YOLOX export with in-graph decode (decoded yolox).
//    If it is < S/8 the values are raw grid offsets: N == G -> yolox. Anything else (including
//    a largest magnitude between S/8 and S/4) is ambiguous: format stays automatic and the
//    caller must ask for an explicit format.
// `outputs` are all outputs of the net; the one with the most elements is examined.
OnnxFormatGuess guess_onnx_format(const std::vector<cv::Mat>& outputs, cv::Size input);

} // namespace ave::perception::detect
