#include "fusion/crowd_sim/crowd_sim.hpp"
#include "random_draws.hpp"

#include "ave/base/core/so3.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <random>

namespace ave::fusion::crowd_sim {
namespace {


std::vector<float> noisy(const std::vector<float>& base, double sigma, std::mt19937_64& rng) {
  std::vector<float> v(base.size());
  double n2 = 0;
  for (std::size_t i = 0; i < base.size(); ++i) {
    const double x = std::max(0.0, static_cast<double>(base[i]) + gauss_or_zero(rng, sigma));
    v[i] = static_cast<float>(x);
    n2 += x * x;
  }
  if (n2 <= 0) return base;
  const double inv = 1.0 / std::sqrt(n2);
  for (float& x : v) x = static_cast<float>(static_cast<double>(x) * inv);
  return v;
}

std::vector<float> fresh_appearance(std::size_t dims, std::mt19937_64& rng) {
  std::vector<float> v(std::max<std::size_t>(dims, 1), 0.0F);
  double n2 = 0;
  for (float& x : v) {
    const double g = std::max(0.0, gauss_or_zero(rng, 1.0));
    x = static_cast<float>(g);
    n2 += g * g;
  }
  if (n2 <= 0) {
    v[0] = 1.0F;
    return v;
  }
  const double inv = 1.0 / std::sqrt(n2);
  for (float& x : v) x = static_cast<float>(static_cast<double>(x) * inv);
  return v;
}

perception::detect::BoxPx clip(const perception::detect::BoxPx& b, int w, int h) {
  const double x0 = std::clamp(b.x_px, 0.0, static_cast<double>(w));
  const double y0 = std::clamp(b.y_px, 0.0, static_cast<double>(h));
  const double x1 = std::clamp(b.right_px(), 0.0, static_cast<double>(w));
  const double y1 = std::clamp(b.bottom_px(), 0.0, static_cast<double>(h));
  return perception::detect::BoxPx{x0, y0, std::max(0.0, x1 - x0), std::max(0.0, y1 - y0)};
}

// Per camera: its own random stream (so one camera's draws never shift another's) and its pose
// error state.
struct CameraState {
  std::mt19937_64 rng;
  Eigen::Matrix<double, 6, 1> xi = Eigen::Matrix<double, 6, 1>::Zero();  // [δθ_C, δp_W]
  double last_t_s = 0.0;
  bool started = false;
};

std::mt19937_64 camera_rng(std::uint64_t seed, int camera) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(camera), 0x5EEDU};
  return std::mt19937_64(seq);
}

void advance_pose_error(const SimCamera& cam, CameraState& st, double t_s, double tau_s) {
  auto draw = [&](double a) {
    for (int i = 0; i < 6; ++i) {
      const double sigma = i < 3 ? cam.rotation_sigma_rad : cam.position_sigma_m;
      st.xi(i) = a * st.xi(i) + std::sqrt(std::max(0.0, 1.0 - a * a)) * gauss_or_zero(st.rng, sigma);
    }
  };
  if (!st.started) {
    draw(0.0);  // stationary start
    st.started = true;
  } else if (cam.kind == CameraKind::phone) {
    draw(std::exp(-std::max(0.0, t_s - st.last_t_s) / tau_s));
  }  // fixed: one calibration error for the whole run
  st.last_t_s = t_s;
}

} // namespace

