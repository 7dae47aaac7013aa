#include "fusion/crowd_sim/crowd_sim.hpp"
#include "random_draws.hpp"

#include "ave/base/core/error.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <unordered_map>

namespace ave::fusion::crowd_sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kGridStepM = 3.0;


// Bearing clockwise from grid north of a horizontal direction, degrees.
double bearing_deg(const Eigen::Vector2d& d) { return std::atan2(d.x(), d.y()) / kDeg; }

std::vector<float> random_appearance(std::mt19937_64& rng, int dims) {
  std::vector<float> v(static_cast<std::size_t>(std::max(dims, 1)), 0.0F);
  double norm2 = 0.0;
  for (float& x : v) {
    x = static_cast<float>(std::max(0.0, gauss(rng, 1.0)));
    norm2 += static_cast<double>(x) * static_cast<double>(x);
  }
  if (norm2 <= 0.0) {
    v[0] = 1.0F;
    norm2 = 1.0;
  }
  const double inv = 1.0 / std::sqrt(norm2);
  for (float& x : v) x = static_cast<float>(static_cast<double>(x) * inv);
  return v;
}

// Open ground under the point and around it (clearance_m in the four axis directions).
bool open_ground(const world::raycast::WorldRaycaster& world, const Eigen::Vector2d& p, double clearance_m) {
  if (!ground_height_m(world, p.x(), p.y())) return false;
  const double c = clearance_m;
  for (const Eigen::Vector2d& d : {Eigen::Vector2d(c, 0), Eigen::Vector2d(-c, 0), Eigen::Vector2d(0, c), Eigen::Vector2d(0, -c)})
    if (!ground_height_m(world, p.x() + d.x(), p.y() + d.y())) return false;
  return true;
}

// Samples a straight segment every ~1 m on open ground; empty when any sample is not (or the
// slope is too steep for the class).
std::vector<Eigen::Vector3d> walk_segment(const world::raycast::WorldRaycaster& world, const Eigen::Vector2d& a,
                                          const Eigen::Vector2d& b, double clearance_m, double max_slope) {
  const double len = (b - a).norm();
  const int n = std::max(1, static_cast<int>(std::ceil(len / 1.0)));
  std::vector<Eigen::Vector3d> out;
  out.reserve(static_cast<std::size_t>(n) + 1);
  for (int i = 0; i <= n; ++i) {
    const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(i) / n);
    if (!open_ground(world, p, clearance_m)) return {};
    const auto z = ground_height_m(world, p.x(), p.y());
    if (!z) return {};
    if (!out.empty()) {
      const double dz = std::abs(*z - out.back().z());
      const double ds = (p - out.back().head<2>()).norm();
      if (ds > 0 && dz / ds > max_slope) return {};
    }
    out.emplace_back(p.x(), p.y(), *z);
  }
  return out;
}

struct GridPoint {
  Eigen::Vector3d p_W_m;
  bool car_ok = false;
  int covered = 0;  // fixed cameras that see a person here
};

struct Grid {
  std::vector<GridPoint> points;
  // Cell (i, j) -> index into points, for "is this place covered" look-ups.
  std::unordered_map<std::int64_t, std::size_t> cells;
  double radius_m = 0.0;

  static std::int64_t key(int i, int j) { return (static_cast<std::int64_t>(i) << 32) ^ static_cast<std::uint32_t>(j); }
  const GridPoint* at(const Eigen::Vector2d& p) const {
    const int i = static_cast<int>(std::lround(p.x() / kGridStepM));
    const int j = static_cast<int>(std::lround(p.y() / kGridStepM));
    const auto it = cells.find(key(i, j));
    return it == cells.end() ? nullptr : &points[it->second];
  }
};

