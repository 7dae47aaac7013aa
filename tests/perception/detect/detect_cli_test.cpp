// `ave detect`, run as the real program (exit codes as README.md lists them).
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>

namespace {

namespace fs = std::filesystem;
using ave::test::run_process;

TEST(DetectCli, JsonInOriginalPixelsAndBadImagesDoNotStopTheRest) {
  AVE_REQUIRE_SHARED_FILE(model, "models/yolox-nano/yolox_nano.onnx");
  AVE_REQUIRE_SHARED_FILE(dog, "data/detect/dog.jpg");
  AVE_REQUIRE_SHARED_FILE(person, "data/detect/person.jpg");
  ave::test::ScratchDir dir;
  {
    std::ofstream(dir / "broken.jpg") << "not a jpeg";
  }
  const auto r = run_process({AVE_DETECT_CLI, "detect", dog.string(), (dir / "broken.jpg").string(), person.string(), "--model",
                              model.string(), "--agnostic", "--json"});
  EXPECT_EQ(r.exit_code, 3) << r.err;  // bad_input: one image could not be read
  EXPECT_NE(r.err.find("broken.jpg"), std::string::npos) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j.size(), 3u);
  EXPECT_EQ(j[0]["image"], dog.string());
  EXPECT_EQ(j[0]["width"], 768);
  EXPECT_EQ(j[0]["height"], 576);
  EXPECT_TRUE(j[1].contains("error"));
  EXPECT_TRUE(j[1]["detections"].empty());
  // person.jpg (640x424): person, dog, horse, as the yolox-nano README says.
  EXPECT_EQ(j[2]["width"], 640);
  std::vector<std::string> labels;
  for (const auto& d : j[2]["detections"]) {
    labels.push_back(d["class"]);
    ASSERT_EQ(d["box"].size(), 4u);
    EXPECT_GE(d["confidence"].get<double>(), 0.25);
  }
  EXPECT_EQ(labels, (std::vector<std::string>{"person", "dog", "horse"}));
  // The dog's box in dog.jpg pixels: the README's (133, 207, 193, 336).
  bool dog_found = false;
  for (const auto& d : j[0]["detections"])
    if (d["class"] == "dog") {
      dog_found = true;
      EXPECT_NEAR(d["box"][0].get<double>(), 133, 2);
      EXPECT_NEAR(d["box"][1].get<double>(), 207, 2);
      EXPECT_NEAR(d["box"][2].get<double>(), 193, 2);
      EXPECT_NEAR(d["box"][3].get<double>(), 336, 2);
    }
  EXPECT_TRUE(dog_found);
  // --agnostic: the README's class-aware truck on the car's pickup is gone.
  for (const auto& d : j[0]["detections"]) EXPECT_NE(d["class"], "truck");
}

TEST(DetectCli, TableClassFilterAndErrors) {
  AVE_REQUIRE_SHARED_FILE(model, "models/yolo-fastest-1.1/yolo-fastest-1.1.weights");
  AVE_REQUIRE_SHARED_FILE(kite, "data/detect/kite.jpg");
  const auto t = run_process({AVE_DETECT_CLI, "detect", kite.string(), "--model", model.string(), "--classes", "person,kite", "--conf", "0.5"});
  EXPECT_EQ(t.exit_code, 0) << t.err;
  EXPECT_NE(t.out.find("kite.jpg (1352x900)"), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("kite "), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("person "), std::string::npos) << t.out;
  // A model that does not exist: bad_input, named, nothing processed.
  const auto m = run_process({AVE_DETECT_CLI, "detect", kite.string(), "--model", "/nonexistent/model.onnx"});
  EXPECT_EQ(m.exit_code, 3);
  EXPECT_NE(m.err.find("/nonexistent/model.onnx"), std::string::npos) << m.err;
  EXPECT_TRUE(m.out.empty());
  // Usage errors.
  EXPECT_EQ(run_process({AVE_DETECT_CLI, "detect", kite.string(), "--format", "yolov9"}).exit_code, 2);
  EXPECT_EQ(run_process({AVE_DETECT_CLI, "detect", kite.string(), "--input-size", "300"}).exit_code, 2);
  EXPECT_EQ(run_process({AVE_DETECT_CLI, "detect", kite.string(), "--conf", "2"}).exit_code, 2);
  EXPECT_EQ(run_process({AVE_DETECT_CLI, "detect"}).exit_code, 2);
}

TEST(DetectCli, HogWithoutAModel) {
  AVE_REQUIRE_SHARED_FILE(person, "data/detect/person.jpg");
  const auto r = run_process({AVE_DETECT_CLI, "detect", person.string(), "--json"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("HOG"), std::string::npos) << r.err;  // the warning
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j.size(), 1u);
  ASSERT_FALSE(j[0]["detections"].empty());
  for (const auto& d : j[0]["detections"]) EXPECT_EQ(d["class"], "person");
}

} // namespace