Simulation simulate(const Scenario& scenario, const world::raycast::WorldRaycaster& world, const DetectorErrorModel& model,
                    std::uint64_t seed) {
  struct Slot {
    std::int64_t time_ns;
    int camera;
  };
  std::vector<Slot> slots;
  const double duration = scenario.options.duration_s;
  for (std::size_t c = 0; c < scenario.cameras.size(); ++c) {
    const SimCamera& cam = scenario.cameras[c];
    for (int k = 0;; ++k) {
      const double t = cam.phase_s + k / cam.rate_hz;
      if (t >= duration) break;
      slots.push_back(Slot{static_cast<std::int64_t>(std::llround(t * 1e9)), static_cast<int>(c)});
    }
  }
  std::sort(slots.begin(), slots.end(),
            [](const Slot& a, const Slot& b) { return a.time_ns != b.time_ns ? a.time_ns < b.time_ns : a.camera < b.camera; });

  std::vector<CameraState> states;
  for (std::size_t c = 0; c < scenario.cameras.size(); ++c)
  {
    CameraState st;
    st.rng = camera_rng(seed, static_cast<int>(c));
    states.push_back(std::move(st));
  }

  Simulation sim;
  sim.frames.reserve(slots.size());
  for (const Slot& slot : slots) {
    const SimCamera& cam = scenario.cameras[static_cast<std::size_t>(slot.camera)];
    CameraState& st = states[static_cast<std::size_t>(slot.camera)];
    std::mt19937_64& rng = st.rng;
    const double t_s = static_cast<double>(slot.time_ns) * 1e-9;
    SimFrame f;
    f.camera = slot.camera;
    f.time_ns = slot.time_ns;
    f.true_pose_W_C = cam.true_pose_at(t_s);
    advance_pose_error(cam, st, t_s, scenario.options.phone_pose_error_tau_s);
    // R_true = R_est · Exp(δθ), p_true = p_est + δp.
    f.estimated_pose_W_C.q_W_C =
        (f.true_pose_W_C.q_W_C * base::core::so3_exp_quaternion(st.xi.head<3>()).conjugate()).normalized();
    f.estimated_pose_W_C.p_W_m = f.true_pose_W_C.p_W_m - st.xi.tail<3>();
    f.pose_covariance = cam.reported_covariance();

    const int w = cam.intrinsics.width_px, h = cam.intrinsics.height_px;
    for (const SimObject& ob : scenario.objects) {
      const ObjectState os = ob.state_at(t_s);
      const Visibility v = object_visibility(ob, os, cam, f.true_pose_W_C, world, model);
      if (!v.detectable) continue;
      const bool small = v.box.h_px < model.small_box_height_px;
      ++f.detectable;
      f.detectable_small += small ? 1 : 0;
      const double p = small ? model.small_box_detection_probability : model.detection_probability;
      if (uniform(rng, 0.0, 1.0) >= p) continue;
      ++f.detected;
      f.detected_small += small ? 1 : 0;
      const double sigma = model.box_sigma_fraction_of_height * v.box.h_px;
      double x0 = v.box.x_px + gauss_or_zero(rng, sigma), y0 = v.box.y_px + gauss_or_zero(rng, sigma);
      double x1 = v.box.right_px() + gauss_or_zero(rng, sigma), y1 = v.box.bottom_px() + gauss_or_zero(rng, sigma);
      if (x1 < x0) std::swap(x0, x1);
      if (y1 < y0) std::swap(y0, y1);
      SimDetection d;
      d.detection.label = label_of(ob.cls);
      d.detection.class_id = ob.cls == ObjectClass::car ? 2 : 0;  // COCO
      d.detection.confidence = uniform(rng, 0.5, 1.0);
      d.detection.box = clip(perception::detect::BoxPx{x0, y0, std::max(1.0, x1 - x0), std::max(1.0, y1 - y0)}, w, h);
      d.appearance = noisy(ob.appearance, model.appearance_noise_sigma, rng);
      d.truth_object = ob.id;
      d.truth_box = v.box;
      f.detections.push_back(std::move(d));
    }

    f.false_alarms_drawn = model.false_alarms_per_frame > 0
                               ? std::poisson_distribution<int>(model.false_alarms_per_frame)(rng)
                               : 0;
    const std::size_t dims = scenario.objects.empty() ? static_cast<std::size_t>(scenario.options.appearance_dims)
                                                      : scenario.objects.front().appearance.size();
    for (int k = 0; k < f.false_alarms_drawn; ++k) {
      const bool person = uniform(rng, 0.0, 1.0) < model.false_alarm_person_fraction;
      const double height_m = person ? 1.7 : 1.5;
      for (int attempt = 0; attempt < model.false_alarm_tries; ++attempt) {
        const Eigen::Vector2d px(uniform(rng, 0.0, w), uniform(rng, 0.0, h));
        const double aspect = person ? 0.4 : uniform(rng, 1.5, 3.0);
        const Eigen::Vector3d dir = f.true_pose_W_C.q_W_C * cam.intrinsics.unproject(px);
        const auto hit = world.cast(f.true_pose_W_C.p_W_m, dir, model.false_alarm_max_range_m);
        if (!hit || hit->kind != world::raycast::SurfaceKind::terrain) continue;
        const auto head = cam.intrinsics.project(f.true_pose_W_C.to_camera(hit->point_W_m + Eigen::Vector3d(0, 0, height_m)));
        if (!head) continue;
        const double box_h = px.y() - head->y();
        if (box_h < model.min_box_height_px) continue;
        const double box_w = aspect * box_h;
        SimDetection d;
        d.detection.label = person ? "person" : "car";
        d.detection.class_id = person ? 0 : 2;
        d.detection.confidence = uniform(rng, 0.3, 0.8);
        d.detection.box = clip(perception::detect::BoxPx{px.x() - box_w / 2, px.y() - box_h, box_w, box_h}, w, h);
        d.appearance = fresh_appearance(dims, rng);
        d.truth_object = -1;
        f.detections.push_back(std::move(d));
        ++f.false_alarms_emitted;
        break;
      }
    }
    sim.frames.push_back(std::move(f));
  }
  return sim;
}

} // namespace ave::fusion::crowd_sim
