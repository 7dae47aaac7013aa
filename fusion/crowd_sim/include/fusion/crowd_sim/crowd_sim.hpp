#pragma once
// A seeded crowd simulator for multi-camera world tracking: people and cars moving on the open
// ground of a built world (e.g. Monaco from OSM + SRTM), seen by fixed street cameras and moving
// phones, whose detections come from the ground truth passed through a stated detector error
// model (no images are rendered). What comes out is what a detector + pose estimator would give
// the fusion: per camera frame, boxes with labels and confidences (no identities), the camera's
// ESTIMATED pose with its covariance, and a descriptor per box; the truth is kept beside them
// for scoring only.
//
// Frames and units follow CONVENTIONS.md: W is x east, y grid north, z up (metres); C is x right,
// y down, z forward; pixels have their origin at the image's top-left corner; times are int64 ns
// from the start of the scenario.
//
// DETECTOR ERROR MODEL (DetectorErrorModel's defaults; every number is an option):
//  - An object is detectable in a frame when, with the camera's TRUE pose: its foot point (ground
//    contact, centre of its footprint) and its head (foot + height) are in front of the camera and
//    inside the image; every corner of its box is in front of the camera (a person: foot and head
//    ± half its width across the line of sight, so the box's bottom is the feet; a car: the 8
//    corners of its 3D box, so the box's bottom is its nearest bottom edge); the segment from the
//    camera centre to the point at mid-height is not occluded by the world (buildings, terrain;
//    WorldRaycaster::occluded with 0.3 m end tolerance — other objects do not occlude); and its
//    box (the projected corners' bounds, clipped to the image) is at least 12 px tall.
//  - A detectable object is detected with probability 0.9, or 0.6 when its box is under 30 px tall.
//  - Box noise: both corners (left/top and right/bottom) jittered independently in x and y with a
//    Gaussian of sigma 3 % of the true box height; boxes are then clipped to the image.
//  - Confidence: uniform in [0.5, 1.0) for true detections, [0.3, 0.8) for false alarms.
//  - False alarms: a Poisson number per frame, mean 0.3. Each is a "person" (70 %) or "car" (30 %)
//    box standing on the ground at a random image point whose ray (true pose) meets terrain
//    within 150 m ("below the horizon"), sized as a nominal object there (person 1.7 m tall,
//    width 0.4 of its height; car 1.5 m tall, width 1.5–3 times its height), at least 12 px
//    tall; up to 20 image points are tried, after which the false alarm is dropped (counted).
//  - Descriptors: each object has a fixed 16-D appearance, rectified Gaussian components
//    (max(0, N(0, 1))) L2-normalised; each detection's descriptor is that plus N(0, 0.05) per
//    component, clamped at 0 and re-normalised. A false alarm gets a fresh random descriptor.
//  - No identities: a detection carries no object id (SimDetection::truth_object is for scoring).
//
// POSE ERROR MODEL: each camera's estimated pose differs from its true pose by ξ = [δθ_C, δp_W]
// with R_W_C(true) = R_W_C(est) · Exp(δθ_C) and p(true) = p(est) + δp_W (placement's "camera"
// side), each component Gaussian with the camera's stated sigma: fixed cameras 0.1° / 0.05 m
// (drawn once: a calibration error), phones 0.5° / 0.3 m (a first-order Gauss–Markov process
// per component with a 5 s correlation time, so the error drifts rather than jumps). The
// diagonal covariance of those sigmas is what the camera reports (SimFrame::pose_covariance).
#include "ave/perception/detect/detection.hpp"
#include "ave/world/camera/camera_model.hpp"
#include "ave/world/raycast/raycaster.hpp"
#include "ave/world/model/world_model.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace ave::fusion::crowd_sim {

// ---- The world ------------------------------------------------------------------------------

// The area the tests and bench_monaco_tracking build (world::build_square_area): centred on the
// Place du Casino, Monte-Carlo, which becomes W's origin.
inline constexpr double kMonacoCentreLatDeg = 43.7395;
inline constexpr double kMonacoCentreLonDeg = 7.4275;

