#pragma once
// gpsd's report of a fix (TPV, plus GST when the receiver sends it) -> ave::base::core::GnssFix, with the
// accuracies converted to the 1-sigma per-axis values GnssFix promises.
//
// What gpsd's fields mean (gpsd 3.22, libgpsd_core.c gpsd_error_model, gpsd_json(5)):
// - eph, epv, epx, epy: when the receiver reports no error estimate (plain NMEA), gpsd computes
//   them as DOP x UERE with UERE constants documented as "95% confidence": eph = HDOP x 19 m
//   (2D, radial), epv = VDOP x 23 m, epx/epy = XDOP/YDOP x 15 m (per axis). gpsd_json(5) calls the
//   certainty "unknown", because receiver-supplied values (u-blox hAcc, Garmin PGRME) pass through
//   unchanged. AVE takes gpsd's own 95% model: per-axis sigma = eph / 2.4477 (the radius holding
//   95% of a circular 2D Gaussian is sqrt(-2 ln 0.05) sigma), vertical sigma = epv / 1.96.
// - GST (NMEA $--GST, gpsd class "GST"): lat/lon/alt are the receiver's 1-sigma standard
//   deviations in metres. When a GST for the same epoch (or within gst_max_age_s) is known it is
//   used instead: horizontal = sqrt((lat^2 + lon^2) / 2), vertical = alt.
// - altHAE is the height above the WGS84 ellipsoid; altMSL the orthometric height with geoidSep
//   (geoid above ellipsoid). gpsd derives one from the other when it knows geoidSep.
// - track: course over ground, degrees clockwise from true north; speed: m/s over ground;
//   climb: m/s up; eps (speed, m/s) is derived by gpsd from two fixes' epx/epy (95%).
#include "ave/base/core/sensor_samples.hpp"

#include <cstdint>
#include <optional>

namespace ave::devices::rig {

// The TPV fields used, as libgps gives them: NaN = absent.
struct GpsdTpv {
  int mode = 0;                 // 0 not seen, 1 no fix, 2 2D, 3 3D
  std::int64_t time_utc_ns = 0; // fix time, ns since the Unix epoch (UTC); 0 = absent
  double lat_deg = 0, lon_deg = 0;
  double alt_hae_m = 0, alt_msl_m = 0, geoid_sep_m = 0;
  double eph_m = 0, epv_m = 0, epx_m = 0, epy_m = 0;
  double track_deg = 0, speed_m_s = 0, climb_m_s = 0, eps_m_s = 0;
};

struct GpsdGst {
  std::int64_t time_utc_ns = 0;  // 0 = absent
  double lat_sigma_m = 0, lon_sigma_m = 0, alt_sigma_m = 0;  // 1-sigma; NaN = absent
};

struct GnssConvertOptions {
  double gst_max_age_s = 1.5;  // a GST at most this far (either side) from the fix time is used
  // Speed 1-sigma used when gpsd reports no eps (plain NMEA never does). 0: velocity is left out
  // of such fixes (the honest default: the receiver gave no accuracy for it).
  double fallback_speed_sigma_m_s = 0.0;
};

// Why fixes were left out or changed, for logs and tests.
struct GnssConvertStats {
  std::uint64_t fixes = 0;
  std::uint64_t no_fix = 0;             // mode < 2 or lat/lon absent
  std::uint64_t no_time = 0;            // no UTC time (device_ns would be meaningless)
  std::uint64_t no_accuracy = 0;        // neither GST nor eph/epx/epy: no honest sigma
  std::uint64_t height_from_msl = 0;    // altHAE absent, altMSL + geoidSep used
  std::uint64_t height_missing = 0;     // 2D fix or no usable altitude: h_ellipsoid_m = NaN
  std::uint64_t velocity_omitted = 0;   // no track/speed/climb or no speed accuracy
  std::uint64_t gst_used = 0;
  std::uint64_t out_of_range = 0;       // lat/lon outside WGS84 ranges, non-finite
};

// One TPV -> GnssFix, or nullopt (counted in `stats`) when it is no usable fix.
// t.device_ns = the fix's UTC time (ns since the epoch: the device's clock, which the clock model
// maps to host time); t.host_ns = `host_ns` (CLOCK_MONOTONIC at receipt).
// A fix without a usable height (2D, or neither altHAE nor altMSL + geoidSep) keeps its horizontal
// position with h_ellipsoid_m = vertical_accuracy_m = NaN, counted in height_missing.
std::optional<base::core::GnssFix> gpsd_to_fix(const GpsdTpv& tpv, const std::optional<GpsdGst>& gst, std::int64_t host_ns,
                                   const GnssConvertOptions& options, GnssConvertStats& stats);

} // namespace ave::devices::rig
