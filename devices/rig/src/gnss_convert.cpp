#include "devices/rig/gnss_convert.hpp"

#include <cmath>
#include <limits>
#include <numbers>

namespace ave::devices::rig {
namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();
// gpsd's error model is "95% confidence": a 1D 95% bound is 1.96 sigma; the radius holding 95% of
// a circular 2D Gaussian is sqrt(-2 ln 0.05) = 2.4477 sigma.
constexpr double k95_1d = 1.959964;
constexpr double k95_2d_radial = 2.447747;
constexpr double deg_to_rad = std::numbers::pi / 180.0;

bool positive(double v) { return std::isfinite(v) && v > 0.0; }

} // namespace

std::optional<base::core::GnssFix> gpsd_to_fix(const GpsdTpv& tpv, const std::optional<GpsdGst>& gst, std::int64_t host_ns,
                                   const GnssConvertOptions& options, GnssConvertStats& stats) {
  if (tpv.mode < 2 || !std::isfinite(tpv.lat_deg) || !std::isfinite(tpv.lon_deg)) {
    ++stats.no_fix;
    return std::nullopt;
  }
  if (std::abs(tpv.lat_deg) > 90.0 || std::abs(tpv.lon_deg) > 180.0) {
    ++stats.out_of_range;
    return std::nullopt;
  }
  if (tpv.time_utc_ns <= 0) {
    ++stats.no_time;
    return std::nullopt;
  }

  const bool gst_fresh =
      gst && gst->time_utc_ns > 0 &&
      std::abs(static_cast<double>(gst->time_utc_ns - tpv.time_utc_ns)) <= options.gst_max_age_s * 1e9;
  const bool gst_h = gst_fresh && positive(gst->lat_sigma_m) && positive(gst->lon_sigma_m);
  const bool gst_v = gst_fresh && positive(gst->alt_sigma_m);

  base::core::GnssFix fix;
  fix.t.device_ns = tpv.time_utc_ns;
  fix.t.host_ns = host_ns;
  fix.lat_deg = tpv.lat_deg;
  fix.lon_deg = tpv.lon_deg;

  if (gst_h) {
    fix.horizontal_accuracy_m = std::sqrt(0.5 * (gst->lat_sigma_m * gst->lat_sigma_m + gst->lon_sigma_m * gst->lon_sigma_m));
  } else if (positive(tpv.eph_m)) {
    fix.horizontal_accuracy_m = tpv.eph_m / k95_2d_radial;
  } else if (positive(tpv.epx_m) && positive(tpv.epy_m)) {
    fix.horizontal_accuracy_m = std::sqrt(0.5 * (tpv.epx_m * tpv.epx_m + tpv.epy_m * tpv.epy_m)) / k95_1d;
  } else {
    ++stats.no_accuracy;
    return std::nullopt;
  }
  if (gst_h || gst_v) ++stats.gst_used;

  double h = nan;
  bool from_msl = false;
  if (tpv.mode >= 3) {
    if (std::isfinite(tpv.alt_hae_m)) {
      h = tpv.alt_hae_m;
    } else if (std::isfinite(tpv.alt_msl_m) && std::isfinite(tpv.geoid_sep_m)) {
      h = tpv.alt_msl_m + tpv.geoid_sep_m;
      from_msl = true;
    }
  }
  double v_sigma = nan;
  if (gst_v) {
    v_sigma = gst->alt_sigma_m;
  } else if (positive(tpv.epv_m)) {
    v_sigma = tpv.epv_m / k95_1d;
  }
  if (std::isfinite(h) && std::isfinite(v_sigma)) {
    fix.h_ellipsoid_m = h;
    fix.vertical_accuracy_m = v_sigma;
    if (from_msl) ++stats.height_from_msl;
  } else {
    fix.h_ellipsoid_m = nan;
    fix.vertical_accuracy_m = nan;
    ++stats.height_missing;
  }

  double s_sigma = 0.0;
  if (positive(tpv.eps_m_s)) {
    s_sigma = tpv.eps_m_s / k95_1d;
  } else if (positive(options.fallback_speed_sigma_m_s)) {
    s_sigma = options.fallback_speed_sigma_m_s;
  }
  if (std::isfinite(tpv.track_deg) && std::isfinite(tpv.speed_m_s) && std::isfinite(tpv.climb_m_s) &&
      s_sigma > 0.0) {
    const double track = tpv.track_deg * deg_to_rad;  // clockwise from true north
    fix.velocity_enu_m_s = Eigen::Vector3d(tpv.speed_m_s * std::sin(track), tpv.speed_m_s * std::cos(track),
                                           tpv.climb_m_s);
    fix.speed_accuracy_m_s = s_sigma;
  } else {
    ++stats.velocity_omitted;
  }
  ++stats.fixes;
  return fix;
}

} // namespace ave::devices::rig
