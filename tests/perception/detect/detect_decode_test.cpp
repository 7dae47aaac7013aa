// Decoders, transforms, NMS and the ONNX format rule on tensors built here, where the true boxes
// are known: only darknet and YOLOX models are shared, so YOLOv5 and YOLOv8 are tested this way.
#include "ave/base/core/error.hpp"
#include "ave/perception/detect/decode.hpp"
#include "ave/perception/detect/detection.hpp"
#include "ave/perception/detect/detector_options.hpp"

#include "test_support.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <fstream>
#include <random>

namespace ave::perception::detect {
namespace {

constexpr int classes = 80;

struct Truth {
  int class_id;
  double score;
  BoxPx box;  // original-image pixels
};

// The same box in network-input pixels, through the forward transform.
BoxPx to_input(const BoxPx& b, const InputTransform& t) {
  return {b.x_px * t.scale_x + t.pad_x_px, b.y_px * t.scale_y + t.pad_y_px, b.w_px * t.scale_x, b.h_px * t.scale_y};
}

void expect_same_box(const BoxPx& got, const BoxPx& want, double tol_px) {
  EXPECT_NEAR(got.x_px, want.x_px, tol_px);
  EXPECT_NEAR(got.y_px, want.y_px, tol_px);
  EXPECT_NEAR(got.w_px, want.w_px, tol_px);
  EXPECT_NEAR(got.h_px, want.h_px, tol_px);
}

// Finds the decoded detection of each truth (same class) and checks it.
void expect_decoded(const std::vector<Detection>& got, const std::vector<Truth>& truths, double tol_px) {
  ASSERT_EQ(got.size(), truths.size());
  for (const auto& t : truths) {
    const Detection* match = nullptr;
    for (const auto& g : got)
      if (g.class_id == t.class_id && std::abs(g.confidence - t.score) < 1e-5) match = &g;
    ASSERT_NE(match, nullptr) << "class " << t.class_id << " score " << t.score;
    expect_same_box(match->box, t.box, tol_px);
  }
}

const std::vector<Truth> truths = {
    {0, 0.9 * 0.8, {100.0, 50.0, 120.0, 300.0}},     // a person
    {2, 0.7 * 0.95, {600.0, 200.0, 250.0, 120.0}},   // a car
    {16, 0.5 * 0.6, {-10.0, 300.0, 200.0, 150.0}},   // a dog, partly outside (not clipped)
};
const cv::Size image(1000, 500);

TEST(DetectGeometry, IntersectionOverUnion) {
  const BoxPx a{0, 0, 10, 10}, b{5, 0, 10, 10}, c{20, 20, 5, 5}, empty{0, 0, 0, 10};
  EXPECT_DOUBLE_EQ(intersection_over_union(a, a), 1.0);
  EXPECT_DOUBLE_EQ(intersection_over_union(a, b), 50.0 / 150.0);
  EXPECT_DOUBLE_EQ(intersection_over_union(a, c), 0.0);
  EXPECT_DOUBLE_EQ(intersection_over_union(a, empty), 0.0);
  EXPECT_DOUBLE_EQ(intersection_over_union(b, a), intersection_over_union(a, b));
}

TEST(DetectGeometry, LetterboxMatchesReferenceImplementations) {
  // ultralytics LetterBox at 640 for 1000x500: r = 0.64, 640x320, 160 px above and below.
  const auto c = letterbox_transform(image, {640, 640}, LetterboxPlacement::centred);
  EXPECT_DOUBLE_EQ(c.scale_x, 0.64);
  EXPECT_EQ(c.resized_w_px, 640);
  EXPECT_EQ(c.resized_h_px, 320);
  EXPECT_EQ(c.pad_x_px, 0);
  EXPECT_EQ(c.pad_y_px, 160);
  // 768x576 at 640: r = 0.8333, 640x480, slack 160 -> 80 each side.
  const auto d = letterbox_transform({768, 576}, {640, 640}, LetterboxPlacement::centred);
  EXPECT_EQ(d.resized_h_px, 480);
  EXPECT_EQ(d.pad_y_px, 80);
  // Odd slack: 640x427 -> 640x427 at r = 1 in 640; slack 213, round(106.5 - 0.1) = 106 above.
  const auto e = letterbox_transform({640, 427}, {640, 640}, LetterboxPlacement::centred);
  EXPECT_EQ(e.pad_y_px, 106);
  // YOLOX preproc at 416 for 768x576: r = 0.5417, int(768 r) = 416, int(576 r) = 312, top-left.
  const auto x = letterbox_transform({768, 576}, {416, 416}, LetterboxPlacement::top_left);
  EXPECT_EQ(x.resized_w_px, 416);
  EXPECT_EQ(x.resized_h_px, 312);
  EXPECT_EQ(x.pad_x_px, 0);
  EXPECT_EQ(x.pad_y_px, 0);
  // 773x512 at 416: 773 * (416 / 773) is 415.99999999999994 in doubles, but the image fills the
  // width exactly (416 columns, as the yolox-nano README's reference table was made).
  const auto h = letterbox_transform({773, 512}, {416, 416}, LetterboxPlacement::top_left);
  EXPECT_EQ(h.resized_w_px, 416);
  EXPECT_EQ(h.resized_h_px, 275);
}

// A white rectangle drawn into an image, found again in the letterboxed/stretched network input
// and mapped back through to_image, lands where it was drawn: apply_transform and the inverse
// agree.
TEST(DetectGeometry, ApplyTransformAndInverseAgree) {
  cv::Mat img(image, CV_8UC3, cv::Scalar::all(0));
  const cv::Rect drawn(300, 120, 200, 160);
  cv::rectangle(img, drawn, cv::Scalar::all(255), cv::FILLED);
  for (const auto& t : {letterbox_transform(image, {640, 640}, LetterboxPlacement::centred),
                        letterbox_transform(image, {416, 416}, LetterboxPlacement::top_left),
                        stretch_transform(image, {320, 320})}) {
    const cv::Mat in = apply_transform(img, t);
    ASSERT_EQ(in.cols, t.input_w_px);
    ASSERT_EQ(in.rows, t.input_h_px);
    // Pad pixels are grey 114 (letterbox), the rectangle white.
    if (t.pad_y_px > 0) {
      EXPECT_EQ(in.at<cv::Vec3b>(0, 0), cv::Vec3b(114, 114, 114));
    }
    if (t.resized_h_px < t.input_h_px && t.pad_y_px == 0) {
      EXPECT_EQ(in.at<cv::Vec3b>(t.input_h_px - 1, 0), cv::Vec3b(114, 114, 114));
    }
    cv::Mat grey, mask;
    cv::cvtColor(in, grey, cv::COLOR_BGR2GRAY);
    cv::threshold(grey, mask, 200, 255, cv::THRESH_BINARY);
    const cv::Rect found = cv::boundingRect(mask);
    const BoxPx back = t.to_image(found.x, found.y, found.width, found.height);
    // One input pixel is 1/scale image pixels; resampling blurs the edges by about that much.
    const double tol = 1.5 / std::min(t.scale_x, t.scale_y);
    expect_same_box(back, {double(drawn.x), double(drawn.y), double(drawn.width), double(drawn.height)}, tol);
  }
}

TEST(DetectDecode, Yolov5ThroughCentredLetterbox) {
  const auto t = letterbox_transform(image, {640, 640}, LetterboxPlacement::centred);
  const int rows = 3 * (80 * 80 + 40 * 40 + 20 * 20);
  const int sizes[] = {1, rows, 5 + classes};
  cv::Mat out(3, sizes, CV_32F, cv::Scalar(0));
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> low(0.0f, 0.2f), pos(0.0f, 640.0f);
  // Background: low objectness everywhere, random boxes.
  for (int r = 0; r < rows; ++r) {
    float* row = out.ptr<float>(0, r);
    row[0] = pos(rng), row[1] = pos(rng), row[2] = 20, row[3] = 20, row[4] = low(rng);
    for (int c = 0; c < classes; ++c) row[5 + c] = low(rng);
  }
  // obj * class = the truth's score: objectness 0.9/0.7/0.5, class probability the rest.
  const double obj[] = {0.9, 0.7, 0.5};
  for (std::size_t i = 0; i < truths.size(); ++i) {
    float* row = out.ptr<float>(0, 1000 + 5000 * static_cast<int>(i));
    const BoxPx b = to_input(truths[i].box, t);
    row[0] = static_cast<float>(b.x_px + b.w_px / 2), row[1] = static_cast<float>(b.y_px + b.h_px / 2);
    row[2] = static_cast<float>(b.w_px), row[3] = static_cast<float>(b.h_px);
    row[4] = static_cast<float>(obj[i]);
    row[5 + truths[i].class_id] = static_cast<float>(truths[i].score / obj[i]);
  }
  expect_decoded(decode_yolov5(out, t, 0.25), truths, 1e-3);
  // A threshold above the dog's 0.30 drops it.
  EXPECT_EQ(decode_yolov5(out, t, 0.31).size(), 2u);
}

TEST(DetectDecode, Yolov8TransposedThroughCentredLetterbox) {
  const auto t = letterbox_transform(image, {640, 640}, LetterboxPlacement::centred);
  const int n = 80 * 80 + 40 * 40 + 20 * 20;
  const int sizes[] = {1, 4 + classes, n};
  cv::Mat out(3, sizes, CV_32F, cv::Scalar(0));
  auto at = [&](int c, int i) -> float& { return out.ptr<float>(0, c)[i]; };
  std::mt19937 rng(8);
  std::uniform_real_distribution<float> low(0.0f, 0.2f);
  for (int i = 0; i < n; ++i) {
    at(0, i) = 320, at(1, i) = 320, at(2, i) = 10, at(3, i) = 10;
    for (int c = 0; c < classes; ++c) at(4 + c, i) = low(rng);
  }
  for (std::size_t k = 0; k < truths.size(); ++k) {
    const int i = 77 + 2000 * static_cast<int>(k);
    const BoxPx b = to_input(truths[k].box, t);
    at(0, i) = static_cast<float>(b.x_px + b.w_px / 2), at(1, i) = static_cast<float>(b.y_px + b.h_px / 2);
    at(2, i) = static_cast<float>(b.w_px), at(3, i) = static_cast<float>(b.h_px);
    at(4 + truths[k].class_id, i) = static_cast<float>(truths[k].score);  // no objectness in v8
  }
  expect_decoded(decode_yolov8(out, t, 0.25), truths, 1e-3);
  // A YOLOv5-shaped tensor is not a v8 one.
  const int wrong[] = {1, 100, 4 + classes};
  EXPECT_THROW(decode_yolov8(cv::Mat(2, wrong + 1, CV_32F, cv::Scalar(0)), t, 0.25), base::core::InputError);
}

TEST(DetectDecode, YoloxRawGridThroughTopLeftLetterbox) {
  const auto t = letterbox_transform(image, {416, 416}, LetterboxPlacement::top_left);
  const int rows = 52 * 52 + 26 * 26 + 13 * 13;
  const int sizes[] = {1, rows, 5 + classes};
  cv::Mat out(3, sizes, CV_32F, cv::Scalar(0));
  // Each truth goes to the stride-16 cell holding its centre, as offsets and log sizes.
  const double obj[] = {0.9, 0.7, 0.5};
  for (std::size_t i = 0; i < truths.size(); ++i) {
    const BoxPx b = to_input(truths[i].box, t);
    const double cx = b.x_px + b.w_px / 2, cy = b.y_px + b.h_px / 2;
    const int stride = 16, gx = static_cast<int>(cx / stride), gy = static_cast<int>(cy / stride);
    float* row = out.ptr<float>(0, 52 * 52 + gy * 26 + gx);
    row[0] = static_cast<float>(cx / stride - gx), row[1] = static_cast<float>(cy / stride - gy);
    row[2] = static_cast<float>(std::log(b.w_px / stride)), row[3] = static_cast<float>(std::log(b.h_px / stride));
    row[4] = static_cast<float>(obj[i]);
    row[5 + truths[i].class_id] = static_cast<float>(truths[i].score / obj[i]);
  }
  expect_decoded(decode_yolox(out, t, 0.25), truths, 1e-3);
  // Rows that do not match the grid of the input size are refused, not misread.
  const auto t320 = letterbox_transform(image, {320, 320}, LetterboxPlacement::top_left);
  EXPECT_THROW(decode_yolox(out, t320, 0.25), base::core::InputError);
}

TEST(DetectDecode, DarknetNormalisedThroughStretch) {
  const auto t = stretch_transform(image, {320, 320});
  cv::Mat a(300, 5 + classes, CV_32F, cv::Scalar(0)), b(1200, 5 + classes, CV_32F, cv::Scalar(0));
  for (std::size_t i = 0; i < truths.size(); ++i) {
    cv::Mat& m = i == 1 ? a : b;
    float* row = m.ptr<float>(17 + 100 * static_cast<int>(i));
    const BoxPx& box = truths[i].box;
    // Normalised to the input, which for a stretch is normalised to the image.
    row[0] = static_cast<float>((box.x_px + box.w_px / 2) / image.width), row[1] = static_cast<float>((box.y_px + box.h_px / 2) / image.height);
    row[2] = static_cast<float>(box.w_px / image.width), row[3] = static_cast<float>(box.h_px / image.height);
    row[4] = 0.99f;
    row[5 + truths[i].class_id] = static_cast<float>(truths[i].score);  // already times objectness
  }
  expect_decoded(decode_darknet({a, b}, t, 0.25), truths, 1e-3);
}

TEST(DetectDecode, NmsPerClassAndAgnostic) {
  auto det = [](int cls, double conf, BoxPx b) {
    Detection d;
    d.class_id = cls;
    d.confidence = conf;
    d.box = b;
    return d;
  };
  // A dog and a cat on the same animal, a weaker dog duplicate, and a separate car.
  const std::vector<Detection> in = {det(15, 0.57, {113, 212, 257, 305}), det(16, 0.65, {123, 221, 242, 295}),
                                     det(16, 0.40, {118, 215, 250, 300}), det(2, 0.9, {454, 76, 231, 104})};
  const auto per_class = non_maximum_suppression(in, 0.45, false);
  ASSERT_EQ(per_class.size(), 3u);
  EXPECT_EQ(per_class[0].class_id, 2);
  EXPECT_EQ(per_class[1].class_id, 16);
  EXPECT_EQ(per_class[2].class_id, 15);
  const auto agnostic = non_maximum_suppression(in, 0.45, true);
  ASSERT_EQ(agnostic.size(), 2u);
  EXPECT_EQ(agnostic[0].class_id, 2);
  EXPECT_EQ(agnostic[1].class_id, 16);
  // At threshold 1 nothing overlaps "more than" the threshold.
  EXPECT_EQ(non_maximum_suppression(in, 1.0, true).size(), 4u);
}

TEST(DetectDecode, OnnxFormatRule) {
  auto tensor = [](int a, int b, float centre) {
    const int sizes[] = {1, a, b};
    cv::Mat m(3, sizes, CV_32F, cv::Scalar(0.1));
    for (int r = 0; r < a && b >= 2; ++r) m.ptr<float>(0, r)[0] = centre * static_cast<float>(r) / static_cast<float>(a);
    return m;
  };
  const cv::Size s640(640, 640), s416(416, 416);
  EXPECT_EQ(guess_onnx_format({tensor(84, 8400, 0)}, s640).format, ModelFormat::yolov8);
  EXPECT_EQ(guess_onnx_format({tensor(25200, 85, 640)}, s640).format, ModelFormat::yolov5);
  const auto raw = guess_onnx_format({tensor(3549, 85, 2.5f)}, s416);
  EXPECT_EQ(raw.format, ModelFormat::yolox);
  EXPECT_FALSE(raw.decoded_in_graph);
  const auto decoded = guess_onnx_format({tensor(3549, 85, 416)}, s416);
  EXPECT_EQ(decoded.format, ModelFormat::yolox);
  EXPECT_TRUE(decoded.decoded_in_graph);
  // Raw-looking values with three anchors per cell, a row count that fits nothing, or centres
  // between the raw and decoded ranges: ambiguous.
  EXPECT_EQ(guess_onnx_format({tensor(3 * 3549, 85, 2.5f)}, s416).format, ModelFormat::automatic);
  EXPECT_EQ(guess_onnx_format({tensor(1000, 85, 416)}, s416).format, ModelFormat::automatic);
  EXPECT_EQ(guess_onnx_format({tensor(3549, 85, 80)}, s416).format, ModelFormat::automatic);
  EXPECT_FALSE(guess_onnx_format({tensor(3549, 85, 80)}, s416).reason.empty());
  // The largest output decides (e.g. ultralytics exports with extra per-level outputs).
  EXPECT_EQ(guess_onnx_format({tensor(10, 85, 640), tensor(25200, 85, 640)}, s640).format, ModelFormat::yolov5);
}

TEST(DetectOptions, JsonRoundTripAndValidation) {
  DetectorOptions o;
  o.model_path = "/models/yolox_nano.onnx";
  o.format = ModelFormat::yolox;
  o.input_size_px = 320;
  o.resize = ResizeMode::stretch;
  o.confidence_threshold = 0.4;
  o.nms_iou_threshold = 0.5;
  o.class_agnostic_nms = true;
  o.classes = {"person", "car"};
  const auto j = to_json(o);
  const auto back = detector_options_from_json(j, "test");
  EXPECT_EQ(to_json(back), j);
  EXPECT_EQ(back.format, ModelFormat::yolox);
  EXPECT_EQ(back.classes, o.classes);
  // Defaults from an empty object.
  const auto d = detector_options_from_json(nlohmann::json::object(), "test");
  EXPECT_EQ(d.confidence_threshold, 0.25);
  EXPECT_EQ(d.nms_iou_threshold, 0.45);
  EXPECT_EQ(d.format, ModelFormat::automatic);
  EXPECT_EQ(model_format_from_string("yolov11", "x"), ModelFormat::yolov8);
  EXPECT_THROW(detector_options_from_json({{"confidence", 0.5}}, "cfg.json"), base::core::InputError);  // unknown key
  EXPECT_THROW(detector_options_from_json({{"format", "yolov9"}}, "cfg.json"), base::core::InputError);
  EXPECT_THROW(detector_options_from_json({{"input_size_px", 300}}, "cfg.json"), base::core::InputError);
  EXPECT_THROW(detector_options_from_json({{"confidence_threshold", 1.5}}, "cfg.json"), base::core::InputError);
  EXPECT_THROW(detector_options_from_json({{"classes", "person"}}, "cfg.json"), base::core::InputError);
  try {
    detector_options_from_json({{"nms_iou_threshold", -1}}, "cfg.json");
    FAIL();
  } catch (const base::core::InputError& e) {
    EXPECT_EQ(e.input(), "cfg.json");
  }
}

TEST(DetectOptions, BuiltInCocoNamesMatchTheSharedFile) {
  AVE_REQUIRE_SHARED_FILE(names, "models/yolox-nano/coco.names");
  std::ifstream in(names);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);)
    if (!l.empty()) lines.push_back(l);
  EXPECT_EQ(lines, coco80_class_names());
}

} // namespace
} // namespace ave::perception::detect