Grid walkable_grid(const world::raycast::WorldRaycaster& world, double radius_m, double car_clearance_m) {
  Grid g;
  g.radius_m = radius_m;
  const int n = static_cast<int>(std::floor(radius_m / kGridStepM));
  for (int i = -n; i <= n; ++i) {
    for (int j = -n; j <= n; ++j) {
      const Eigen::Vector2d p(i * kGridStepM, j * kGridStepM);
      if (p.norm() > radius_m) continue;
      if (!open_ground(world, p, 0.4)) continue;
      const auto z = ground_height_m(world, p.x(), p.y());
      if (!z) continue;
      g.cells.emplace(Grid::key(i, j), g.points.size());
      g.points.push_back(GridPoint{Eigen::Vector3d(p.x(), p.y(), *z), open_ground(world, p, car_clearance_m), 0});
    }
  }
  return g;
}

world::camera::CameraPose pose_from_bearing(const Eigen::Vector3d& centre, double bearing_grid_deg, double pitch_deg) {
  world::camera::CameraPose pose;
  pose.q_W_C = world::camera::rotation_from_people_angles(world::camera::PeopleAngles{bearing_grid_deg, pitch_deg, 0.0}, 0.0);
  pose.p_W_m = centre;
  return pose;
}

SimObject nominal_person() {
  SimObject o;
  o.cls = ObjectClass::person;
  o.height_m = 1.75;
  o.width_m = o.length_m = 0.5;
  return o;
}

// Random walk along open ground from a start point, waypoint to waypoint, long enough for the
// object to walk it for the whole scenario.
std::vector<PathPoint> random_walk(const world::raycast::WorldRaycaster& world, const Grid& grid, std::mt19937_64& rng,
                                   ObjectClass cls, double length_m, double prefer_covered) {
  const bool car = cls == ObjectClass::car;
  const double clearance = car ? 1.5 : 0.4;
  const double max_slope = car ? 0.5 : 1.2;
  const double step_lo = car ? 15.0 : 6.0, step_hi = car ? 45.0 : 20.0;
  const double turn_sigma_deg = car ? 35.0 : 60.0;

  std::vector<std::size_t> starts, covered_starts;
  for (std::size_t i = 0; i < grid.points.size(); ++i) {
    if (car && !grid.points[i].car_ok) continue;
    starts.push_back(i);
    if (grid.points[i].covered > 0) covered_starts.push_back(i);
  }
  if (starts.empty()) throw base::core::InputError("crowd_sim scenario", std::string("no open ground for a ") + label_of(cls));

  for (int attempt = 0; attempt < 50; ++attempt) {
    const bool use_covered = !covered_starts.empty() && uniform(rng, 0, 1) < prefer_covered;
    const auto& pool = use_covered ? covered_starts : starts;
    const std::size_t si = std::uniform_int_distribution<std::size_t>(0, pool.size() - 1)(rng);
    std::vector<Eigen::Vector3d> dense{grid.points[pool[si]].p_W_m};
    std::vector<std::size_t> waypoint_at{0};  // index into dense of each waypoint
    double heading = uniform(rng, -std::numbers::pi, std::numbers::pi);
    double length = 0.0;
    bool stuck = false;
    for (int guard = 0; length < length_m && guard < 5000; ++guard) {
      const Eigen::Vector2d cur = dense.back().head<2>();
      std::vector<std::vector<Eigen::Vector3d>> valid, valid_covered;
      std::vector<double> headings, headings_covered;
      for (int k = 0; k < 12; ++k) {
        const double h = k < 8 ? heading + gauss(rng, turn_sigma_deg * kDeg) : uniform(rng, -std::numbers::pi, std::numbers::pi);
        const double step = uniform(rng, step_lo, step_hi);
        const Eigen::Vector2d next = cur + step * Eigen::Vector2d(std::cos(h), std::sin(h));
        if (next.norm() > grid.radius_m) continue;
        auto seg = walk_segment(world, cur, next, clearance, max_slope);
        if (seg.size() < 2) continue;
        const GridPoint* gp = grid.at(next);
        if (gp != nullptr && gp->covered > 0) {
          valid_covered.push_back(std::move(seg));
          headings_covered.push_back(h);
        } else {
          valid.push_back(std::move(seg));
          headings.push_back(h);
        }
      }
      std::vector<Eigen::Vector3d> chosen;
      if (!valid_covered.empty() && (valid.empty() || uniform(rng, 0, 1) < prefer_covered)) {
        const std::size_t c = std::uniform_int_distribution<std::size_t>(0, valid_covered.size() - 1)(rng);
        chosen = std::move(valid_covered[c]);
        heading = headings_covered[c];
      } else if (!valid.empty()) {
        const std::size_t c = std::uniform_int_distribution<std::size_t>(0, valid.size() - 1)(rng);
        chosen = std::move(valid[c]);
        heading = headings[c];
      } else if (waypoint_at.size() >= 2) {
        // A dead end: walk back to the previous waypoint (known to be open) and turn round.
        const std::size_t from = waypoint_at[waypoint_at.size() - 2];
        for (std::size_t i = dense.size() - 1; i-- > from;) chosen.push_back(dense[i]);
        chosen.insert(chosen.begin(), dense.back());
        heading += std::numbers::pi;
      } else {
        stuck = true;
        break;
      }
      for (std::size_t i = 1; i < chosen.size(); ++i) {
        length += (chosen[i].head<2>() - dense.back().head<2>()).norm();
        dense.push_back(chosen[i]);
      }
      waypoint_at.push_back(dense.size() - 1);
    }
    if (stuck || length < length_m) continue;
    std::vector<PathPoint> path;
    path.reserve(dense.size());
    double s = 0.0;
    for (std::size_t i = 0; i < dense.size(); ++i) {
      if (i > 0) s += (dense[i].head<2>() - dense[i - 1].head<2>()).norm();
      path.push_back(PathPoint{dense[i], s});
    }
    return path;
  }
  throw base::core::InputError("crowd_sim scenario", std::string("no open path long enough for a ") + label_of(cls));
}

} // namespace

