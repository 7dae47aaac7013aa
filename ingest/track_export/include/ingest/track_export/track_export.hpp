#pragma once
// Tracks from the AVE store, ready for export (Cursor-on-Target for ATAK/WinTAK, GeoJSON): the
// plain input types, loading them from a Store, and what both formats share: W -> WGS84 with
// ellipsoidal heights, the CE90/LE90 error figures, the true-north course, ISO 8601 times and XML
// escaping. docs/EXPORT.md defines every figure written.
#include "ave/base/geo/world_frame.hpp"
#include "ingest/store/store.hpp"

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace ave::base::geo {
class Egm96Geoid;
} // namespace ave::base::geo

namespace ave::ingest::track_export {

// CoT's "unknown" for hae, ce and le (MITRE CoT 2.0; ATAK's CotPoint.UNKNOWN).
inline constexpr double cot_unknown = 9999999.0;

// One sighting of a tracked object (a track_points row), in the world frame W of `world_id`.
struct TrackPoint {
  std::int64_t id = 0;  // track_points row
  std::int64_t world_id = 0;
  std::int64_t utc_ns = 0;
  // x east, y GRID north (UTM), z orthometric height (EGM96, m above sea level): ARCHITECTURE.md.
  std::array<double, 3> p_W_m{};
  // Position covariance in W's axes, row-major, m²; symmetric positive semi-definite when present.
  std::optional<std::array<double, 9>> cov_W_m2;
  std::optional<std::array<double, 3>> v_W_mps;  // velocity in W's (grid) axes
  std::optional<std::int64_t> device_id, detection_id;
  std::optional<double> confidence;  // [0, 1]
  std::string placement, range_check;  // as stored; empty when absent
};

struct Track {
  std::int64_t id = 0;
  std::int64_t session_id = 0;
  std::string label;               // "person", "car", "truck", "bicycle", "bus", "motorbike", ...
  std::vector<TrackPoint> points;  // by time, then id; never empty after load_tracks()
};

struct ExportData {
  std::string source;                      // where it came from (the database), for messages
  std::vector<ingest::store::WorldRecord> worlds;  // every world a point refers to
  std::vector<Track> tracks;               // by id
};

struct LoadOptions {
  std::optional<std::int64_t> session_id;      // only this session's tracks
  std::optional<std::int64_t> from_utc_ns;     // points at or after
  std::optional<std::int64_t> to_utc_ns;       // points at or before
};

struct LoadReport {
  std::size_t tracks_read = 0;            // tracks of the session (or all)
  std::size_t tracks_kept = 0;            // with at least one exportable point
  std::size_t points_kept = 0;
  std::size_t points_without_utc = 0;     // only host time: no wall time to export them at
  std::size_t points_outside_range = 0;   // outside [from, to]
  std::size_t points_with_bad_meta = 0;   // a malformed cov_W_m2 / v_W_mps / confidence, ignored
};

// Reads the tracks and their points. Points without a UTC time are left out (counted), malformed
// meta members are dropped from the point (counted, logged with the point id). Throws
// ave::base::core::InputError naming the database when from > to.
ExportData load_tracks(const ingest::store::Store& store, const LoadOptions& options = {}, LoadReport* report = nullptr);

// ---- geodesy -------------------------------------------------------------------------------

struct GeoPosition {
  double lat_deg = 0, lon_deg = 0;  // WGS84
  double h_msl_m = 0;               // orthometric (z in W)
  std::optional<double> hae_m;      // ellipsoidal (h_msl + N); nullopt without a geoid at the point
  double convergence_rad = 0;       // meridian convergence γ at the point (grid north from true north)
};

// Converts points of the data's worlds to WGS84. `geoid` may be null: then every hae is unknown.
class Geolocator {
public:
  // Throws ave::base::core::InputError naming the world when its anchor or zone cannot make a WorldFrame.
  Geolocator(const ExportData& data, const base::geo::Egm96Geoid* geoid);

  // Throws ave::base::core::InputError naming the point when its world is unknown or it cannot be projected.
  GeoPosition locate(const TrackPoint& point) const;
  bool has_geoid() const { return geoid_ != nullptr; }

private:
  std::string source_;
  std::map<std::int64_t, base::geo::WorldFrame> frames_;
  const base::geo::Egm96Geoid* geoid_ = nullptr;
};

// ---- error figures and motion (docs/EXPORT.md) -----------------------------------------------

// Gaussian quantiles the figures use.
inline constexpr double z_90_two_sided = 1.6448536269514722;   // P(|x| <= z·σ) = 0.9, 1-D
inline constexpr double r_90_circular = 2.1459660262893472;    // sqrt(-2 ln 0.1): circular 2-D

// CE90: the radius of the circle about the position that holds 90 % of the horizontal (x, y)
// Gaussian with this covariance, solved exactly for an elliptical distribution (between 1.6449 and
// 2.1460 times the major-axis σ). nullopt when the horizontal block is not finite and positive
// semi-definite.
std::optional<double> ce90_m(const std::array<double, 9>& cov_W_m2);
// LE90: the vertical half-interval holding 90 %: 1.6449·σ_z. nullopt when σ_z² is negative or not finite.
std::optional<double> le90_m(const std::array<double, 9>& cov_W_m2);
// The horizontal major-axis standard deviation sqrt(λmax), m (GeoJSON sigma_m).
std::optional<double> sigma_major_m(const std::array<double, 9>& cov_W_m2);

// Course over ground, degrees clockwise from TRUE north in [0, 360): the grid bearing of the W
// velocity plus the convergence γ (grid = true - γ, CONVENTIONS.md). 0 when not moving.
double course_true_deg(const std::array<double, 3>& v_W_mps, double convergence_rad);
// Horizontal speed, m/s.
double ground_speed_mps(const std::array<double, 3>& v_W_mps);

// ---- text ------------------------------------------------------------------------------------

// "2026-12-18T10:00:00.000Z": UTC with milliseconds, rounded down.
std::string iso8601_utc_ms(std::int64_t utc_ns);
// Parses "YYYY-MM-DDThh:mm:ss[.fraction](Z|±hh:mm)" (fraction up to 9 digits) into UTC ns.
// Throws ave::base::core::InputError naming the text when it is not such a time.
std::int64_t parse_iso8601_utc_ns(std::string_view text);

// Escapes for XML 1.0 text and attribute values: & < > " ' and tab/newline/CR as character
// references; invalid UTF-8 and characters XML 1.0 forbids (controls, U+FFFE/FFFF) become U+FFFD.
std::string xml_escape(std::string_view text);

} // namespace ave::ingest::track_export