// The ground height under (x, y): a vertical ray from above that meets terrain (not a roof);
// nullopt inside a building's footprint or off the world.
std::optional<double> ground_height_m(const world::raycast::WorldRaycaster& world, double x_m, double y_m);

// ---- The scenario ---------------------------------------------------------------------------

enum class ObjectClass { person, car };
const char* label_of(ObjectClass cls);  // "person", "car"

// A point of an object's path: ground position (z on the terrain) and the distance along it.
struct PathPoint {
  Eigen::Vector3d p_W_m = Eigen::Vector3d::Zero();
  double s_m = 0.0;
};

// Where an object is at a time: its foot (centre of its footprint, on the ground) and heading.
struct ObjectState {
  Eigen::Vector3d foot_W_m = Eigen::Vector3d::Zero();
  Eigen::Vector2d heading_W = Eigen::Vector2d::UnitX();  // unit, horizontal
};

struct SimObject {
  int id = 0;  // 0, 1, ... (the ground-truth identity; MOT ids are id + 1)
  ObjectClass cls = ObjectClass::person;
  double height_m = 1.7;
  double width_m = 0.5;   // across its heading
  double length_m = 0.5;  // along its heading
  double speed_mps = 1.3;
  std::vector<PathPoint> path;    // dense (about 1 m steps), every step on open ground
  std::vector<float> appearance;  // L2-normalised, non-negative

  // Moves along the path at constant speed from its start at t = 0; stops at the end.
  ObjectState state_at(double t_s) const;
};

enum class CameraKind { fixed, phone };
const char* to_string(CameraKind kind);

// Gauss–Markov pose error samples of a phone (see the header comment): one per frame.
struct SimCamera {
  int id = 0;
  std::string name;
  CameraKind kind = CameraKind::fixed;
  world::camera::CameraIntrinsics intrinsics;
  double rate_hz = 5.0;
  double phase_s = 0.0;  // first frame time
  double rotation_sigma_rad = 0.0;
  double position_sigma_m = 0.0;
  // Fixed camera: the pose. Phone: carried by `carrier` (its path, walked like a person) at
  // mount_height_m, looking along its heading with pitch_rad (negative: down) and a slow yaw sway.
  world::camera::CameraPose fixed_pose_W_C;
  std::optional<SimObject> carrier;
  double mount_height_m = 1.5;
  double pitch_rad = 0.0;
  double sway_amplitude_rad = 0.0;
  double sway_period_s = 7.0;

  world::camera::CameraPose true_pose_at(double t_s) const;
  Eigen::Matrix<double, 6, 6> reported_covariance() const;
};

struct ScenarioOptions {
  std::uint64_t seed = 1;
  double duration_s = 60.0;
  int people = 20;
  int cars = 6;
  int fixed_cameras = 3;
  int phones = 1;
  // Open ground used: a disc of this radius around W's origin.
  double area_radius_m = 120.0;
  // People: speed 1.0–1.6 m/s, height 1.6–1.9 m, 0.5 m wide. Cars: 8–14 m/s, 4.5 × 1.8 × 1.5 m.
  double person_speed_min_mps = 1.0, person_speed_max_mps = 1.6;
  double person_height_min_m = 1.6, person_height_max_m = 1.9;
  double person_width_m = 0.5;
  double car_speed_min_mps = 8.0, car_speed_max_mps = 14.0;
  double car_length_m = 4.5, car_width_m = 1.8, car_height_m = 1.5;
  // Cameras: 1280 × 720, 70° hfov. Fixed: 4–8 m poles, looking down 15–30°, rates cycling through
  // fixed_rates_hz; 0.1° / 0.05 m pose sigma. Phones: 1.5 m, 8° down, phone_rate_hz; 0.5° / 0.3 m.
  int width_px = 1280, height_px = 720;
  double hfov_deg = 70.0;
  double pole_min_m = 4.0, pole_max_m = 8.0;
  double tilt_min_deg = 15.0, tilt_max_deg = 30.0;
  std::vector<double> fixed_rates_hz = {5.0, 2.0, 5.0};
  double phone_rate_hz = 5.0;
  double fixed_rotation_sigma_deg = 0.1, fixed_position_sigma_m = 0.05;
  double phone_rotation_sigma_deg = 0.5, phone_position_sigma_m = 0.3;
  double phone_pose_error_tau_s = 5.0;
  // Share of path waypoints chosen, when possible, among points some fixed camera sees, so that
  // the crowd moves through the cameras' views rather than anywhere in the disc.
  double prefer_covered_fraction = 0.75;
  int appearance_dims = 16;
};

