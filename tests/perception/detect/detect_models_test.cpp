// The shared models on the darknet sample photos against the reference tables in their READMEs
// (parsed from the README, so the test checks what the model's documentation says), plus class
// filtering, class-agnostic NMS, HOG, and the errors for bad models.
#include "ave/base/core/error.hpp"
#include "ave/perception/detect/detector.hpp"

#include "test_support.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

namespace ave::perception::detect {
namespace {

namespace fs = std::filesystem;

struct RefRow {
  std::string label;
  double confidence;
  BoxPx box;
};
struct RefImage {
  std::string file;
  int width = 0, height = 0;
  std::vector<RefRow> rows;
};

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return {};
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

// The "## Reference detections" table: | image | class | conf | x | y | w | h |, the image cell
// ("dog.jpg (768x576)") only on the first row of each image.
std::vector<RefImage> read_reference_table(const fs::path& readme) {
  std::ifstream in(readme);
  std::vector<RefImage> images;
  bool in_section = false;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("## ", 0) == 0) in_section = line.rfind("## Reference detections", 0) == 0;
    if (!in_section || line.empty() || line[0] != '|') continue;
    std::vector<std::string> cells;
    std::stringstream ss(line.substr(1));
    for (std::string c; std::getline(ss, c, '|');) cells.push_back(trim(c));
    if (cells.size() < 7 || cells[1] == "class" || cells[1].rfind("---", 0) == 0) continue;
    // "dog.jpg (768x576)" (parsed by hand: GCC 12 warns falsely inside <regex> under ASan -O2).
    const auto open = cells[0].find(" (");
    const auto by = cells[0].find('x', open == std::string::npos ? 0 : open);
    if (open != std::string::npos && by != std::string::npos && cells[0].back() == ')')
      images.push_back({cells[0].substr(0, open), std::stoi(cells[0].substr(open + 2, by - open - 2)),
                        std::stoi(cells[0].substr(by + 1)), {}});
    if (images.empty()) throw std::runtime_error("reference table row before any image: " + line);
    images.back().rows.push_back({cells[1], std::stod(cells[2]), {std::stod(cells[3]), std::stod(cells[4]), std::stod(cells[5]), std::stod(cells[6])}});
  }
  return images;
}

struct ModelCase {
  const char* readme;
  const char* model;
  int input_size_px;
};

class ReferenceTables : public ::testing::TestWithParam<ModelCase> {};

