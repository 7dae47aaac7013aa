// W -> WGS84 for exported points, and the error and motion figures both formats write.
#include "ingest/track_export/track_export.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/geo/geoid.hpp"
#include "ave/base/geo/world_frame.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace ave::ingest::track_export {
namespace {

struct Horizontal {
  double major_var = 0, minor_var = 0;  // eigenvalues of the x, y block, major >= minor >= 0
};

std::optional<Horizontal> horizontal_eigen(const std::array<double, 9>& c) {
  const double a = c[0], d = c[4], b = 0.5 * (c[1] + c[3]);
  if (!std::isfinite(a) || !std::isfinite(b) || !std::isfinite(d)) return std::nullopt;
  const double mean = 0.5 * (a + d);
  const double radius = std::hypot(0.5 * (a - d), b);
  Horizontal h{mean + radius, mean - radius};
  // Round-off may leave a semi-definite block slightly negative; anything more is not a covariance.
  const double tol = 1e-9 * std::max(std::abs(h.major_var), 1e-12);
  if (h.minor_var < -tol || h.major_var < 0) return std::nullopt;
  h.minor_var = std::max(h.minor_var, 0.0);
  return h;
}

// P(|x| <= r) for x ~ N(0, diag(major, minor)) and its derivative in r. In whitened coordinates
// the disc becomes an ellipse whose radius along direction φ is r / sqrt(s(φ)), s = major cos²φ +
// minor sin²φ, so P = 1 - (1/2π) ∫ exp(-r² / (2 s(φ))) dφ. The integrand is smooth and periodic
// (even when minor = 0), so the midpoint rule over a quarter period converges very fast.
void disc_probability(const Horizontal& h, double r, double& p, double& dp_dr) {
  constexpr int n = 256;
  constexpr double step = 0.5 * std::numbers::pi / n;
  double sum = 0, dsum = 0;
  for (int k = 0; k < n; ++k) {
    const double phi = (k + 0.5) * step;
    const double cs = std::cos(phi), sn = std::sin(phi);
    const double s = h.major_var * cs * cs + h.minor_var * sn * sn;
    if (s <= 0) continue;  // the direction has no spread: no probability outside any r > 0
    const double e = std::exp(-r * r / (2 * s));
    sum += e;
    dsum += e * r / s;
  }
  p = 1.0 - sum * step * 2.0 / std::numbers::pi;
  dp_dr = dsum * step * 2.0 / std::numbers::pi;
}

} // namespace

Geolocator::Geolocator(const ExportData& data, const base::geo::Egm96Geoid* geoid) : source_(data.source), geoid_(geoid) {
  for (const auto& w : data.worlds) {
    try {
      frames_.emplace(w.id, base::geo::WorldFrame(base::geo::Geodetic{w.anchor_lat_deg, w.anchor_lon_deg},
                                            base::geo::UtmZone{w.utm_zone, w.northern}));
    } catch (const std::invalid_argument& e) {
      throw base::core::InputError(fmt::format("{}: world {} \"{}\"", source_, w.id, w.name),
                       fmt::format("cannot make its frame W: {}", e.what()));
    }
  }
}

GeoPosition Geolocator::locate(const TrackPoint& point) const {
  const auto it = frames_.find(point.world_id);
  if (it == frames_.end())
    throw base::core::InputError(fmt::format("{}: track point {}", source_, point.id), fmt::format("world {} is unknown", point.world_id));
  const auto& p = point.p_W_m;
  if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
    throw base::core::InputError(fmt::format("{}: track point {}", source_, point.id), "position is not finite");
  GeoPosition out;
  try {
    const base::geo::Geodetic g = it->second.to_geodetic(Eigen::Vector2d(p[0], p[1]));
    out.lat_deg = g.lat_deg;
    out.lon_deg = g.lon_deg;
    out.convergence_rad = it->second.grid_convergence_rad(g);
  } catch (const std::invalid_argument& e) {
    throw base::core::InputError(fmt::format("{}: track point {}", source_, point.id),
                     fmt::format("cannot be placed on WGS84: {}", e.what()));
  }
  out.h_msl_m = p[2];
  if (geoid_) {
    try {
      out.hae_m = geoid_->ellipsoid_from_msl_m(out.h_msl_m, out.lat_deg, out.lon_deg);
    } catch (const std::exception&) {
      // A regional grid without this point: the height stays unknown rather than guessed.
      out.hae_m.reset();
    }
  }
  return out;
}

std::optional<double> ce90_m(const std::array<double, 9>& cov_W_m2) {
  const auto h = horizontal_eigen(cov_W_m2);
  if (!h) return std::nullopt;
  if (h->major_var == 0) return 0.0;
  const double sigma = std::sqrt(h->major_var);
  // The disc of radius r lies inside the strip |x_major| <= r (P = 0.9 at 1.6449σ) and holds at
  // least what it holds of a circular N(0, σ²) (P = 0.9 at 2.1460σ): the root is bracketed.
  double lo = z_90_two_sided * sigma, hi = r_90_circular * sigma;
  double r = lo + (hi - lo) * std::sqrt(h->minor_var / h->major_var);
  for (int iter = 0; iter < 100; ++iter) {
    double p = 0, dp = 0;
    disc_probability(*h, r, p, dp);
    if (p < 0.9) lo = r;
    else hi = r;
    double next = dp > 0 ? r - (p - 0.9) / dp : 0.5 * (lo + hi);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);  // safeguarded Newton
    if (std::abs(next - r) <= 1e-12 * sigma || hi - lo <= 1e-12 * sigma) return next;
    r = next;
  }
  return r;
}

std::optional<double> le90_m(const std::array<double, 9>& cov_W_m2) {
  const double v = cov_W_m2[8];
  if (!std::isfinite(v) || v < 0) return std::nullopt;
  return z_90_two_sided * std::sqrt(v);
}

std::optional<double> sigma_major_m(const std::array<double, 9>& cov_W_m2) {
  const auto h = horizontal_eigen(cov_W_m2);
  if (!h) return std::nullopt;
  return std::sqrt(h->major_var);
}

double course_true_deg(const std::array<double, 3>& v_W_mps, double convergence_rad) {
  if (ground_speed_mps(v_W_mps) == 0) return 0.0;
  // atan2(east, north) is the grid bearing; true = grid + γ.
  double deg = (std::atan2(v_W_mps[0], v_W_mps[1]) + convergence_rad) * 180.0 / std::numbers::pi;
  deg = std::fmod(deg, 360.0);
  if (deg < 0) deg += 360.0;
  if (deg >= 360.0) deg -= 360.0;
  return deg;
}

double ground_speed_mps(const std::array<double, 3>& v_W_mps) { return std::hypot(v_W_mps[0], v_W_mps[1]); }

} // namespace ave::ingest::track_export
