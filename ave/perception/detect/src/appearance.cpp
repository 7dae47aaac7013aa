#include "ave/perception/detect/appearance.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

namespace ave::perception::detect {
namespace {

constexpr int hue_bins = 8, sat_bins = 4, val_bins = 8;
constexpr int hs_size = hue_bins * sat_bins;
constexpr int part_size = hs_size + val_bins;
static_assert(2 * part_size == appearance_descriptor_size);

// Linear soft assignment of `pos` (in bin units, bin centres at 0.5, 1.5, ...) to the two
// nearest of `n` bins; wrap for the circular hue.
struct Soft {
  int lo, hi;
  float w_lo, w_hi;
};
Soft soft_bin(float pos, int n, bool wrap) {
  const float p = pos - 0.5f;
  const float f = std::floor(p);
  const float frac = p - f;
  int lo = static_cast<int>(f), hi = lo + 1;
  if (wrap) {
    lo = (lo % n + n) % n;
    hi = hi % n;
  } else {
    lo = std::clamp(lo, 0, n - 1);
    hi = std::clamp(hi, 0, n - 1);
  }
  return {lo, hi, 1.0f - frac, frac};
}

// Adds one body part's histograms (rows [y0, y1) of `hsv`, a crop whose column c has weight
// col_weight[c]) to out[offset ...], as sqrt of the sum-normalised histograms.
void add_part(const cv::Mat& hsv, int y0, int y1, const std::vector<float>& col_weight, float* out) {
  std::array<double, hs_size> hs{};
  std::array<double, val_bins> v{};
  for (int y = y0; y < y1; ++y) {
    const auto* px = hsv.ptr<cv::Vec3b>(y);
    for (int x = 0; x < hsv.cols; ++x) {
      const float w = col_weight[static_cast<std::size_t>(x)];
      const Soft h = soft_bin(px[x][0] * (hue_bins / 180.0f), hue_bins, true);  // OpenCV hue is 0..179
      const Soft s = soft_bin(px[x][1] * (sat_bins / 256.0f), sat_bins, false);
      const Soft l = soft_bin(px[x][2] * (val_bins / 256.0f), val_bins, false);
      hs[static_cast<std::size_t>(h.lo * sat_bins + s.lo)] += w * h.w_lo * s.w_lo;
      hs[static_cast<std::size_t>(h.lo * sat_bins + s.hi)] += w * h.w_lo * s.w_hi;
      hs[static_cast<std::size_t>(h.hi * sat_bins + s.lo)] += w * h.w_hi * s.w_lo;
      hs[static_cast<std::size_t>(h.hi * sat_bins + s.hi)] += w * h.w_hi * s.w_hi;
      v[static_cast<std::size_t>(l.lo)] += w * l.w_lo;
      v[static_cast<std::size_t>(l.hi)] += w * l.w_hi;
    }
  }
  double hs_sum = 0, v_sum = 0;
  for (double x : hs) hs_sum += x;
  for (double x : v) v_sum += x;
  if (hs_sum <= 0 || v_sum <= 0) return;  // no pixels: the part stays zero
  for (int i = 0; i < hs_size; ++i) out[i] = static_cast<float>(std::sqrt(hs[static_cast<std::size_t>(i)] / hs_sum));
  for (int i = 0; i < val_bins; ++i) out[hs_size + i] = static_cast<float>(std::sqrt(v[static_cast<std::size_t>(i)] / v_sum));
}

} // namespace

std::vector<float> appearance_descriptor(const cv::Mat& bgr, const BoxPx& box) {
  if (bgr.empty()) throw base::core::InputError("image", "empty image");
  if (bgr.type() != CV_8UC3) throw base::core::InputError("image", fmt::format("unsupported pixel type {} (expected 8-bit BGR)", bgr.type()));
  std::vector<float> d(static_cast<std::size_t>(appearance_descriptor_size), 0.0f);
  if (!(box.w_px > 0 && box.h_px > 0)) return d;

  // The shrunk box: central 60 % of the width, 10 %..95 % of the height, split at half height.
  const double x0 = box.x_px + 0.2 * box.w_px, x1 = box.x_px + 0.8 * box.w_px;
  const double y0 = box.y_px + 0.10 * box.h_px, y1 = box.y_px + 0.95 * box.h_px, ym = box.y_px + 0.5 * box.h_px;
  const int cx0 = std::clamp(static_cast<int>(std::floor(x0)), 0, bgr.cols), cx1 = std::clamp(static_cast<int>(std::ceil(x1)), 0, bgr.cols);
  const int cy0 = std::clamp(static_cast<int>(std::floor(y0)), 0, bgr.rows), cy1 = std::clamp(static_cast<int>(std::ceil(y1)), 0, bgr.rows);
  if (cx1 <= cx0 || cy1 <= cy0) return d;
  cv::Mat hsv;
  cv::cvtColor(bgr(cv::Rect(cx0, cy0, cx1 - cx0, cy1 - cy0)), hsv, cv::COLOR_BGR2HSV);

  // Horizontal Gaussian (sigma = 20 % of the box width) around the box centre.
  std::vector<float> col_weight(static_cast<std::size_t>(hsv.cols));
  const double centre = box.x_px + 0.5 * box.w_px, sigma = 0.2 * box.w_px;
  for (int x = 0; x < hsv.cols; ++x) {
    const double u = (cx0 + x + 0.5 - centre) / sigma;
    col_weight[static_cast<std::size_t>(x)] = static_cast<float>(std::exp(-0.5 * u * u));
  }
  const int split = std::clamp(static_cast<int>(std::lround(ym)) - cy0, 0, hsv.rows);
  add_part(hsv, 0, split, col_weight, d.data());
  add_part(hsv, split, hsv.rows, col_weight, d.data() + part_size);

  double norm = 0;
  for (float x : d) norm += static_cast<double>(x) * x;
  if (norm > 0)
    for (auto& x : d) x = static_cast<float>(x / std::sqrt(norm));
  return d;
}

double appearance_distance(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.size() != b.size())
    throw std::invalid_argument(fmt::format("appearance_distance: descriptors of {} and {} values", a.size(), b.size()));
  double dot = 0, na = 0, nb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    dot += static_cast<double>(a[i]) * b[i];
    na += static_cast<double>(a[i]) * a[i];
    nb += static_cast<double>(b[i]) * b[i];
  }
  if (na <= 0 || nb <= 0) return 1.0;
  return std::clamp(1.0 - dot / std::sqrt(na * nb), 0.0, 1.0);
}

} // namespace ave::perception::detect
