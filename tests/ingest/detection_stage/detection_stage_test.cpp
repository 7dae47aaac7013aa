// The detection stage on real frames: PETS 2009 S2.L1 View_001 with its Tsai calibration taken
// as a pinhole pose, people placed on the ground plane z = 0, tracked, stored.
#include "ingest/detection_stage/detection_stage.hpp"

#include "ave/base/core/error.hpp"
#include "ingest/store/store.hpp"
#include "ave/world/camera/tsai_camera.hpp"

#include "test_support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

namespace {

using ave::ingest::detection_stage::DetectionStage;
using ave::ingest::detection_stage::DetectionStageOptions;
using ave::ingest::detection_stage::QueueMode;
namespace fs = std::filesystem;

constexpr std::int64_t kFramePeriodNs = 142'857'143;           // 7 fps
constexpr std::int64_t kAnchorUtcNs = 1'238'000'000'000'000'000;  // 2009-03-25, about when PETS was filmed

const char* kFrames = "data/tracking/pets09-s2l1/frames/View_001";
const char* kCalibration = "data/tracking/pets09-s2l1/calibration/View_001.xml";
const char* kGroundTruth = "data/tracking/pets09-s2l1/gt/gt.txt";
const char* kModel = "models/yolo-fastest-1.1/yolo-fastest-1.1.weights";

std::string frame_name(int k) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%06d.jpg", k);
  return buf;
}

std::vector<std::uint8_t> read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A store with a world, a session, the PETS camera as a device and frames 1..n; the events the
// pipeline would publish for them.
struct Scene {
  ave::test::ScratchDir dir;
  fs::path db;
  std::int64_t world_id = 0, session_id = 0, device_id = 0;
  std::vector<ave::ingest::pipeline::PosedFrameEvent> events;
  std::map<std::int64_t, int> frame_of_utc;  // utc_ns -> PETS frame number
};

std::unique_ptr<Scene> make_scene(const fs::path& frames, const fs::path& calibration, int n) {
  auto scene = std::make_unique<Scene>();
  scene->db = scene->dir / "ave.sqlite";
  auto store = ave::ingest::store::Store::open(scene->db);
  const auto cam = ave::world::camera::TsaiCamera::from_xml_file(calibration);
  const auto pose = cam.pose_W_C();
  ave::ingest::store::Transaction tx(store);
  ave::ingest::store::WorldRecord w;
  w.name = "pets2009";
  w.anchor_lat_deg = 51.4381;  // University of Reading
  w.anchor_lon_deg = -0.9429;
  w.utm_zone = 30;
  w.northern = true;
  scene->world_id = store.add_world(w);
  ave::ingest::store::SessionRecord s;
  s.kind = ave::ingest::store::SessionKind::replay;
  s.label = "detection stage test";
  s.started_utc_ns = kAnchorUtcNs;
  scene->session_id = store.add_session(s);
  ave::ingest::store::DeviceRecord d;
  d.kind = ave::ingest::store::DeviceKind::camera;
  d.make = "PETS2009";
  d.model = "View_001";
  d.serial = "View_001";
  scene->device_id = store.upsert_device(d);
  for (int k = 1; k <= n; ++k) {
    const auto bytes = read_bytes(frames / frame_name(k));
    EXPECT_FALSE(bytes.empty()) << frame_name(k);
    const auto img = store.put_image(bytes, "jpg");
    ave::ingest::store::FrameRecord f;
    f.session_id = scene->session_id;
    f.device_id = scene->device_id;
    f.source = ave::ingest::store::FrameSource::replay;
    f.host_ns = (k - 1) * kFramePeriodNs;
    f.utc_ns = kAnchorUtcNs + *f.host_ns;
    f.image_sha256 = img.sha256;
    f.image_ext = img.ext;
    f.image_bytes = img.bytes;
    f.width_px = cam.width_px();
    f.height_px = cam.height_px();
    f.intrinsics = ave::ingest::store::FrameIntrinsics{cam.fx_px(), cam.fy_px(), cam.parameters().cx_px, cam.parameters().cy_px, "calibration"};
    const auto ins = store.add_frame(f);
    ave::ingest::pipeline::PosedFrameEvent e;
    e.frame_id = ins.frame_id;
    e.session_id = scene->session_id;
    e.world_id = scene->world_id;
    e.device = "View_001";
    e.host_ns = *f.host_ns;
    e.utc_ns = *f.utc_ns;
    e.image_path = store.image_path(img.sha256, img.ext);
    e.image_sha256 = img.sha256;
    e.encoding = "jpeg";
    e.width_px = cam.width_px();
    e.height_px = cam.height_px();
    e.fx_px = cam.fx_px();
    e.fy_px = cam.fy_px();
    e.cx_px = cam.parameters().cx_px;
    e.cy_px = cam.parameters().cy_px;
    e.p_W_m = {pose.p_W_m.x(), pose.p_W_m.y(), pose.p_W_m.z()};
    e.q_W_C = {pose.q_W_C.w(), pose.q_W_C.x(), pose.q_W_C.y(), pose.q_W_C.z()};
    e.covariance = {};
    for (int i = 0; i < 3; ++i) e.covariance[static_cast<std::size_t>(i * 7)] = 1e-6;       // (0.06 deg)^2
    for (int i = 3; i < 6; ++i) e.covariance[static_cast<std::size_t>(i * 7)] = 1e-4;       // (1 cm)^2
    scene->frame_of_utc[e.utc_ns] = k;
    scene->events.push_back(std::move(e));
  }
  tx.commit();
  return scene;
}