std::optional<double> ground_height_m(const world::raycast::WorldRaycaster& world, double x_m, double y_m) {
  if (world.stats().triangles == 0 || !std::isfinite(x_m) || !std::isfinite(y_m)) return std::nullopt;
  const double top = world.bounds_max_m().z() + 50.0;
  const auto hit = world.cast(Eigen::Vector3d(x_m, y_m, top), Eigen::Vector3d(0, 0, -1));
  if (!hit || hit->kind != world::raycast::SurfaceKind::terrain) return std::nullopt;
  return hit->point_W_m.z();
}

const char* label_of(ObjectClass cls) { return cls == ObjectClass::car ? "car" : "person"; }
const char* to_string(CameraKind kind) { return kind == CameraKind::phone ? "phone" : "fixed"; }

ObjectState SimObject::state_at(double t_s) const {
  ObjectState st;
  if (path.empty()) return st;
  if (path.size() == 1) {
    st.foot_W_m = path.front().p_W_m;
    return st;
  }
  const double s = std::clamp(speed_mps * t_s, 0.0, path.back().s_m);
  auto it = std::upper_bound(path.begin(), path.end(), s, [](double v, const PathPoint& p) { return v < p.s_m; });
  std::size_t i = it == path.begin() ? 0 : static_cast<std::size_t>(it - path.begin()) - 1;
  i = std::min(i, path.size() - 2);
  const PathPoint& a = path[i];
  const PathPoint& b = path[i + 1];
  const double ds = b.s_m - a.s_m;
  const double f = ds > 0 ? std::clamp((s - a.s_m) / ds, 0.0, 1.0) : 0.0;
  st.foot_W_m = a.p_W_m + f * (b.p_W_m - a.p_W_m);
  const Eigen::Vector2d d = (b.p_W_m - a.p_W_m).head<2>();
  if (d.norm() > 1e-9) st.heading_W = d.normalized();
  return st;
}

world::camera::CameraPose SimCamera::true_pose_at(double t_s) const {
  if (kind == CameraKind::fixed || !carrier) return fixed_pose_W_C;
  const ObjectState st = carrier->state_at(t_s);
  const double sway = sway_amplitude_rad * std::sin(2.0 * std::numbers::pi * t_s / sway_period_s);
  return pose_from_bearing(st.foot_W_m + Eigen::Vector3d(0, 0, mount_height_m), bearing_deg(st.heading_W) + sway / kDeg,
                           pitch_rad / kDeg);
}