// Every reference row is found (same class, |conf - ref| <= 0.03, IoU >= 0.9, one detection per
// row) and nothing else is detected.
TEST_P(ReferenceTables, EachSamplePhotoMatchesTheReadme) {
  const ModelCase c = GetParam();
  AVE_REQUIRE_SHARED_FILE(readme, c.readme);
  AVE_REQUIRE_SHARED_FILE(model, c.model);
  const auto tables = read_reference_table(readme);
  ASSERT_EQ(tables.size(), 5u) << "five sample photos in " << readme;

  DetectorOptions o;
  o.model_path = model;
  Detector det(o);  // defaults are what the READMEs used: conf 0.25, NMS 0.45 per class
  EXPECT_EQ(det.input_size(), cv::Size(c.input_size_px, c.input_size_px)) << det.description();
  std::cout << det.description() << "\n";

  double max_dconf = 0, min_iou = 1;
  std::size_t rows = 0;
  for (const auto& ref : tables) {
    AVE_REQUIRE_SHARED_FILE(image_path, "data/detect/" + ref.file);
    const cv::Mat img = cv::imread(image_path.string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(img.empty()) << image_path;
    ASSERT_EQ(img.cols, ref.width) << ref.file;
    ASSERT_EQ(img.rows, ref.height) << ref.file;
    const auto got = det.detect(img);
    std::vector<bool> used(got.size(), false);
    for (const auto& r : ref.rows) {
      int best = -1;
      double best_iou = 0;
      for (std::size_t i = 0; i < got.size(); ++i) {
        if (used[i] || got[i].label != r.label) continue;
        const double iou = intersection_over_union(got[i].box, r.box);
        if (iou > best_iou && std::abs(got[i].confidence - r.confidence) <= 0.03 + 1e-9) {
          best_iou = iou;
          best = static_cast<int>(i);
        }
      }
      ASSERT_GE(best, 0) << ref.file << ": no " << r.label << " " << r.confidence << " near the reference box";
      const auto& g = got[static_cast<std::size_t>(best)];
      used[static_cast<std::size_t>(best)] = true;
      EXPECT_GE(best_iou, 0.9) << ref.file << " " << r.label << " " << r.confidence;
      max_dconf = std::max(max_dconf, std::abs(g.confidence - r.confidence));
      min_iou = std::min(min_iou, best_iou);
      ++rows;
    }
    for (std::size_t i = 0; i < got.size(); ++i)
      EXPECT_TRUE(used[i]) << ref.file << ": unexpected " << got[i].label << " " << got[i].confidence << " at "
                           << got[i].box.x_px << "," << got[i].box.y_px << " " << got[i].box.w_px << "x" << got[i].box.h_px;
  }
  std::cout << fmt::format("{}: {} reference rows, max |dconf| {:.4f}, min IoU {:.4f}\n", c.model, rows, max_dconf, min_iou);
  ::testing::Test::RecordProperty("max_abs_dconf", fmt::format("{:.4f}", max_dconf));
  ::testing::Test::RecordProperty("min_iou", fmt::format("{:.4f}", min_iou));
}

INSTANTIATE_TEST_SUITE_P(SharedModels, ReferenceTables,
                         ::testing::Values(ModelCase{"models/yolo-fastest-1.1/README.md", "models/yolo-fastest-1.1/yolo-fastest-1.1.weights", 320},
                                           ModelCase{"models/yolo-fastest-1.1-xl/README.md", "models/yolo-fastest-1.1-xl/yolo-fastest-1.1-xl.weights", 320},
                                           ModelCase{"models/yolox-nano/README.md", "models/yolox-nano/yolox_nano.onnx", 416}),
                         [](const ::testing::TestParamInfo<ModelCase>& param_info) {
                           std::string n = fs::path(param_info.param.model).stem().string();
                           for (auto& ch : n)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return n;
                         });

TEST(Detector, DescribesAndResolvesItsSettings) {
  AVE_REQUIRE_SHARED_FILE(onnx, "models/yolox-nano/yolox_nano.onnx");
  AVE_REQUIRE_SHARED_FILE(weights, "models/yolo-fastest-1.1/yolo-fastest-1.1.weights");
  DetectorOptions o;
  o.model_path = onnx;
  const Detector x(o);
  EXPECT_EQ(x.options().format, ModelFormat::yolox);  // told apart from its output
  EXPECT_EQ(x.options().input_size_px, 416);
  EXPECT_EQ(x.options().resize, ResizeMode::letterbox);
  EXPECT_EQ(x.options().names_path, onnx.parent_path() / "coco.names");
  EXPECT_EQ(x.class_names().size(), 80u);
  EXPECT_NE(x.description().find("yolox_nano.onnx: yolox 416x416 letterbox"), std::string::npos) << x.description();
  o.model_path = weights;
  const Detector d(o);
  EXPECT_EQ(d.options().format, ModelFormat::darknet);
  EXPECT_EQ(d.options().config_path, fs::path(weights).replace_extension(".cfg"));
  EXPECT_NE(d.description().find("yolo-fastest-1.1.weights: darknet 320x320 stretch"), std::string::npos) << d.description();
  // An explicit size overrides the cfg's.
  o.input_size_px = 416;
  EXPECT_EQ(Detector(o).input_size(), cv::Size(416, 416));
}

// Overriding the resize mode keeps boxes in original pixels: each model still finds dog.jpg's
// dog where its README says, through the other transform (confidences move, boxes stay).
TEST(Detector, ResizeOverrideStillMapsBoxesBack) {
  AVE_REQUIRE_SHARED_FILE(onnx, "models/yolox-nano/yolox_nano.onnx");
  AVE_REQUIRE_SHARED_FILE(weights, "models/yolo-fastest-1.1-xl/yolo-fastest-1.1-xl.weights");
  AVE_REQUIRE_SHARED_FILE(photo, "data/detect/dog.jpg");
  const cv::Mat img = cv::imread(photo.string());
  const std::pair<fs::path, BoxPx> cases[] = {{onnx, {133, 207, 193, 336}}, {weights, {114, 188, 272, 347}}};
  for (const auto& [model, dog] : cases) {
    for (auto mode : {ResizeMode::stretch, ResizeMode::letterbox}) {
      DetectorOptions o;
      o.model_path = model;
      o.resize = mode;
      Detector d(o);
      EXPECT_EQ(d.options().resize, mode);
      double best = 0;
      for (const auto& det : d.detect(img))
        if (det.label == "dog") best = std::max(best, intersection_over_union(det.box, dog));
      EXPECT_GE(best, 0.75) << d.description();
    }
  }
}

// The README's 416 results for yolo-fastest-1.1 on person.jpg: person 0.98, dog 0.75, sheep 0.68.
TEST(Detector, InputSizeOverrideMatchesTheReadmeAt416) {
  AVE_REQUIRE_SHARED_FILE(weights, "models/yolo-fastest-1.1/yolo-fastest-1.1.weights");
  AVE_REQUIRE_SHARED_FILE(photo, "data/detect/person.jpg");
  DetectorOptions o;
  o.model_path = weights;
  o.input_size_px = 416;
  Detector d(o);
  const auto got = d.detect(cv::imread(photo.string()));
  ASSERT_EQ(got.size(), 3u);
  const std::pair<const char*, double> want[] = {{"person", 0.98}, {"dog", 0.75}, {"sheep", 0.68}};
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(got[i].label, want[i].first);
    EXPECT_NEAR(got[i].confidence, want[i].second, 0.03);
  }
}

