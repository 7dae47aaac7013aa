#pragma once
// The viewer's camera: orbit around a target, fly (WASD + mouse look), fit an area, jump to a
// posed frame's viewpoint. GL-free; everything in the world frame W (x east, y grid north, z up,
// metres), the camera in C (x right, y down, z forward). ViewCamera is the renderer's camera.
#include "ave/app/render/scene_renderer.hpp"  // render::ViewCamera (a plain struct; nothing GL is called)
#include "ave/world/camera/camera_model.hpp"
#include "ave/world/model/world_model.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <optional>

namespace ave::app::viewer {

// q_W_C of a camera looking along `forward_W` with no roll (image x axis horizontal).
// `forward_W` must not be (nearly) vertical; it is clamped to 89.5 degrees of elevation.
Eigen::Quaterniond look_rotation(const Eigen::Vector3d& forward_W);

// The optical axis of a level camera at azimuth (radians clockwise from grid north) and
// elevation (radians above the horizontal).
Eigen::Vector3d direction_from_angles(double azimuth_grid_rad, double elevation_rad);

// The part of a world worth framing: the bounds of its buildings (the terrain reaches a margin
// beyond them that would make the town small on screen), or of the terrain when there are none;
// empty for an empty world.
Eigen::AlignedBox3d area_of_interest(const world::model::WorldModel& world);

class CameraController {
public:
  CameraController();

  // ---- orbit ----------------------------------------------------------------------------------
  // Rotates the eye about the orbit target by the given angles (radians; azimuth clockwise seen
  // from above, elevation positive up), keeping the distance to the target; the camera then looks
  // at the target, level. The elevation of the eye seen from the target stays within ±89 degrees.
  void orbit(double d_azimuth_rad, double d_elevation_rad);
  // Multiplies the distance to the target by `factor` (> 0), along the line of sight; the
  // distance stays >= 0.5 m.
  void zoom(double factor);
  // Moves eye and target together in the image plane: right and up in metres.
  void pan(double right_m, double up_m);
  void set_orbit(const Eigen::Vector3d& target_W, double distance_m, double azimuth_grid_rad, double elevation_rad);

  // ---- fly ------------------------------------------------------------------------------------
  // Moves the eye: forward along the optical axis, right along the image x axis, up along W's z;
  // metres. The orbit target moves with it.
  void fly(double forward_m, double right_m, double up_m);
  // Turns the view in place (mouse look): yaw clockwise seen from above, pitch positive up,
  // radians. Roll (from a jumped-to pose) is removed; pitch stays within ±89.5 degrees.
  void look(double d_yaw_rad, double d_pitch_rad);

  // ---- viewpoints -----------------------------------------------------------------------------
  // Shows the whole box (every corner inside the view frustum with a margin) for a viewport of
  // the given aspect (width / height, > 0), seen from azimuth/elevation (radians; elevation
  // negative looks down), the box centre at the image centre. Empty boxes leave the camera as is.
  void fit(const Eigen::AlignedBox3d& bounds_W, double aspect, double azimuth_grid_rad = 0.5236,
           double elevation_rad = -0.6109);
  // Takes the camera's pose exactly and its intrinsics (see view_camera). The next orbit turns
  // about a point `orbit_distance_m` ahead.
  void jump_to(const world::camera::CameraPose& pose, const world::camera::CameraIntrinsics& intrinsics,
               double orbit_distance_m = 50.0);
  // Orbits `target_W` (a track's marker) from `distance_m` (>= 0.5 m), keeping the current
  // azimuth and looking down at least 20 degrees, so the point is at the image centre.
  void focus(const Eigen::Vector3d& target_W, double distance_m);
  // Sets the eye and the orientation directly (e.g. from the tour); keeps the field of view.
  void set_pose(const world::camera::CameraPose& pose, std::optional<double> hfov_deg = std::nullopt);

  // ---- out ------------------------------------------------------------------------------------
  // The camera for a viewport of width x height pixels (> 0). Normally a pinhole with the
  // controller's horizontal field of view; after jump_to (until the next move) the jumped-to
  // camera's intrinsics scaled uniformly so its whole image fits the viewport, centred
  // (photo_rect gives where its image lies), so the photo and the view line up exactly.
  app::render::ViewCamera view_camera(int width_px, int height_px) const;

  // Where the jumped-to camera's image lies in a viewport (pixels, top-left origin); nullopt
  // when the camera has moved since the jump.
  struct Rect {
    double x0, y0, x1, y1;
  };
  std::optional<Rect> photo_rect(int width_px, int height_px) const;

  const world::camera::CameraPose& pose() const { return pose_; }
  const Eigen::Vector3d& target_W() const { return target_W_; }
  double distance_m() const { return (target_W_ - pose_.p_W_m).norm(); }
  double hfov_deg() const { return hfov_deg_; }
  void set_hfov_deg(double hfov_deg);  // clamped to [5, 150]
  bool locked_to_camera() const { return locked_intrinsics_.has_value(); }
  double near_m() const { return near_m_; }
  double far_m() const { return far_m_; }
  void set_clip(double near_m, double far_m);  // 0 < near < far

private:
  void unlock() { locked_intrinsics_.reset(); }
  world::camera::CameraPose pose_;
  Eigen::Vector3d target_W_ = Eigen::Vector3d::Zero();
  double hfov_deg_ = 60.0;
  double near_m_ = 0.5, far_m_ = 20000.0;
  std::optional<world::camera::CameraIntrinsics> locked_intrinsics_;
};

} // namespace ave::app::viewer