DetectionStageOptions stage_options(const Scene& scene, const fs::path& model, QueueMode mode, std::size_t workers,
                                    std::size_t queue) {
  DetectionStageOptions o;
  o.detector.model_path = model;
  o.detector.classes = {"person"};
  o.detector.confidence_threshold = 0.3;
  o.workers = workers;
  o.queue_capacity = queue;
  o.mode = mode;
  o.database = scene.db;
  return o;
}

// Every row the stage wrote, as text, for comparing runs.
std::string dump_rows(const Scene& scene) {
  auto store = ave::ingest::store::Store::open(scene.db, {ave::ingest::store::OpenMode::read_only});
  std::ostringstream out;
  for (const auto& e : scene.events)
    for (const auto& d : store.detections_of_frame(e.frame_id))
      out << "D " << d.id << ' ' << d.frame_id << ' ' << d.detector << ' ' << d.label << ' ' << d.score << ' ' << d.x_min_px
          << ' ' << d.y_min_px << ' ' << d.x_max_px << ' ' << d.y_max_px << ' ' << d.meta.dump() << '\n';
  for (const auto& t : store.tracks_of_session(scene.session_id)) {
    out << "T " << t.id << ' ' << t.label << ' ' << t.meta.dump() << '\n';
    for (const auto& p : store.track_points(t.id))
      out << "P " << p.id << ' ' << p.world_id << ' ' << p.detection_id.value_or(-1) << ' ' << p.utc_ns.value_or(-1) << ' '
          << p.host_ns.value_or(-1) << ' ' << p.p_W_m[0] << ' ' << p.p_W_m[1] << ' ' << p.p_W_m[2] << ' '
          << p.device_id.value_or(-1) << ' ' << p.meta.dump() << '\n';
  }
  return out.str();
}

// Ground-truth world positions (m) per PETS frame.
std::map<int, std::vector<std::pair<double, double>>> read_ground_truth(const fs::path& gt) {
  std::map<int, std::vector<std::pair<double, double>>> out;
  std::ifstream in(gt);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) v.push_back(std::stod(cell));
    if (v.size() >= 9) out[static_cast<int>(v[0])].emplace_back(v[7], v[8]);
  }
  return out;
}