TEST(Detector, ClassFilterKeepsOnlyTheListedClasses) {
  AVE_REQUIRE_SHARED_FILE(onnx, "models/yolox-nano/yolox_nano.onnx");
  AVE_REQUIRE_SHARED_FILE(photo, "data/detect/kite.jpg");
  const cv::Mat img = cv::imread(photo.string());
  DetectorOptions o;
  o.model_path = onnx;
  Detector all(o);
  const auto everything = all.detect(img);
  o.classes = {"person"};
  Detector people(o);
  const auto only = people.detect(img);
  const auto n_person = std::count_if(everything.begin(), everything.end(), [](const Detection& d) { return d.label == "person"; });
  EXPECT_GT(n_person, 0);
  EXPECT_LT(static_cast<std::size_t>(n_person), everything.size());  // kites too
  ASSERT_EQ(only.size(), static_cast<std::size_t>(n_person));
  for (const auto& d : only) EXPECT_EQ(d.label, "person");
  o.classes = {"persn"};
  EXPECT_THROW(Detector{o}, base::core::InputError);
}

// yolo-fastest-1.1 on dog.jpg calls the dog both dog 0.65 and cat 0.57 (README); across classes
// only the dog survives, and nothing else changes.
TEST(Detector, ClassAgnosticNmsRemovesTheDogCatDuplicate) {
  AVE_REQUIRE_SHARED_FILE(weights, "models/yolo-fastest-1.1/yolo-fastest-1.1.weights");
  AVE_REQUIRE_SHARED_FILE(photo, "data/detect/dog.jpg");
  const cv::Mat img = cv::imread(photo.string());
  DetectorOptions o;
  o.model_path = weights;
  Detector per_class(o);
  o.class_agnostic_nms = true;
  Detector agnostic(o);
  const auto a = per_class.detect(img), b = agnostic.detect(img);
  auto count = [](const std::vector<Detection>& v, const char* l) {
    return std::count_if(v.begin(), v.end(), [&](const Detection& d) { return d.label == l; });
  };
  EXPECT_EQ(count(a, "cat"), 1);
  EXPECT_EQ(count(a, "dog"), 1);
  EXPECT_EQ(count(b, "cat"), 0);
  EXPECT_EQ(count(b, "dog"), 1);
  EXPECT_LT(b.size(), a.size());
  // What survives across classes overlaps nothing better than the threshold.
  for (std::size_t i = 0; i < b.size(); ++i)
    for (std::size_t j = i + 1; j < b.size(); ++j) EXPECT_LE(intersection_over_union(b[i].box, b[j].box), 0.45);
}

