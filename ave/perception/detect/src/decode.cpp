#include "ave/perception/detect/decode.hpp"
#include "tensor_text.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace ave::perception::detect {
namespace {

const std::string network_output = "network output";

// A tensor seen as rows x cols floats: 2-D R x C, or 3-D 1 x R x C.
struct Table {
  const float* data = nullptr;
  int rows = 0, cols = 0;
  float at(int r, int c) const { return data[static_cast<std::size_t>(r) * static_cast<std::size_t>(cols) + static_cast<std::size_t>(c)]; }
};

Table as_table(const cv::Mat& m, int min_cols, const char* what) {
  if (m.type() != CV_32F || !m.isContinuous())
    throw base::core::InputError(network_output, fmt::format("{}: expected a continuous CV_32F tensor, got type {} shape {}", what, m.type(), shape_text(m)));
  Table t;
  if (m.dims == 2) {
    t.rows = m.size[0];
    t.cols = m.size[1];
  } else if (m.dims == 3 && m.size[0] == 1) {
    t.rows = m.size[1];
    t.cols = m.size[2];
  } else {
    throw base::core::InputError(network_output, fmt::format("{}: expected a 1 x N x C or N x C tensor, got {}", what, shape_text(m)));
  }
  if (t.cols < min_cols)
    throw base::core::InputError(network_output, fmt::format("{}: expected at least {} values per prediction, got {}", what, min_cols, shape_text(m)));
  t.data = m.ptr<float>();
  return t;
}

// The best class among `count` scores starting at `first`.
std::pair<int, float> best_class(const float* first, int count) {
  int best = 0;
  for (int c = 1; c < count; ++c)
    if (first[c] > first[best]) best = c;
  return {best, first[best]};
}

Detection make(int class_id, double score, const BoxPx& box) {
  Detection d;
  d.class_id = class_id;
  d.confidence = score;
  d.box = box;
  return d;
}

long grid_cells(cv::Size input, std::initializer_list<int> strides) {
  long n = 0;
  for (int s : strides) n += static_cast<long>(input.width / s) * static_cast<long>(input.height / s);
  return n;
}

} // namespace

BoxPx InputTransform::to_image(double x_in_px, double y_in_px, double w_in_px, double h_in_px) const {
  BoxPx b;
  b.x_px = (x_in_px - pad_x_px) / scale_x;
  b.y_px = (y_in_px - pad_y_px) / scale_y;
  b.w_px = std::max(0.0, w_in_px / scale_x);
  b.h_px = std::max(0.0, h_in_px / scale_y);
  return b;
}

InputTransform stretch_transform(cv::Size image, cv::Size input) {
  InputTransform t;
  t.image_w_px = image.width;
  t.image_h_px = image.height;
  t.input_w_px = t.resized_w_px = input.width;
  t.input_h_px = t.resized_h_px = input.height;
  t.scale_x = static_cast<double>(input.width) / image.width;
  t.scale_y = static_cast<double>(input.height) / image.height;
  return t;
}

InputTransform letterbox_transform(cv::Size image, cv::Size input, LetterboxPlacement placement, int pad_value) {
  InputTransform t;
  t.image_w_px = image.width;
  t.image_h_px = image.height;
  t.input_w_px = input.width;
  t.input_h_px = input.height;
  t.pad_value = pad_value;
  // The side that limits the scale fills the input exactly; the other is computed from the exact
  // ratio in integers, because in floating point w * (S / w) can come out as S - 1e-14 and floor
  // to one column less (YOLOX's Python preproc does lose that column, for 773x512 at 416; its
  // C++ demo and the README reference tables do not, and the column changes confidences by up
  // to 0.06).
  const bool width_limits = static_cast<long>(input.width) * image.height <= static_cast<long>(input.height) * image.width;
  const long num = width_limits ? input.width : input.height, den = width_limits ? image.width : image.height;
  const double r = static_cast<double>(num) / static_cast<double>(den);
  t.scale_x = t.scale_y = r;
  const long other = width_limits ? image.height : image.width;
  long other_resized = 0;
  if (placement == LetterboxPlacement::top_left) {
    // YOLOX preproc: int(w * r), int(h * r).
    other_resized = other * num / den;
  } else {
    // ultralytics LetterBox: round(w * r), Python's round (half to even, as nearbyint), and the
    // padding before the image round(slack / 2 - 0.1).
    other_resized = static_cast<long>(std::nearbyint(static_cast<double>(other * num) / static_cast<double>(den)));
  }
  t.resized_w_px = static_cast<int>(width_limits ? input.width : other_resized);
  t.resized_h_px = static_cast<int>(width_limits ? other_resized : input.height);
  t.resized_w_px = std::clamp(t.resized_w_px, 1, input.width);
  t.resized_h_px = std::clamp(t.resized_h_px, 1, input.height);
  if (placement == LetterboxPlacement::centred) {
    t.pad_x_px = static_cast<int>(std::lround((input.width - t.resized_w_px) / 2.0 - 0.1));
    t.pad_y_px = static_cast<int>(std::lround((input.height - t.resized_h_px) / 2.0 - 0.1));
  }
  return t;
}