TEST(DetectionStage, BlockingModeDetectsEveryFramePlacesAndTracksPeople) {
  AVE_REQUIRE_SHARED_FILE(first_frame, std::string(kFrames) + "/000001.jpg");
  AVE_REQUIRE_SHARED_FILE(calibration, kCalibration);
  AVE_REQUIRE_SHARED_FILE(model, kModel);
  AVE_REQUIRE_SHARED_FILE(gt_file, kGroundTruth);
  constexpr int n = 30;
  auto scene = make_scene(first_frame.parent_path(), calibration, n);
  ave::ingest::detection_stage::DetectionCounters c;
  std::string description;
  {
    DetectionStage stage(stage_options(*scene, model, QueueMode::blocking, 2, 2),
                         ave::ingest::detection_stage::make_world_raycaster(std::nullopt));
    for (const auto& e : scene->events) stage.on_posed_frame(e);
    stage.stop();
    c = stage.counters();
    description = stage.detector_description();
  }
  std::cout << ave::ingest::detection_stage::summary(c) << "\n";
  EXPECT_EQ(c.frames_received, static_cast<std::uint64_t>(n));
  EXPECT_EQ(c.frames_detected, static_cast<std::uint64_t>(n));
  EXPECT_EQ(c.frames_skipped, 0u);
  EXPECT_EQ(c.frame_errors, 0u);
  EXPECT_EQ(c.write_errors, 0u);
  EXPECT_GE(c.detections, static_cast<std::uint64_t>(3 * n));  // the scene has 4..8 people in view
  EXPECT_EQ(c.placed + c.not_placed(), c.detections);
  EXPECT_GT(c.placed, c.detections * 8 / 10);
  EXPECT_LT(c.untracked_range_inconsistent, c.placed / 2);

  auto store = ave::ingest::store::Store::open(scene->db, {ave::ingest::store::OpenMode::read_only});
  std::uint64_t rows = 0;
  for (const auto& e : scene->events) {
    for (const auto& d : store.detections_of_frame(e.frame_id)) {
      ++rows;
      EXPECT_EQ(d.label, "person");
      EXPECT_EQ(d.detector, description);
      EXPECT_GE(d.score, 0.3);
      EXPECT_LT(d.x_min_px, d.x_max_px);
      EXPECT_LT(d.y_min_px, d.y_max_px);
      ASSERT_TRUE(d.meta.contains("placement")) << d.meta.dump();
      if (d.meta["placement"] == "placed") {
        ASSERT_TRUE(d.meta.contains("p_W_m"));
        EXPECT_NEAR(d.meta["p_W_m"][2].get<double>(), 0.0, 1e-6);  // on the ground plane
        EXPECT_EQ(d.meta["surface"], "ground_plane");
      }
    }
  }
  EXPECT_EQ(rows, c.detections);

  const auto tracks = store.tracks_of_session(scene->session_id);
  EXPECT_EQ(tracks.size(), c.tracks_confirmed);
  std::size_t people = 0, points = 0, near_truth = 0;
  const auto truth = read_ground_truth(gt_file);
  for (const auto& t : tracks) {
    if (t.label == "person") ++people;
    EXPECT_TRUE(t.meta.contains("tracker_id"));
    const auto pts = store.track_points(t.id);
    EXPECT_GE(pts.size(), 3u);  // confirmed after 3 sightings, all of them written
    for (const auto& p : pts) {
      ++points;
      EXPECT_EQ(p.world_id, scene->world_id);
      EXPECT_EQ(p.device_id, scene->device_id);
      ASSERT_TRUE(p.detection_id.has_value());
      ASSERT_TRUE(p.utc_ns.has_value());
      EXPECT_GE(p.p_W_m[0], -25.0);
      EXPECT_LE(p.p_W_m[0], 15.0);
      EXPECT_GE(p.p_W_m[1], -20.0);
      EXPECT_LE(p.p_W_m[1], 12.0);
      EXPECT_EQ(p.meta["cov_W_m2"].size(), 9u);
      EXPECT_EQ(p.meta["v_W_mps"].size(), 3u);
      EXPECT_EQ(p.meta["placement"], "ground_plane");
      // The point's detection is a row of the frame at the point's time.
      const auto det = store.detection(*p.detection_id);
      ASSERT_TRUE(det.has_value());
      const int frame = scene->frame_of_utc.at(*p.utc_ns);
      EXPECT_EQ(det->frame_id, scene->events[static_cast<std::size_t>(frame - 1)].frame_id);
      // Someone annotated stands within 1.5 m of most filtered points (pinhole approximation of
      // the Tsai model and the foot point's noise make up the rest).
      double best = 1e9;
      for (const auto& [x, y] : truth.at(frame)) best = std::min(best, std::hypot(x - p.p_W_m[0], y - p.p_W_m[1]));
      if (best < 1.5) ++near_truth;
    }
  }
  EXPECT_EQ(points, c.track_points);
  EXPECT_GE(people, 3u);
  EXPECT_GE(static_cast<double>(near_truth), 0.8 * static_cast<double>(points)) << near_truth << " of " << points;
  std::cout << people << " person tracks, " << points << " points, " << near_truth << " within 1.5 m of the ground truth\n";
}