TEST(Detector, StagesComposeToDetect) {
  AVE_REQUIRE_SHARED_FILE(onnx, "models/yolox-nano/yolox_nano.onnx");
  AVE_REQUIRE_SHARED_FILE(photo, "data/detect/dog.jpg");
  const cv::Mat img = cv::imread(photo.string());
  DetectorOptions o;
  o.model_path = onnx;
  Detector d(o);
  const auto whole = d.detect(img);
  const auto& t = d.last_stage_times();
  EXPECT_GT(t.preprocess_ns, 0);
  EXPECT_GT(t.forward_ns, t.decode_ns);  // the network dominates
  const auto p = d.preprocess(img);
  EXPECT_EQ(p.blob.size[2], 416);
  EXPECT_EQ(p.blob.size[3], 416);
  const auto staged = d.decode(d.forward(p.blob), p.transform);
  ASSERT_EQ(staged.size(), whole.size());
  for (std::size_t i = 0; i < whole.size(); ++i) EXPECT_DOUBLE_EQ(staged[i].confidence, whole[i].confidence);
  // Grey and BGRA inputs are converted, other types refused.
  cv::Mat grey, bgra;
  cv::cvtColor(img, grey, cv::COLOR_BGR2GRAY);
  cv::cvtColor(img, bgra, cv::COLOR_BGR2BGRA);
  EXPECT_FALSE(d.detect(grey).empty());
  EXPECT_EQ(d.detect(bgra).size(), whole.size());
  EXPECT_THROW(d.detect(cv::Mat()), base::core::InputError);
  EXPECT_THROW(d.detect(cv::Mat(10, 10, CV_32FC3)), base::core::InputError);
}

TEST(Detector, HogFindsThePersonWhenNoModelIsConfigured) {
  AVE_REQUIRE_SHARED_FILE(photo, "data/detect/person.jpg");
  AVE_REQUIRE_SHARED_FILE(readme, "models/yolox-nano/README.md");
  Detector hog{DetectorOptions{}};
  EXPECT_TRUE(hog.uses_hog());
  EXPECT_NE(hog.description().find("HOG"), std::string::npos);
  const auto got = hog.detect(cv::imread(photo.string()));
  // The person as YOLOX-Nano's reference table has them.
  BoxPx person;
  for (const auto& img : read_reference_table(readme))
    if (img.file == "person.jpg")
      for (const auto& r : img.rows)
        if (r.label == "person") person = r.box;
  ASSERT_GT(person.w_px, 0);
  double best = 0;
  for (const auto& d : got) {
    EXPECT_EQ(d.label, "person");
    EXPECT_EQ(d.class_id, 0);
    EXPECT_GE(d.confidence, 0.25);
    EXPECT_LE(d.confidence, 1.0);
    best = std::max(best, intersection_over_union(d.box, person));
  }
  std::cout << fmt::format("HOG on person.jpg: {} detections, best IoU with the reference person {:.3f}\n", got.size(), best);
  EXPECT_GE(best, 0.5);
  // HOG knows only people.
  DetectorOptions cars;
  cars.classes = {"car"};
  EXPECT_THROW(Detector{cars}, base::core::InputError);
  EXPECT_DOUBLE_EQ(hog_confidence(0), 0.0);
  EXPECT_DOUBLE_EQ(hog_confidence(-1), 0.0);
  EXPECT_NEAR(hog_confidence(1), 1 - std::exp(-1.0), 1e-12);
}