cv::Mat apply_transform(const cv::Mat& bgr, const InputTransform& t) {
  const bool letterbox = t.resized_w_px != t.input_w_px || t.resized_h_px != t.input_h_px || t.pad_x_px != 0 || t.pad_y_px != 0;
  cv::Mat resized;
  if (bgr.cols == t.resized_w_px && bgr.rows == t.resized_h_px)
    resized = bgr;
  else
    cv::resize(bgr, resized, cv::Size(t.resized_w_px, t.resized_h_px), 0, 0, cv::INTER_LINEAR);
  if (!letterbox) return resized;
  cv::Mat canvas(t.input_h_px, t.input_w_px, CV_8UC3, cv::Scalar::all(t.pad_value));
  resized.copyTo(canvas(cv::Rect(t.pad_x_px, t.pad_y_px, t.resized_w_px, t.resized_h_px)));
  return canvas;
}

std::vector<Detection> decode_darknet(const std::vector<cv::Mat>& outputs, const InputTransform& t, double conf) {
  std::vector<Detection> out;
  for (const auto& m : outputs) {
    const Table tab = as_table(m, 6, "darknet region output");
    for (int r = 0; r < tab.rows; ++r) {
      const float* row = tab.data + static_cast<std::size_t>(r) * static_cast<std::size_t>(tab.cols);
      // Class scores are already objectness * class probability (OpenCV's region layer).
      const auto [cls, score] = best_class(row + 5, tab.cols - 5);
      if (score < conf) continue;
      const double in_w = t.input_w_px, in_h = t.input_h_px;
      const double w = row[2] * in_w, h = row[3] * in_h;
      const double x = row[0] * in_w - 0.5 * w, y = row[1] * in_h - 0.5 * h;
      out.push_back(make(cls, score, t.to_image(x, y, w, h)));
    }
  }
  return out;
}

std::vector<Detection> decode_yolox(const cv::Mat& output, const InputTransform& t, double conf) {
  const Table tab = as_table(output, 6, "yolox output");
  const cv::Size input(t.input_w_px, t.input_h_px);
  const long expected = grid_cells(input, {8, 16, 32});
  if (tab.rows != expected)
    throw base::core::InputError(network_output, fmt::format("yolox output has {} rows, but a {}x{} input gives {} grid cells (strides 8, 16, 32)",
                                                 tab.rows, input.width, input.height, expected));
  std::vector<Detection> out;
  int r = 0;
  for (int stride : {8, 16, 32}) {
    const int gw = input.width / stride, gh = input.height / stride;
    for (int gy = 0; gy < gh; ++gy) {
      for (int gx = 0; gx < gw; ++gx, ++r) {
        const float* row = tab.data + static_cast<std::size_t>(r) * static_cast<std::size_t>(tab.cols);
        const auto [cls, prob] = best_class(row + 5, tab.cols - 5);
        const double score = static_cast<double>(row[4]) * prob;
        if (score < conf) continue;
        const double cx = (static_cast<double>(row[0]) + gx) * stride, cy = (static_cast<double>(row[1]) + gy) * stride;
        const double w = std::exp(static_cast<double>(row[2])) * stride, h = std::exp(static_cast<double>(row[3])) * stride;
        out.push_back(make(cls, score, t.to_image(cx - 0.5 * w, cy - 0.5 * h, w, h)));
      }
    }
  }
  return out;
}

std::vector<Detection> decode_yolov5(const cv::Mat& output, const InputTransform& t, double conf) {
  const Table tab = as_table(output, 6, "yolov5 output");
  std::vector<Detection> out;
  for (int r = 0; r < tab.rows; ++r) {
    const float* row = tab.data + static_cast<std::size_t>(r) * static_cast<std::size_t>(tab.cols);
    // Cheap reject on objectness first: most rows are background.
    if (row[4] < conf) continue;
    const auto [cls, prob] = best_class(row + 5, tab.cols - 5);
    const double score = static_cast<double>(row[4]) * prob;
    if (score < conf) continue;
    const double w = row[2], h = row[3];
    out.push_back(make(cls, score, t.to_image(row[0] - 0.5 * w, row[1] - 0.5 * h, w, h)));
  }
  return out;
}

