// The `detection` section of aved's configuration (docs/CONFIG.md).
#include "ingest/config/config.hpp"

#include "ave/base/core/error.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace {

using ave::ingest::config::DaemonConfig;
using nlohmann::json;

DaemonConfig parse(const json& j) { return ave::ingest::config::parse_daemon_config_text(j.dump(), "aved.json", "/etc/aved"); }

std::string error_of(const json& j) {
  try {
    parse(j);
  } catch (const ave::base::core::InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(DetectionConfig, DefaultsAndModelsDetectorStillEnablesDetection) {
  const auto none = parse(json::object());
  EXPECT_FALSE(none.detection.enabled);
  EXPECT_FALSE(none.detection_model().has_value());
  EXPECT_EQ(none.detection.workers, 1u);
  EXPECT_EQ(none.detection.queue_capacity, 4u);
  EXPECT_DOUBLE_EQ(none.detection.confidence, 0.25);
  EXPECT_TRUE(none.detection.classes.empty());

  const auto legacy = parse({{"models", {{"detector", "models/yolo.weights"}}}});
  EXPECT_TRUE(legacy.detection.enabled);
  EXPECT_EQ(legacy.detection_model(), std::filesystem::path("/etc/aved/models/yolo.weights"));

  const auto off = parse({{"models", {{"detector", "yolo.weights"}}}, {"detection", {{"enabled", false}}}});
  EXPECT_FALSE(off.detection.enabled);
}

TEST(DetectionConfig, EveryKeyParsesAndRoundTrips) {
  const auto c = parse({{"detection",
                         {{"enabled", true},
                          {"model", "m/yolox_nano.onnx"},
                          {"workers", 3},
                          {"queue_capacity", 16},
                          {"classes", {"person", "car"}},
                          {"confidence", 0.4},
                          {"tracker", {{"confirm_hits", 5}, {"max_coast_s", 4.0}}}}}});
  EXPECT_TRUE(c.detection.enabled);
  EXPECT_EQ(c.detection_model(), std::filesystem::path("/etc/aved/m/yolox_nano.onnx"));
  EXPECT_EQ(c.detection.workers, 3u);
  EXPECT_EQ(c.detection.queue_capacity, 16u);
  EXPECT_EQ(c.detection.classes, (std::vector<std::string>{"person", "car"}));
  EXPECT_DOUBLE_EQ(c.detection.confidence, 0.4);
  EXPECT_EQ(c.detection.tracker.confirm_hits, 5);
  EXPECT_DOUBLE_EQ(c.detection.tracker.max_coast_s, 4.0);
  EXPECT_DOUBLE_EQ(c.detection.tracker.gate_distance_m, ave::fusion::tracking::TrackerOptions{}.gate_distance_m);  // default kept

  const std::string text = c.to_json();
  const auto printed = json::parse(text);
  EXPECT_EQ(printed["detection"]["workers"], 3);
  EXPECT_EQ(printed["detection"]["tracker"]["confirm_hits"], 5);
  const auto back = ave::ingest::config::parse_daemon_config_text(text, "printed", "/");
  EXPECT_TRUE(back == c);
  EXPECT_TRUE(back.detection == c.detection);
  auto other = back;
  other.detection.tracker.confirm_hits = 4;
  EXPECT_FALSE(other == c);
}

TEST(DetectionConfig, BadValuesNameTheirKey) {
  EXPECT_NE(error_of({{"detection", {{"workers", 0}}}}).find("detection.workers"), std::string::npos);
  EXPECT_NE(error_of({{"detection", {{"workers", 65}}}}).find("detection.workers"), std::string::npos);
  EXPECT_NE(error_of({{"detection", {{"queue_capacity", 0}}}}).find("detection.queue_capacity"), std::string::npos);
  EXPECT_NE(error_of({{"detection", {{"confidence", 1.5}}}}).find("detection.confidence"), std::string::npos);
  EXPECT_NE(error_of({{"detection", {{"classes", {"person", 3}}}}}).find("detection.classes[1]"), std::string::npos);
  EXPECT_NE(error_of({{"detection", {{"classes", {"person", "person"}}}}}).find("listed twice"), std::string::npos);
  EXPECT_NE(error_of({{"detection", {{"tracker", {{"confirm_hitz", 3}}}}}}).find("detection.tracker"), std::string::npos);
  EXPECT_NE(error_of({{"detection", {{"tracker", {{"confirm_hits", "three"}}}}}}).find("detection.tracker"), std::string::npos);
  EXPECT_NE(error_of({{"detection", {{"tracker", 3}}}}).find("detection.tracker"), std::string::npos);
  EXPECT_NE(error_of({{"detection", {{"enabeld", true}}}}).find("did you mean 'enabled'"), std::string::npos);
  EXPECT_NE(error_of({{"models", {{"detector", "a.weights"}}}, {"detection", {{"model", "b.onnx"}}}}).find("detection.model"),
            std::string::npos);
  // The same model in both places is fine.
  EXPECT_NO_THROW(parse({{"models", {{"detector", "a.weights"}}}, {"detection", {{"model", "a.weights"}}}}));
}

} // namespace
