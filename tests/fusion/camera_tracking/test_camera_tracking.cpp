#include "fusion/camera_tracking/camera_tracking.hpp"

#include "ave/base/core/error.hpp"
#include "fusion/mot/mot_metrics.hpp"
#include "ave/world/camera/tsai_camera.hpp"

#include "test_support.hpp"

#include <gtest/gtest.h>

#include <fstream>

namespace {

using namespace ave;

TEST(NumberedFrames, ListsImagesByTheirNumberAndNamesTheDirectoryOnErrors) {
  test::ScratchDir dir;
  for (const char* name : {"000010.jpg", "000002.png", "000001.jpg", "notes.txt", "thumb.jpg"})
    std::ofstream(dir / name) << "x";
  const auto frames = fusion::camera_tracking::list_numbered_frames(dir.path());
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].frame, 1);
  EXPECT_EQ(frames[1].frame, 2);
  EXPECT_EQ(frames[2].frame, 10);

  std::ofstream(dir / "10.jpeg") << "x";
  try {
    fusion::camera_tracking::list_numbered_frames(dir.path());
    FAIL() << "two files with frame number 10 must be refused";
  } catch (const base::core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("frame number 10"), std::string::npos) << e.what();
  }
  test::ScratchDir empty;
  EXPECT_THROW(fusion::camera_tracking::list_numbered_frames(empty.path()), base::core::InputError);
  EXPECT_THROW(fusion::camera_tracking::list_numbered_frames(empty / "absent"), base::core::InputError);
}

TEST(NumberedFrames, AnUnreadableFrameIsAnErrorNamingIt) {
  test::ScratchDir dir;
  std::ofstream(dir / "000001.jpg") << "not a jpeg";
  const auto frames = fusion::camera_tracking::list_numbered_frames(dir.path());
  try {
    fusion::camera_tracking::detect_frames(frames, {}, 1);  // HOG: no model needed
    FAIL() << "a broken image must be an error";
  } catch (const base::core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("000001.jpg"), std::string::npos) << e.what();
  }
}

// A camera 10 m up looking down at the ground plane, and a person walking through its view.
struct SyntheticCamera {
  world::camera::CameraIntrinsics intrinsics = world::camera::CameraIntrinsics::from_hfov(640, 480, 60);
  world::camera::CameraPose pose;
  SyntheticCamera() {
    // Looking north and 30 degrees down: camera z forward, y down.
    const Eigen::Matrix3d level = (Eigen::Matrix3d() << 1, 0, 0, 0, 0, 1, 0, -1, 0).finished();
    pose.q_W_C = Eigen::Quaterniond(level * Eigen::AngleAxisd(-30.0 * M_PI / 180.0, Eigen::Vector3d::UnitX()));
    pose.p_W_m = {0, 0, 10};
  }
  perception::detect::BoxPx person_box(const Eigen::Vector3d& foot_W) const {
    const auto foot = intrinsics.project(pose.to_camera(foot_W));
    const auto head = intrinsics.project(pose.to_camera(foot_W + Eigen::Vector3d(0, 0, 1.75)));
    const double h = foot->y() - head->y();
    return {foot->x() - 0.2 * h, head->y(), 0.4 * h, h};
  }
};

TEST(CameraTracking, FillsShortGapsAndLeavesOutBoxesCutByTheImageBorder) {
  const SyntheticCamera cam;
  const fusion::placement::PinholePixelCamera camera(cam.intrinsics, cam.pose);
  const auto ground = world::raycast::WorldRaycaster::ground_plane(0.0);
  std::vector<fusion::camera_tracking::FrameDetections> frames;
  for (int f = 1; f <= 70; ++f) {
    fusion::camera_tracking::FrameDetections fd;
    fd.frame = f;
    // Walking east at 2 m/s, 25 m ahead, from inside the view to beyond its right edge.
    const Eigen::Vector3d foot(-2.0 + 2.0 * (f - 1) / 7.0, 22.0, 0.0);
    const bool missed = f >= 10 && f <= 13;  // hidden for 4 frames
    if (!missed) {
      perception::detect::Detection d;
      d.label = "person";
      d.confidence = 0.9;
      d.box = cam.person_box(foot);
      if (d.box.x_px >= 640) continue;  // gone
      d.box.w_px = std::min(d.box.w_px, 640 - d.box.x_px);  // a detector clips at the border
      fd.detections.push_back(d);
      fd.appearance.push_back({1.0f, 0.0f});
    }
    frames.push_back(fd);
  }
  fusion::camera_tracking::CameraTrackingOptions options;
  options.fps = 7;
  const auto out = fusion::camera_tracking::track_camera_frames(camera, Eigen::Matrix<double, 6, 6>::Zero(), ground, frames, options);
  EXPECT_EQ(out.stats.tracks, 1u);
  EXPECT_EQ(out.stats.interpolated, 4u);
  EXPECT_GT(out.stats.truncated, 0u) << "the walk must leave the image";
  int last_frame = 0;
  for (const auto& b : out.boxes) {
    EXPECT_EQ(b.track_id, 1);
    EXPECT_LT(b.box.right_px(), 640 - options.truncation_margin_px);
    EXPECT_EQ(b.interpolated, b.frame >= 10 && b.frame <= 13) << b.frame;
    EXPECT_GT(b.frame, last_frame);
    last_frame = b.frame;
  }
  // With report_truncated the boxes at the border come back.
  options.report_truncated = true;
  const auto all = fusion::camera_tracking::track_camera_frames(camera, Eigen::Matrix<double, 6, 6>::Zero(), ground, frames, options);
  EXPECT_EQ(all.boxes.size(), out.boxes.size() + out.stats.truncated);
}

