#pragma once
// The unattended tour of a wall display: it glides to each camera's viewpoint in turn, stays
// there a while (with the photo's projection), then orbits the whole area once, and starts over.
// A pure function of time: the same viewpoints, bounds and time give the same camera, so a tour
// restarted (or run on two machines driving one wall) shows the same thing. GL-free.
#include "ave/world/camera/camera_model.hpp"

#include <Eigen/Geometry>

#include <cstdint>
#include <optional>
#include <vector>

namespace ave::app::viewer {

struct TourOptions {
  double transition_s = 4.0;  // gliding from one viewpoint to the next, > 0
  double dwell_s = 8.0;       // staying at a camera's viewpoint, >= 0
  double orbit_s = 40.0;      // one full turn around the area, > 0
  double orbit_elevation_deg = -35.0;  // looking down at the area's centre during the orbit
  double hfov_deg = 60.0;     // field of view while gliding and orbiting
  double aspect = 16.0 / 9.0; // viewport width / height, to frame the area during the orbit
};

struct TourViewpoint {
  std::int64_t frame_id = 0;
  world::camera::CameraPose pose;  // T_W_C
  double hfov_deg = 60.0;
};

// Where the tour is at one moment.
struct TourView {
  world::camera::CameraPose pose;
  double hfov_deg = 60.0;
  // The camera whose viewpoint this is while dwelling there exactly (the viewer then shows its
  // photo); nullopt while gliding or orbiting.
  std::optional<std::int64_t> at_frame_id;
  // The viewpoint the tour is heading to or showing (index into viewpoints()); nullopt during
  // the orbit and the glide into it.
  std::optional<std::size_t> viewpoint_index;
};

class Tour {
public:
  // Throws std::invalid_argument for invalid options or an empty box.
  Tour(std::vector<TourViewpoint> viewpoints, const Eigen::AlignedBox3d& area_W, const TourOptions& options = {});

  double period_s() const;  // one whole cycle
  // The view at `t_s` seconds since the tour started (any real t; periodic with period_s()).
  TourView at(double t_s) const;
  const std::vector<TourViewpoint>& viewpoints() const { return viewpoints_; }

private:
  world::camera::CameraPose orbit_pose(double u) const;  // u in [0, 1): fraction of the turn
  std::vector<TourViewpoint> viewpoints_;
  TourOptions options_;
  Eigen::Vector3d centre_W_;
  double orbit_distance_m_ = 0;
};

} // namespace ave::app::viewer