struct Scenario {
  ScenarioOptions options;
  std::vector<SimObject> objects;
  std::vector<SimCamera> cameras;
  std::size_t walkable_points = 0;  // open-ground grid points found in the disc (3 m grid)
  std::size_t covered_points = 0;   // of them, seen by at least one fixed camera
};

// Builds the scenario on `world` (deterministic for the seed). Throws ave::base::core::InputError when the
// area holds too little open ground for the objects or cameras asked for, std::invalid_argument
// for nonsensical options.
Scenario make_scenario(const world::raycast::WorldRaycaster& world, const ScenarioOptions& options);

// ---- The detector -----------------------------------------------------------------------------

struct DetectorErrorModel {
  double min_box_height_px = 12.0;
  double detection_probability = 0.9;
  double small_box_height_px = 30.0;
  double small_box_detection_probability = 0.6;
  double box_sigma_fraction_of_height = 0.03;
  double false_alarms_per_frame = 0.3;
  double false_alarm_person_fraction = 0.7;
  double false_alarm_max_range_m = 150.0;
  int false_alarm_tries = 20;
  double occlusion_end_tolerance_m = 0.3;
  double appearance_noise_sigma = 0.05;
};

// Geometry of one object in one camera (true pose): detectable or why not, and its true box.
struct Visibility {
  bool detectable = false;
  bool in_view = false;   // foot, head and all box corners project in front and foot/head in the image
  bool occluded = false;  // in view but hidden by the world
  perception::detect::BoxPx box;      // the true box, clipped to the image (in_view only)
};
Visibility object_visibility(const SimObject& object, const ObjectState& state, const SimCamera& camera,
                             const world::camera::CameraPose& true_pose, const world::raycast::WorldRaycaster& world,
                             const DetectorErrorModel& model);

struct SimDetection {
  perception::detect::Detection detection;  // label, confidence, box (no identity)
  std::vector<float> appearance;
  int truth_object = -1;        // scoring only: the object's id, -1 for a false alarm
  perception::detect::BoxPx truth_box;      // scoring only (true detections)
};

struct SimFrame {
  int camera = 0;  // index into Scenario::cameras
  std::int64_t time_ns = 0;
  world::camera::CameraPose true_pose_W_C;
  world::camera::CameraPose estimated_pose_W_C;  // what the camera reports
  Eigen::Matrix<double, 6, 6> pose_covariance = Eigen::Matrix<double, 6, 6>::Zero();
  std::vector<SimDetection> detections;
  // Error-model bookkeeping, for checking the rates.
  int detectable = 0, detectable_small = 0;  // small: box < small_box_height_px
  int detected = 0, detected_small = 0;
  int false_alarms_drawn = 0, false_alarms_emitted = 0;
};

struct Simulation {
  std::vector<SimFrame> frames;  // all cameras, in time order (ties: camera index)
};

// Runs the detector error model over every frame of every camera (deterministic for the seed).
Simulation simulate(const Scenario& scenario, const world::raycast::WorldRaycaster& world, const DetectorErrorModel& model,
                    std::uint64_t seed);

} // namespace ave::fusion::crowd_sim