std::vector<Detection> decode_yolov8(const cv::Mat& output, const InputTransform& t, double conf) {
  if (output.type() != CV_32F || !output.isContinuous() || output.dims != 3 || output.size[0] != 1 || output.size[1] < 5)
    throw base::core::InputError(network_output, fmt::format("yolov8 output: expected a 1 x (4 + classes) x N CV_32F tensor, got {}", shape_text(output)));
  const int channels = output.size[1], n = output.size[2];
  const float* data = output.ptr<float>();
  auto at = [&](int c, int i) { return data[static_cast<std::size_t>(c) * static_cast<std::size_t>(n) + static_cast<std::size_t>(i)]; };
  std::vector<Detection> out;
  for (int i = 0; i < n; ++i) {
    int cls = 0;
    float best = at(4, i);
    for (int c = 5; c < channels; ++c)
      if (at(c, i) > best) {
        best = at(c, i);
        cls = c - 4;
      }
    if (best < conf) continue;
    const double w = at(2, i), h = at(3, i);
    out.push_back(make(cls, best, t.to_image(at(0, i) - 0.5 * w, at(1, i) - 0.5 * h, w, h)));
  }
  return out;
}

std::vector<Detection> non_maximum_suppression(std::vector<Detection> candidates, double iou_threshold, bool class_agnostic) {
  std::vector<std::size_t> order(candidates.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return candidates[a].confidence > candidates[b].confidence; });
  std::vector<Detection> kept;
  for (std::size_t i : order) {
    const auto& c = candidates[i];
    bool keep = true;
    for (const auto& k : kept) {
      if (!class_agnostic && k.class_id != c.class_id) continue;
      if (intersection_over_union(k.box, c.box) > iou_threshold) {
        keep = false;
        break;
      }
    }
    if (keep) kept.push_back(std::move(candidates[i]));
  }
  return kept;
}

OnnxFormatGuess guess_onnx_format(const std::vector<cv::Mat>& outputs, cv::Size input) {
  OnnxFormatGuess g;
  if (outputs.empty()) {
    g.reason = "the network has no output";
    return g;
  }
  const auto& m = *std::max_element(outputs.begin(), outputs.end(), [](const cv::Mat& a, const cv::Mat& b) { return a.total() < b.total(); });
  const long G = grid_cells(input, {8, 16, 32});
  const long G6 = grid_cells(input, {8, 16, 32, 64});
  if (m.type() != CV_32F || !m.isContinuous() || m.dims != 3 || m.size[0] != 1) {
    g.reason = fmt::format("output {} is not a 1 x N x C float tensor", shape_text(m));
    return g;
  }
  const int a = m.size[1], b = m.size[2];
  if (a < b && a >= 5 && b == G) {
    g.format = ModelFormat::yolov8;
    g.reason = fmt::format("output 1x{}x{}: one column per grid cell ({} cells), {} classes, no objectness", a, b, G, a - 4);
    return g;
  }
  if (b < 6) {
    g.reason = fmt::format("output {} has fewer than 6 values per prediction", shape_text(m));
    return g;
  }
  const Table tab{m.ptr<float>(), a, b};
  double centre_max = 0;
  for (int r = 0; r < tab.rows; ++r)
    centre_max = std::max({centre_max, std::abs(static_cast<double>(tab.at(r, 0))), std::abs(static_cast<double>(tab.at(r, 1)))});
  const double side = std::min(input.width, input.height);
  const std::string shape = fmt::format("output 1x{}x{}", a, b);
  if (centre_max >= side / 4) {
    if (a == 3 * G || a == 3 * G6) {
      g.format = ModelFormat::yolov5;
      g.reason = fmt::format("{}: 3 anchors per grid cell, decoded centres (up to {:.0f} px)", shape, centre_max);
    } else if (a == G) {
      g.format = ModelFormat::yolox;
      g.decoded_in_graph = true;
      g.reason = fmt::format("{}: one prediction per grid cell, decoded centres (up to {:.0f} px): yolox with in-graph decode", shape, centre_max);
    } else {
      g.reason = fmt::format("{}: decoded boxes, but {} rows is neither 3 x {} (yolov5) nor {} (yolox) grid cells", shape, a, G, G);
    }
  } else if (centre_max < side / 8 && a == G) {
    g.format = ModelFormat::yolox;
    g.reason = fmt::format("{}: one prediction per grid cell, raw centre offsets (|value| <= {:.2f})", shape, centre_max);
  } else {
    g.reason = fmt::format("{}: box centres up to {:.1f} at a {}x{} input look neither raw nor decoded for {} rows",
                           shape, centre_max, input.width, input.height, a);
  }
  return g;
}

} // namespace ave::perception::detect
