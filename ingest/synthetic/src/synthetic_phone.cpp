#include "ingest/synthetic/synthetic_phone.hpp"

#include "fusion/navigation/frame_pose.hpp"
#include "fusion/sim/simulator.hpp"

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace ave::ingest::synthetic {

namespace {
struct Arrival {
  std::int64_t host_ns;
  int stream;
  std::size_t index;
};
} // namespace

SyntheticPhoneLog simulate_phone(const SyntheticPhoneOptions& o, const SyntheticFrameRenderer& render) {
  if (!(o.duration_s > 0 && o.duration_s <= 3600)) throw std::invalid_argument("synthetic phone: duration_s must be in (0, 3600]");
  if (!(o.photo_interval_s > 0)) throw std::invalid_argument("synthetic phone: photo_interval_s must be > 0");
  if (!(o.convergence_s >= 0)) throw std::invalid_argument("synthetic phone: convergence_s must be >= 0");
  if (o.photo_width_px <= 0 || o.photo_height_px <= 0 || o.photo_width_px > 8192 || o.photo_height_px > 8192)
    throw std::invalid_argument("synthetic phone: photo size must be in 1..8192");
  if (!(o.photo_hfov_deg > 0 && o.photo_hfov_deg <= 179)) throw std::invalid_argument("synthetic phone: photo_hfov_deg must be in (0, 179]");
  if (!render) throw std::invalid_argument("synthetic phone: no frame renderer");

  fusion::sim::SimOptions so;
  so.scenario = o.scenario;
  so.duration_s = o.duration_s;
  so.seed = o.seed;
  so.anchor = o.anchor;
  so.start_W_m = o.start_W_m;
  // The phone OS's calibrated magnetometer (TYPE_MAGNETIC_FIELD), as a field app would send.
  so.mag.hard_iron_sigma_uT = 0.0;
  so.mag.soft_iron_diagonal_sigma = 0.0;
  so.mag.soft_iron_off_diagonal_sigma = 0.0;
  const fusion::sim::SimLog log = fusion::sim::simulate(so);

  SyntheticPhoneLog out;
  out.device = o.device.empty() ? fmt::format("sim-{}", o.seed) : o.device;
  out.host_epoch_ns = log.params.host_epoch_ns;
  out.utc_ns_at_host_epoch = o.start_utc_ns;
  out.intrinsics = world::camera::CameraIntrinsics::from_hfov(o.photo_width_px, o.photo_height_px, o.photo_hfov_deg);
  const auto extrinsics = fusion::navigation::CameraExtrinsics::android(fusion::navigation::CameraFacing::back, fusion::navigation::ScreenRotation::rotation_0);

  std::vector<bool> photo(log.frames.size(), false);
  double next_photo_s = o.convergence_s;
  for (std::size_t i = 0; i < log.frames.size(); ++i) {
    const double t_s = static_cast<double>(log.frame_true_mid_ns[i]) / 1e9;
    if (t_s >= next_photo_s) {
      photo[i] = true;
      next_photo_s += o.photo_interval_s;
    }
  }
  std::vector<Arrival> arrivals;
  arrivals.reserve(log.gyro.size() * 2 + log.mag.size() + log.gnss.size() + log.frames.size());
  for (std::size_t i = 0; i < log.gyro.size(); ++i) arrivals.push_back({log.gyro[i].t.host_ns, 0, i});
  for (std::size_t i = 0; i < log.accel.size(); ++i) arrivals.push_back({log.accel[i].t.host_ns, 1, i});
  for (std::size_t i = 0; i < log.mag.size(); ++i) arrivals.push_back({log.mag[i].t.host_ns, 2, i});
  for (std::size_t i = 0; i < log.gnss.size(); ++i) arrivals.push_back({log.gnss[i].t.host_ns, 3, i});
  for (std::size_t i = 0; i < log.frames.size(); ++i)
    if (photo[i]) arrivals.push_back({log.frames[i].exposure_start.host_ns, 4, i});
  std::stable_sort(arrivals.begin(), arrivals.end(), [](const Arrival& a, const Arrival& b) {
    return a.host_ns != b.host_ns ? a.host_ns < b.host_ns : a.stream < b.stream;
  });

  base::core::DeviceHello hello;
  hello.t.host_ns = arrivals.empty() ? log.params.host_epoch_ns : arrivals.front().host_ns;
  hello.kind = "phone";
  hello.make = "AVE";
  hello.model = "simulated phone";
  hello.serial = out.device;
  hello.platform = "android";
  hello.config_json = fmt::format(R"({{"camera":"back","screen_rotation":0,"seed":{}}})", o.seed);
  out.messages.push_back({out.device, hello});

  for (const Arrival& a : arrivals) {
    switch (a.stream) {
      case 0: out.messages.push_back({out.device, log.gyro[a.index]}); break;
      case 1: out.messages.push_back({out.device, log.accel[a.index]}); break;
      case 2: out.messages.push_back({out.device, log.mag[a.index]}); break;
      case 3: out.messages.push_back({out.device, log.gnss[a.index]}); break;
      default: {
        const fusion::sim::TruthSample truth = log.frame_truth(a.index);
        world::camera::CameraPose pose;
        pose.q_W_C = Eigen::Quaterniond(truth.q_W_B.toRotationMatrix() * extrinsics.R_B_C).normalized();
        pose.p_W_m = truth.p_W_m + truth.q_W_B * extrinsics.t_B_C_m;
        base::core::CameraFrame f;
        f.timing = log.frames[a.index];
        f.width_px = out.intrinsics.width_px;
        f.height_px = out.intrinsics.height_px;
        f.fx_px = out.intrinsics.fx_px;
        f.fy_px = out.intrinsics.fy_px;
        f.cx_px = out.intrinsics.cx_px;
        f.cy_px = out.intrinsics.cy_px;
        f.data = render(pose, out.intrinsics);
        f.encoding = (f.data.size() > 4 && f.data[0] == 0x89) ? "png" : "jpeg";
        out.truth.push_back({f.timing.frame_id, pose});
        out.messages.push_back({out.device, std::move(f)});
        break;
      }
    }
  }
  return out;
}

std::vector<std::uint8_t> pattern_jpeg(const world::camera::CameraPose& pose, const world::camera::CameraIntrinsics& k) {
  const int w = std::clamp(k.width_px, 8, 4096), h = std::clamp(k.height_px, 8, 4096);
  cv::Mat img(h, w, CV_8UC3);
  const Eigen::Vector3d p = pose.p_W_m;
  const Eigen::Vector4d q = pose.q_W_C.coeffs();
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int band = (y * 7) / h;  // 7 bands: the pose's 3 + 4 numbers as colours
      const double v = band < 3 ? p[band] : q[band - 3] * 100.0;
      const auto c = static_cast<std::uint8_t>(static_cast<int>(std::floor(std::abs(v) * 10.0)) % 256);
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(c, static_cast<std::uint8_t>((x * 255) / w), static_cast<std::uint8_t>(255 - c));
    }
  std::vector<std::uint8_t> jpeg;
  if (!cv::imencode(".jpg", img, jpeg, {cv::IMWRITE_JPEG_QUALITY, 85})) throw std::runtime_error("pattern_jpeg: cannot encode");
  return jpeg;
}

} // namespace ave::ingest::synthetic
