// `ave detect`, `ave track mot` and `ave track score` as a user runs them, on real frames.
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

namespace {

namespace fs = std::filesystem;
using ave::test::ProcessResult;
using ave::test::run_process;
using ave::test::ScratchDir;

ProcessResult ave_cli(std::vector<std::string> args) {
  args.insert(args.begin(), AVE_CLI_PATH);
  return run_process(args);
}

TEST(TrackCli, MotOnPetsFramesWritesResultsThatScoreAgainstTheGroundTruth) {
  AVE_REQUIRE_SHARED_FILE(calib, "data/tracking/pets09-s2l1/calibration/View_001.xml");
  AVE_REQUIRE_SHARED_FILE(gt, "data/tracking/pets09-s2l1/gt/gt.txt");
  AVE_REQUIRE_SHARED_FILE(model, "models/yolo-fastest-1.1-xl/yolo-fastest-1.1-xl.weights");
  AVE_REQUIRE_SHARED_FILE(first, "data/tracking/pets09-s2l1/frames/View_001/000001.jpg");
  ScratchDir dir;
  // 25 frames in MOTChallenge layout (img1/ beside the sequence's seqinfo.ini).
  fs::create_directories(dir / "seq/img1");
  for (int f = 1; f <= 25; ++f) {
    char name[16];
    std::snprintf(name, sizeof name, "%06d.jpg", f);
    fs::copy_file(first.parent_path() / name, dir / "seq/img1" / name);
  }
  std::ofstream(dir / "seq/seqinfo.ini") << "[Sequence]\nname=PETS09-S2L1\nframeRate=7\n";
  const auto r = ave_cli({"track", "mot", "--frames", (dir / "seq/img1").string(), "--calib", calib.string(), "--model",
                          model.string(), "--input-size", "416", "--out", (dir / "res.txt").string(), "--world-out",
                          (dir / "world.txt").string(), "--stats-json", (dir / "stats.json").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("25 frames"), std::string::npos) << r.err;
  std::ifstream stats_in(dir / "stats.json");
  const auto stats = nlohmann::json::parse(stats_in);
  EXPECT_EQ(stats["frames"], 25);
  EXPECT_DOUBLE_EQ(stats["options"]["fps"].get<double>(), 7.0);  // from seqinfo.ini
  EXPECT_GE(stats["tracks"].get<int>(), 3);

  const auto score = ave_cli({"track", "score", "--gt", gt.string(), "--result", (dir / "res.txt").string(), "--frames",
                              "1-25", "--json"});
  ASSERT_EQ(score.exit_code, 0) << score.err;
  const auto image = nlohmann::json::parse(score.out);
  EXPECT_GT(image["mota"].get<double>(), 0.4) << score.out;
  const auto world = ave_cli({"track", "score", "--gt", gt.string(), "--result", (dir / "world.txt").string(),
                              "--frames", "1-25", "--world", "--json"});
  ASSERT_EQ(world.exit_code, 0) << world.err;
  const auto w = nlohmann::json::parse(world.out);
  EXPECT_GT(w["mota"].get<double>(), 0.5) << world.out;
  EXPECT_LT(w["motp"].get<double>(), 0.5) << world.out;
}

TEST(TrackCli, MotNamesABadCalibrationAndAnEmptyFramesDirectory) {
  ScratchDir dir;
  fs::create_directories(dir / "frames");
  std::ofstream(dir / "calib.xml") << "<Camera><Geometry width=\"768\"/></Camera>";
  auto r = ave_cli({"track", "mot", "--frames", (dir / "frames").string(), "--calib", (dir / "calib.xml").string(),
                    "--out", (dir / "res.txt").string()});
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("calib.xml"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "res.txt"));
}

TEST(TrackCli, DetectPrintsBoxesInOriginalPixels) {
  AVE_REQUIRE_SHARED_FILE(photo, "data/detect/person.jpg");
  AVE_REQUIRE_SHARED_FILE(model, "models/yolox-nano/yolox_nano.onnx");
  const auto r = ave_cli({"detect", photo.string(), "--model", model.string(), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j.is_array());
  ASSERT_EQ(j.size(), 1u);
  bool person = false;
  for (const auto& d : j[0]["detections"]) {
    if (d["class"] != "person") continue;
    person = true;
    // README reference: person 0.88 at (188, 97, 88, 274).
    EXPECT_NEAR(d["box"][0].get<double>(), 188, 4);
    EXPECT_NEAR(d["box"][3].get<double>(), 274, 6);
    EXPECT_NEAR(d["confidence"].get<double>(), 0.88, 0.03);
  }
  EXPECT_TRUE(person) << r.out;
}

} // namespace