TEST(DetectionStage, BlockingModeIsDeterministicWhateverTheWorkers) {
  AVE_REQUIRE_SHARED_FILE(first_frame, std::string(kFrames) + "/000001.jpg");
  AVE_REQUIRE_SHARED_FILE(calibration, kCalibration);
  AVE_REQUIRE_SHARED_FILE(model, kModel);
  constexpr int n = 20;
  std::vector<std::string> dumps;
  for (const std::size_t workers : {1u, 3u}) {
    auto scene = make_scene(first_frame.parent_path(), calibration, n);
    {
      DetectionStage stage(stage_options(*scene, model, QueueMode::blocking, workers, 1),
                           ave::ingest::detection_stage::make_world_raycaster(std::nullopt));
      for (const auto& e : scene->events) stage.on_posed_frame(e);
    }  // the destructor drains
    dumps.push_back(dump_rows(*scene));
  }
  EXPECT_NE(dumps[0].find("\nT "), std::string::npos) << "no track written";
  EXPECT_EQ(dumps[0], dumps[1]);
}

TEST(DetectionStage, LiveModeNeverStallsAndCountsSkippedFrames) {
  AVE_REQUIRE_SHARED_FILE(first_frame, std::string(kFrames) + "/000001.jpg");
  AVE_REQUIRE_SHARED_FILE(calibration, kCalibration);
  AVE_REQUIRE_SHARED_FILE(model, kModel);
  constexpr int n = 40;
  auto scene = make_scene(first_frame.parent_path(), calibration, n);
  DetectionStage stage(stage_options(*scene, model, QueueMode::live, 1, 1), ave::ingest::detection_stage::make_world_raycaster(std::nullopt));
  using clock = std::chrono::steady_clock;
  clock::duration longest{0};
  const auto t0 = clock::now();
  for (const auto& e : scene->events) {
    const auto a = clock::now();
    stage.on_posed_frame(e);
    longest = std::max(longest, clock::now() - a);
  }
  const auto total = clock::now() - t0;
  // Every frame is either dropped (counted at once) or detected: wait for the workers to finish
  // what was not dropped, so stop() discards nothing and the newest frame must have been detected.
  for (int i = 0; i < 1000; ++i) {
    const auto now = stage.counters();
    if (now.frames_detected + now.frames_skipped + now.frame_errors == static_cast<std::uint64_t>(n)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  stage.stop();
  const auto c = stage.counters();
  std::cout << ave::ingest::detection_stage::summary(c) << "; 40 calls took "
            << std::chrono::duration<double, std::milli>(total).count() << " ms, the longest "
            << std::chrono::duration<double, std::milli>(longest).count() << " ms\n";
  // Loose bounds: a detection takes tens of milliseconds; a call that waited for one would show.
  EXPECT_LT(total, std::chrono::milliseconds(200));
  EXPECT_LT(longest, std::chrono::milliseconds(50));
  EXPECT_EQ(c.frames_received, static_cast<std::uint64_t>(n));
  EXPECT_GT(c.frames_skipped, 0u);
  EXPECT_GT(c.frames_detected, 0u);
  EXPECT_EQ(c.frames_received, c.frames_detected + c.frames_skipped + c.frame_errors);
  EXPECT_EQ(c.frame_errors, 0u);
  // What was detected was stored.
  auto store = ave::ingest::store::Store::open(scene->db, {ave::ingest::store::OpenMode::read_only});
  std::uint64_t rows = 0, frames_with_rows = 0;
  for (const auto& e : scene->events) {
    const auto d = store.detections_of_frame(e.frame_id).size();
    rows += d;
    frames_with_rows += d > 0 ? 1 : 0;
  }
  EXPECT_EQ(rows, c.detections);
  EXPECT_LE(frames_with_rows, c.frames_detected);
  // Live freshness: the oldest waiting frame is dropped, never the newest.
  EXPECT_FALSE(store.detections_of_frame(scene->events.back().frame_id).empty());
}

TEST(DetectionStage, UnreadableImageAndRefusedWriteAreCountedAndTheStageGoesOn) {
  AVE_REQUIRE_SHARED_FILE(first_frame, std::string(kFrames) + "/000001.jpg");
  AVE_REQUIRE_SHARED_FILE(calibration, kCalibration);
  AVE_REQUIRE_SHARED_FILE(model, kModel);
  auto scene = make_scene(first_frame.parent_path(), calibration, 4);
  auto events = scene->events;
  // Frame 2: its image file is not an image.
  const fs::path garbage = scene->dir / "not-an-image.jpg";
  std::ofstream(garbage) << "this is not a JPEG";
  events[1].image_path = garbage;
  // Frame 3: no such frame row, so the store refuses its detections (foreign key).
  events[2].frame_id = 999'999;
  DetectionStage stage(stage_options(*scene, model, QueueMode::blocking, 2, 2), ave::ingest::detection_stage::make_world_raycaster(std::nullopt));
  for (const auto& e : events) stage.on_posed_frame(e);
  stage.stop();
  const auto c = stage.counters();
  std::cout << ave::ingest::detection_stage::summary(c) << "\n";
  EXPECT_EQ(c.frames_received, 4u);
  EXPECT_EQ(c.frame_errors, 1u);
  EXPECT_EQ(c.frames_detected, 3u);
  EXPECT_EQ(c.write_errors, 1u);
  auto store = ave::ingest::store::Store::open(scene->db, {ave::ingest::store::OpenMode::read_only});
  EXPECT_GT(store.detections_of_frame(scene->events[0].frame_id).size(), 0u);
  EXPECT_EQ(store.detections_of_frame(scene->events[1].frame_id).size(), 0u);
  EXPECT_GT(store.detections_of_frame(scene->events[3].frame_id).size(), 0u);  // after the failed write
  EXPECT_TRUE(store.info().ok());
}

TEST(DetectionStage, HogPeopleDetectorWhenNoModelIsConfigured) {
  AVE_REQUIRE_SHARED_FILE(first_frame, std::string(kFrames) + "/000001.jpg");
  AVE_REQUIRE_SHARED_FILE(calibration, kCalibration);
  auto scene = make_scene(first_frame.parent_path(), calibration, 2);
  auto o = stage_options(*scene, "", QueueMode::blocking, 1, 1);
  o.detector.confidence_threshold = 0.25;
  DetectionStage stage(o, ave::ingest::detection_stage::make_world_raycaster(std::nullopt));
  for (const auto& e : scene->events) stage.on_posed_frame(e);
  stage.stop();
  const auto c = stage.counters();
  std::cout << stage.detector_description() << ": " << ave::ingest::detection_stage::summary(c) << "\n";
  EXPECT_EQ(c.frames_detected, 2u);
  EXPECT_GT(c.detections, 0u);
  auto store = ave::ingest::store::Store::open(scene->db, {ave::ingest::store::OpenMode::read_only});
  const auto rows = store.detections_of_frame(scene->events[0].frame_id);
  ASSERT_FALSE(rows.empty());
  EXPECT_EQ(rows[0].label, "person");
  EXPECT_NE(rows[0].detector.find("HOG"), std::string::npos) << rows[0].detector;
}

TEST(DetectionStage, RejectsBadOptions) {
  ave::test::ScratchDir dir;
  DetectionStageOptions o;
  o.database = dir / "ave.sqlite";
  (void)ave::ingest::store::Store::open(o.database);
  o.workers = 0;
  EXPECT_THROW(DetectionStage(o, ave::ingest::detection_stage::make_world_raycaster(std::nullopt)), ave::base::core::InputError);
  o.workers = 1;
  o.queue_capacity = 0;
  EXPECT_THROW(DetectionStage(o, ave::ingest::detection_stage::make_world_raycaster(std::nullopt)), ave::base::core::InputError);
  o.queue_capacity = 1;
  o.detector.model_path = dir / "missing.weights";
  EXPECT_THROW(DetectionStage(o, ave::ingest::detection_stage::make_world_raycaster(std::nullopt)), ave::base::core::InputError);
  o.detector.model_path.clear();
  EXPECT_THROW(DetectionStage(o, nullptr), std::invalid_argument);
  o.database = dir / "absent.sqlite";  // read_write: the pipeline's store must exist
  EXPECT_ANY_THROW(DetectionStage(o, ave::ingest::detection_stage::make_world_raycaster(std::nullopt)));
}

} // namespace