TEST(CameraTracking, TracksThePeopleOfPets2009InImageAndWorldCoordinates) {
  AVE_REQUIRE_SHARED_FILE(calib, "data/tracking/pets09-s2l1/calibration/View_001.xml");
  AVE_REQUIRE_SHARED_FILE(gt_file, "data/tracking/pets09-s2l1/gt/gt.txt");
  AVE_REQUIRE_SHARED_FILE(model, "models/yolo-fastest-1.1-xl/yolo-fastest-1.1-xl.weights");
  AVE_REQUIRE_SHARED_FILE(first_frame, "data/tracking/pets09-s2l1/frames/View_001/000001.jpg");
  auto frames = fusion::camera_tracking::list_numbered_frames(first_frame.parent_path());
  frames.resize(std::min<std::size_t>(frames.size(), 60));  // 8.5 s of the sequence

  perception::detect::DetectorOptions detector;
  detector.model_path = model;
  detector.input_size_px = 416;
  detector.confidence_threshold = 0.3;
  detector.class_agnostic_nms = true;
  detector.classes = {"person"};
  std::size_t progress_calls = 0;
  const auto detections = fusion::camera_tracking::detect_frames(frames, detector, 2, [&](std::size_t, std::size_t) { ++progress_calls; });
  ASSERT_EQ(detections.size(), frames.size());
  EXPECT_GT(progress_calls, 0u);
  for (std::size_t i = 0; i < frames.size(); ++i) EXPECT_EQ(detections[i].frame, frames[i].frame);

  fusion::camera_tracking::CameraTrackingOptions options;
  options.placement.range_tolerance_fraction = 0.1;
  const fusion::placement::TsaiPixelCamera camera(world::camera::TsaiCamera::from_xml_file(calib));
  const auto out = fusion::camera_tracking::track_camera_frames(camera, Eigen::Matrix<double, 6, 6>::Zero(),
                                                        world::raycast::WorldRaycaster::ground_plane(0.0), detections, options);
  EXPECT_GT(out.stats.dropped_range, 0u) << "the sign post at the top left is not a person";

  fusion::mot::MotSequence result{"ave", {}};
  for (const auto& b : out.boxes)
    result.rows.push_back({b.frame, int(b.track_id), b.box.x_px, b.box.y_px, b.box.w_px, b.box.h_px, b.confidence,
                           b.p_W_m.x(), b.p_W_m.y(), 0.0, true, 0});
  const auto gt = fusion::mot::read_mot_file(gt_file);
  fusion::mot::EvalOptions eval;
  eval.first_frame = frames.front().frame;
  eval.last_frame = frames.back().frame;
  const auto image = fusion::mot::evaluate_mot(gt, result, eval);
  eval.mode = fusion::mot::MatchMode::world;
  const auto world = fusion::mot::evaluate_mot(gt, result, eval);
  std::printf("PETS frames 1-%d: image MOTA %.3f IDF1 %.3f; world MOTA %.3f MOTP %.3f m IDF1 %.3f\n", frames.back().frame,
              image.mota, image.idf1, world.mota, world.motp, world.idf1);
  // Measured 2026-12-18 with this model: see the closing note of issue 7; margins for box jitter.
  EXPECT_GT(image.mota, 0.45);
  EXPECT_GT(image.idf1, 0.6);
  EXPECT_GT(world.mota, 0.5);
  EXPECT_LT(world.motp, 0.45);
  EXPECT_LE(image.id_switches, 6);
}

} // namespace