Eigen::Matrix<double, 6, 6> SimCamera::reported_covariance() const {
  Eigen::Matrix<double, 6, 6> c = Eigen::Matrix<double, 6, 6>::Zero();
  for (int i = 0; i < 3; ++i) {
    c(i, i) = rotation_sigma_rad * rotation_sigma_rad;
    c(i + 3, i + 3) = position_sigma_m * position_sigma_m;
  }
  return c;
}

Scenario make_scenario(const world::raycast::WorldRaycaster& world, const ScenarioOptions& o) {
  if (o.people < 0 || o.cars < 0 || o.fixed_cameras < 0 || o.phones < 0 || !(o.duration_s > 0) ||
      !(o.area_radius_m > 10) || o.fixed_rates_hz.empty() || !(o.phone_rate_hz > 0) || o.width_px <= 0 ||
      o.height_px <= 0)
    throw std::invalid_argument("crowd_sim: scenario options out of range");
  for (double r : o.fixed_rates_hz)
    if (!(r > 0)) throw std::invalid_argument("crowd_sim: fixed_rates_hz must be > 0");

  std::mt19937_64 rng(o.seed);
  Scenario sc;
  sc.options = o;
  Grid grid = walkable_grid(world, o.area_radius_m, 1.5);
  sc.walkable_points = grid.points.size();
  if (grid.points.size() < 20)
    throw base::core::InputError("crowd_sim scenario", "only " + std::to_string(grid.points.size()) +
                                                " open-ground points within " + std::to_string(o.area_radius_m) + " m");

  const world::camera::CameraIntrinsics K = world::camera::CameraIntrinsics::from_hfov(o.width_px, o.height_px, o.hfov_deg);
  const DetectorErrorModel geometry_model;  // visibility rules only
  const SimObject probe = nominal_person();
  constexpr double kCoverMinBoxPx = 20.0;   // a person seen this tall counts as covered
  constexpr double kCoverMaxRangeM = 60.0;

  // Fixed cameras: each chosen among random pole positions and 24 headings to see the most open
  // ground not yet covered (already covered ground counts 0.4, so views overlap somewhat).
  int next_id = 0;
  for (int c = 0; c < o.fixed_cameras; ++c) {
    const double pole = uniform(rng, o.pole_min_m, o.pole_max_m);
    const double tilt = uniform(rng, o.tilt_min_deg, o.tilt_max_deg);
    double best_score = -1;
    world::camera::CameraPose best_pose;
    for (int cand = 0; cand < 40; ++cand) {
      const std::size_t gi = std::uniform_int_distribution<std::size_t>(0, grid.points.size() - 1)(rng);
      const Eigen::Vector3d centre = grid.points[gi].p_W_m + Eigen::Vector3d(0, 0, pole);
      bool too_close = false;
      for (const SimCamera& other : sc.cameras)
        if ((other.fixed_pose_W_C.p_W_m - centre).head<2>().norm() < 25.0) too_close = true;
      if (too_close) continue;
      // Visible ground points (occlusion does not depend on the heading).
      std::vector<std::size_t> seen;
      for (std::size_t i = 0; i < grid.points.size(); ++i) {
        const Eigen::Vector3d mid = grid.points[i].p_W_m + Eigen::Vector3d(0, 0, probe.height_m / 2);
        const double range = (mid - centre).norm();
        if (range > kCoverMaxRangeM || range < 2.0) continue;
        if (world.occluded(centre, mid, geometry_model.occlusion_end_tolerance_m)) continue;
        seen.push_back(i);
      }
      for (int yaw_i = 0; yaw_i < 24; ++yaw_i) {
        const world::camera::CameraPose pose = pose_from_bearing(centre, 15.0 * yaw_i, -tilt);
        double score = 0;
        for (std::size_t i : seen) {
          const Eigen::Vector3d foot = grid.points[i].p_W_m;
          const auto f = K.project(pose.to_camera(foot));
          const auto h = K.project(pose.to_camera(foot + Eigen::Vector3d(0, 0, probe.height_m)));
          if (!f || !h) continue;
          if (f->x() < 0 || f->x() >= K.width_px || f->y() < 0 || f->y() >= K.height_px) continue;
          if (h->x() < 0 || h->x() >= K.width_px || h->y() < 0 || h->y() >= K.height_px) continue;
          if (f->y() - h->y() < kCoverMinBoxPx) continue;
          score += grid.points[i].covered > 0 ? 0.4 : 1.0;
        }
        if (score > best_score) {
          best_score = score;
          best_pose = pose;
        }
      }
    }
    if (best_score <= 0) throw base::core::InputError("crowd_sim scenario", "no pole position sees open ground");
    SimCamera cam;
    cam.id = next_id++;
    cam.name = "fixed" + std::to_string(c + 1);
    cam.kind = CameraKind::fixed;
    cam.intrinsics = K;
    cam.rate_hz = o.fixed_rates_hz[static_cast<std::size_t>(c) % o.fixed_rates_hz.size()];
    cam.phase_s = uniform(rng, 0.0, 1.0 / cam.rate_hz);
    cam.rotation_sigma_rad = o.fixed_rotation_sigma_deg * kDeg;
    cam.position_sigma_m = o.fixed_position_sigma_m;
    cam.fixed_pose_W_C = best_pose;
    // Mark what it covers.
    for (GridPoint& gp : grid.points) {
      SimObject p = probe;
      ObjectState st;
      st.foot_W_m = gp.p_W_m;
      const Visibility v = object_visibility(p, st, cam, best_pose, world, geometry_model);
      if (v.detectable && v.box.h_px >= kCoverMinBoxPx) gp.covered += 1;
    }
    sc.cameras.push_back(std::move(cam));
  }
  for (const GridPoint& gp : grid.points) sc.covered_points += gp.covered > 0 ? 1 : 0;

  const double prefer = sc.covered_points > 0 ? o.prefer_covered_fraction : 0.0;
  for (int c = 0; c < o.phones; ++c) {
    SimCamera cam;
    cam.id = next_id++;
    cam.name = "phone" + std::to_string(c + 1);
    cam.kind = CameraKind::phone;
    cam.intrinsics = K;
    cam.rate_hz = o.phone_rate_hz;
    cam.phase_s = uniform(rng, 0.0, 1.0 / cam.rate_hz);
    cam.rotation_sigma_rad = o.phone_rotation_sigma_deg * kDeg;
    cam.position_sigma_m = o.phone_position_sigma_m;
    SimObject carrier = nominal_person();
    carrier.id = -1;
    carrier.speed_mps = 1.2;
    carrier.path = random_walk(world, grid, rng, ObjectClass::person, carrier.speed_mps * o.duration_s + 5.0, prefer);
    cam.carrier = std::move(carrier);
    cam.mount_height_m = 1.5;
    cam.pitch_rad = -8.0 * kDeg;
    cam.sway_amplitude_rad = 15.0 * kDeg;
    cam.sway_period_s = 7.0;
    sc.cameras.push_back(std::move(cam));
  }

  const int total = o.people + o.cars;
  for (int i = 0; i < total; ++i) {
    SimObject ob;
    ob.id = i;
    if (i < o.people) {
      ob.cls = ObjectClass::person;
      ob.speed_mps = uniform(rng, o.person_speed_min_mps, o.person_speed_max_mps);
      ob.height_m = uniform(rng, o.person_height_min_m, o.person_height_max_m);
      ob.width_m = ob.length_m = o.person_width_m;
    } else {
      ob.cls = ObjectClass::car;
      ob.speed_mps = uniform(rng, o.car_speed_min_mps, o.car_speed_max_mps);
      ob.height_m = o.car_height_m;
      ob.width_m = o.car_width_m;
      ob.length_m = o.car_length_m;
    }
    ob.appearance = random_appearance(rng, o.appearance_dims);
    ob.path = random_walk(world, grid, rng, ob.cls, ob.speed_mps * o.duration_s + 5.0, prefer);
    sc.objects.push_back(std::move(ob));
  }
  return sc;
}