// The error names the file at fault.
void expect_input_error(const DetectorOptions& o, const fs::path& named, const std::string& says) {
  try {
    Detector d(o);
    ADD_FAILURE() << "no error for " << named;
  } catch (const base::core::InputError& e) {
    EXPECT_EQ(e.input(), named.string()) << e.what();
    EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
  }
}

void copy_prefix(const fs::path& from, const fs::path& to, double fraction) {
  std::ifstream in(from, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  std::ofstream out(to, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(static_cast<double>(bytes.size()) * fraction));
}

TEST(Detector, BadModelsAreInputErrorsNamingTheFile) {
  AVE_REQUIRE_SHARED_FILE(weights, "models/yolo-fastest-1.1/yolo-fastest-1.1.weights");
  AVE_REQUIRE_SHARED_FILE(onnx, "models/yolox-nano/yolox_nano.onnx");
  const fs::path cfg = fs::path(weights).replace_extension(".cfg");
  ave::test::ScratchDir dir;
  DetectorOptions o;

  o.model_path = dir / "missing.onnx";
  expect_input_error(o, o.model_path, "does not exist");
  o.model_path = dir.path();
  expect_input_error(o, o.model_path, "not a regular file");
  {
    std::ofstream(dir / "model.txt") << "hello";
  }
  o.model_path = dir / "model.txt";
  expect_input_error(o, o.model_path, "unsupported model file type");

  // Truncated darknet weights: OpenCV would load them; the cfg says how long they must be.
  fs::copy_file(cfg, dir / "half.cfg");
  copy_prefix(weights, dir / "half.weights", 0.5);
  o.model_path = dir / "half.weights";
  expect_input_error(o, o.model_path, "truncated");
  // A header-only stub.
  copy_prefix(weights, dir / "half.weights", 8.0 / static_cast<double>(fs::file_size(weights)));
  expect_input_error(o, o.model_path, "shorter than their header");

  // Weights without their cfg.
  fs::copy_file(weights, dir / "alone.weights");
  o.model_path = dir / "alone.weights";
  expect_input_error(o, dir / "alone.cfg", "does not exist");
  // A cfg that is not one.
  {
    std::ofstream(dir / "alone.cfg") << "width=320\n";
  }
  expect_input_error(o, dir / "alone.cfg", "key=value inside a [section]");

  // Truncated and garbage ONNX.
  copy_prefix(onnx, dir / "half.onnx", 0.5);
  o.model_path = dir / "half.onnx";
  expect_input_error(o, o.model_path, "OpenCV cannot load");
  {
    std::ofstream(dir / "garbage.onnx") << "this is not a protobuf";
  }
  o.model_path = dir / "garbage.onnx";
  expect_input_error(o, o.model_path, "OpenCV cannot load");

  // The wrong format for the file.
  o.model_path = onnx;
  o.format = ModelFormat::darknet;
  expect_input_error(o, onnx, "format darknet needs");
  o.format = ModelFormat::yolov8;
  expect_input_error(o, onnx, "does not look like yolov8");
  o.model_path = weights;
  o.format = ModelFormat::yolox;
  expect_input_error(o, weights, "needs an ONNX model");

  // Names that do not fit the model.
  {
    std::ofstream(dir / "three.names") << "a\nb\nc\n";
  }
  o.format = ModelFormat::automatic;
  o.names_path = dir / "three.names";
  expect_input_error(o, o.names_path, "has 3 class names");
  o.names_path = dir / "none.names";
  expect_input_error(o, o.names_path, "does not exist");
}

} // namespace
} // namespace ave::perception::detect
