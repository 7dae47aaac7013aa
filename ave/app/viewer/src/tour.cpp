// The tour; see tour.hpp.
#include "ave/app/viewer/tour.hpp"
#include "angle_units.hpp"

#include "ave/app/viewer/camera_controller.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace ave::app::viewer {
namespace {

// Smooth start and stop (zero velocity at both ends), so gliding never jerks.
double smootherstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * x * (x * (6.0 * x - 15.0) + 10.0);
}

world::camera::CameraPose blend(const world::camera::CameraPose& a, const world::camera::CameraPose& b, double s) {
  world::camera::CameraPose out;
  out.p_W_m = (1.0 - s) * a.p_W_m + s * b.p_W_m;
  out.q_W_C = a.q_W_C.slerp(s, b.q_W_C).normalized();
  return out;
}

} // namespace

Tour::Tour(std::vector<TourViewpoint> viewpoints, const Eigen::AlignedBox3d& area_W, const TourOptions& options)
    : viewpoints_(std::move(viewpoints)), options_(options) {
  if (!(options.transition_s > 0) || !(options.dwell_s >= 0) || !(options.orbit_s > 0) || !(options.aspect > 0) ||
      !(options.hfov_deg > 0 && options.hfov_deg < 179))
    throw std::invalid_argument("tour: transition_s > 0, dwell_s >= 0, orbit_s > 0, aspect > 0, hfov in (0, 179)");
  if (area_W.isEmpty()) throw std::invalid_argument("tour: the area is empty");
  // The orbit's distance is the one that frames the whole box from the worst azimuth, so the
  // area stays in view all the way round: fit at 16 azimuths and take the farthest.
  CameraController c;
  c.set_hfov_deg(options.hfov_deg);
  double d = 0;
  for (int i = 0; i < 16; ++i) {
    c.fit(area_W, options.aspect, 2.0 * std::numbers::pi * i / 16.0, options.orbit_elevation_deg * deg);
    d = std::max(d, c.distance_m());
  }
  centre_W_ = area_W.center();
  orbit_distance_m_ = d;
}

double Tour::period_s() const {
  return static_cast<double>(viewpoints_.size()) * (options_.transition_s + options_.dwell_s) + options_.transition_s +
         options_.orbit_s;
}

world::camera::CameraPose Tour::orbit_pose(double u) const {
  const Eigen::Vector3d dir = direction_from_angles(2.0 * std::numbers::pi * u, options_.orbit_elevation_deg * deg);
  world::camera::CameraPose p;
  p.p_W_m = centre_W_ - orbit_distance_m_ * dir;
  p.q_W_C = look_rotation(dir);
  return p;
}

TourView Tour::at(double t_s) const {
  const double period = period_s();
  double t = std::fmod(t_s, period);
  if (t < 0) t += period;
  const double leg = options_.transition_s + options_.dwell_s;
  const world::camera::CameraPose orbit_start = orbit_pose(0.0);  // also where the orbit ends
  TourView view;
  view.hfov_deg = options_.hfov_deg;
  const auto n = viewpoints_.size();
  const auto i = static_cast<std::size_t>(std::floor(t / leg));
  if (i < n) {
    const double local = t - static_cast<double>(i) * leg;
    const TourViewpoint& to = viewpoints_[i];
    const world::camera::CameraPose& from_pose = i == 0 ? orbit_start : viewpoints_[i - 1].pose;
    const double from_fov = i == 0 ? options_.hfov_deg : viewpoints_[i - 1].hfov_deg;
    view.viewpoint_index = i;
    if (local < options_.transition_s) {
      const double s = smootherstep(local / options_.transition_s);
      view.pose = blend(from_pose, to.pose, s);
      view.hfov_deg = (1.0 - s) * from_fov + s * to.hfov_deg;
    } else {
      view.pose = to.pose;
      view.hfov_deg = to.hfov_deg;
      view.at_frame_id = to.frame_id;
    }
    return view;
  }
  const double local = t - static_cast<double>(n) * leg;
  if (local < options_.transition_s) {
    const double s = smootherstep(local / options_.transition_s);
    const world::camera::CameraPose from = n == 0 ? orbit_start : viewpoints_[n - 1].pose;
    const double from_fov = n == 0 ? options_.hfov_deg : viewpoints_[n - 1].hfov_deg;
    view.pose = blend(from, orbit_start, s);
    view.hfov_deg = (1.0 - s) * from_fov + s * options_.hfov_deg;
    return view;
  }
  // Eased too, so the glide into the orbit and the orbit itself join without a jolt.
  view.pose = orbit_pose(smootherstep((local - options_.transition_s) / options_.orbit_s));
  return view;
}

} // namespace ave::app::viewer