Visibility object_visibility(const SimObject& object, const ObjectState& state, const SimCamera& camera,
                             const world::camera::CameraPose& pose, const world::raycast::WorldRaycaster& world,
                             const DetectorErrorModel& model) {
  Visibility v;
  const world::camera::CameraIntrinsics& K = camera.intrinsics;
  const Eigen::Vector3d foot = state.foot_W_m;
  const Eigen::Vector3d up(0, 0, object.height_m);
  auto inside = [&](const Eigen::Vector2d& px) {
    return px.x() >= 0 && px.x() < K.width_px && px.y() >= 0 && px.y() < K.height_px;
  };
  const Eigen::Vector3d foot_C = pose.to_camera(foot);
  const Eigen::Vector3d head_C = pose.to_camera(foot + up);
  if (foot_C.z() <= 0.1 || head_C.z() <= 0.1) return v;
  const auto fpx = K.project(foot_C);
  const auto hpx = K.project(head_C);
  if (!fpx || !hpx || !inside(*fpx) || !inside(*hpx)) return v;
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  auto extend = [&](const Eigen::Vector3d& c_W) {
    const Eigen::Vector3d c_C = pose.to_camera(c_W);
    if (c_C.z() <= 0.1) return false;
    const auto px = K.project(c_C);
    if (!px) return false;
    x0 = std::min(x0, px->x());
    x1 = std::max(x1, px->x());
    y0 = std::min(y0, px->y());
    y1 = std::max(y1, px->y());
    return true;
  };
  if (object.cls == ObjectClass::person) {
    // Upright and round: the feet are under the centre, so the box spans the foot and the head
    // vertically and the person's width across the line of sight.
    Eigen::Vector2d sight = (foot - pose.p_W_m).head<2>();
    sight = sight.norm() > 1e-9 ? sight.normalized() : Eigen::Vector2d::UnitY();
    const Eigen::Vector2d across = Eigen::Vector2d(-sight.y(), sight.x()) * (object.width_m / 2);
    for (int b = -1; b <= 1; b += 2) {
      for (int top = 0; top <= 1; ++top) {
        const Eigen::Vector2d xy = foot.head<2>() + b * across;
        if (!extend(Eigen::Vector3d(xy.x(), xy.y(), foot.z() + top * object.height_m))) return v;
      }
    }
  } else {
    // A car is its 3D box (8 corners): the box's bottom is its nearest bottom edge.
    const Eigen::Vector2d along = state.heading_W * (object.length_m / 2);
    const Eigen::Vector2d across = Eigen::Vector2d(-state.heading_W.y(), state.heading_W.x()) * (object.width_m / 2);
    for (int a = -1; a <= 1; a += 2) {
      for (int b = -1; b <= 1; b += 2) {
        for (int top = 0; top <= 1; ++top) {
          const Eigen::Vector2d xy = foot.head<2>() + a * along + b * across;
          if (!extend(Eigen::Vector3d(xy.x(), xy.y(), foot.z() + top * object.height_m))) return v;
        }
      }
    }
  }
  x0 = std::clamp(x0, 0.0, static_cast<double>(K.width_px));
  x1 = std::clamp(x1, 0.0, static_cast<double>(K.width_px));
  y0 = std::clamp(y0, 0.0, static_cast<double>(K.height_px));
  y1 = std::clamp(y1, 0.0, static_cast<double>(K.height_px));
  v.in_view = true;
  v.box = perception::detect::BoxPx{x0, y0, x1 - x0, y1 - y0};
  v.occluded = world.occluded(pose.p_W_m, foot + 0.5 * up, model.occlusion_end_tolerance_m);
  v.detectable = !v.occluded && v.box.h_px >= model.min_box_height_px;
  return v;
}

} // namespace ave::fusion::crowd_sim
