// RFC 7946 GeoJSON for the tracks (docs/EXPORT.md).
#include "ingest/track_export/geojson.hpp"

#include "ave/base/core/atomic_file.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <string>
#include <vector>

namespace ave::ingest::track_export {
namespace {

using Json = nlohmann::ordered_json;

// 1e-9 degree is 0.1 mm on the ground: finer than any track's error, coarser than double noise.
// Dividing by the exact power of ten gives the double nearest the rounded decimal, which prints short.
double round_to(double v, double per_unit) { return std::round(v * per_unit) / per_unit; }

Json position(const GeoPosition& g, bool with_height) {
  Json pos = Json::array({round_to(g.lon_deg, 1e9), round_to(g.lat_deg, 1e9)});
  if (with_height) pos.push_back(round_to(*g.hae_m, 1e3));
  return pos;
}

Json optional_number(const std::optional<double>& v, double unit) {
  return v ? Json(round_to(*v, unit)) : Json(nullptr);
}

template <class T>
Json optional_value(const std::optional<T>& v) {
  return v ? Json(*v) : Json(nullptr);
}

Json optional_text(const std::string& s) { return s.empty() ? Json(nullptr) : Json(s); }

Json sighting(const Track& t, const TrackPoint& p, const GeoPosition& g) {
  Json props = Json::object();
  props["kind"] = "sighting";
  props["track_id"] = t.id;
  props["point_id"] = p.id;
  props["label"] = t.label;
  props["time"] = iso8601_utc_ms(p.utc_ns);
  props["sigma_m"] = p.cov_W_m2 ? optional_number(sigma_major_m(*p.cov_W_m2), 1e3) : Json(nullptr);
  props["ce90_m"] = p.cov_W_m2 ? optional_number(ce90_m(*p.cov_W_m2), 1e3) : Json(nullptr);
  props["le90_m"] = p.cov_W_m2 ? optional_number(le90_m(*p.cov_W_m2), 1e3) : Json(nullptr);
  props["h_msl_m"] = round_to(g.h_msl_m, 1e3);
  props["speed_mps"] = p.v_W_mps ? Json(round_to(ground_speed_mps(*p.v_W_mps), 1e3)) : Json(nullptr);
  if (p.v_W_mps) {
    const double course = round_to(course_true_deg(*p.v_W_mps, g.convergence_rad), 1e3);
    props["course_deg"] = course >= 360.0 ? 0.0 : course;  // 359.9996 rounds to 360, which is 0
  } else {
    props["course_deg"] = nullptr;
  }
  props["device_id"] = optional_value(p.device_id);
  props["detection_id"] = optional_value(p.detection_id);
  props["confidence"] = optional_value(p.confidence);
  props["placement"] = optional_text(p.placement);
  props["range_check"] = optional_text(p.range_check);
  Json f = Json::object();
  f["type"] = "Feature";
  f["id"] = fmt::format("point-{}", p.id);
  f["geometry"] = Json{{"type", "Point"}, {"coordinates", position(g, g.hae_m.has_value())}};
  f["properties"] = std::move(props);
  return f;
}

} // namespace

nlohmann::ordered_json geojson(const ExportData& data, const Geolocator& geolocator, const GeoJsonOptions& options) {
  if (!geolocator.has_geoid())
    spdlog::warn("{}: no EGM96 geoid grid: heights in W are orthometric and cannot be made ellipsoidal, so GeoJSON "
                 "positions are [lon, lat] without height (orthometric heights stay in \"h_msl_m\")",
                 data.source);
  Json features = Json::array();
  std::size_t without_height = 0;
  for (const auto& t : data.tracks) {
    std::vector<GeoPosition> geo;
    geo.reserve(t.points.size());
    bool all_heights = true;
    for (const auto& p : t.points) {
      geo.push_back(geolocator.locate(p));
      all_heights = all_heights && geo.back().hae_m.has_value();
    }
    if (!all_heights) ++without_height;
    Json coords = Json::array(), times = Json::array(), ids = Json::array(), h_msl = Json::array();
    for (std::size_t k = 0; k < t.points.size(); ++k) {
      coords.push_back(position(geo[k], all_heights));
      times.push_back(iso8601_utc_ms(t.points[k].utc_ns));
      ids.push_back(t.points[k].id);
      h_msl.push_back(round_to(geo[k].h_msl_m, 1e3));
    }
    Json props = Json::object();
    props["kind"] = "track";
    props["track_id"] = t.id;
    props["session_id"] = t.session_id;
    props["label"] = t.label;
    props["first_time"] = times.front();
    props["last_time"] = times.back();
    props["point_count"] = t.points.size();
    props["times"] = std::move(times);
    props["point_ids"] = std::move(ids);
    props["h_msl_m"] = std::move(h_msl);
    props["height"] = all_heights ? "ellipsoidal" : "none";
    Json f = Json::object();
    f["type"] = "Feature";
    f["id"] = fmt::format("track-{}", t.id);
    // A LineString needs two or more positions (RFC 7946 §3.1.4): one sighting is a Point.
    if (coords.size() >= 2) f["geometry"] = Json{{"type", "LineString"}, {"coordinates", std::move(coords)}};
    else f["geometry"] = Json{{"type", "Point"}, {"coordinates", coords.front()}};
    f["properties"] = std::move(props);
    features.push_back(std::move(f));
    if (options.sightings)
      for (std::size_t k = 0; k < t.points.size(); ++k) features.push_back(sighting(t, t.points[k], geo[k]));
  }
  if (geolocator.has_geoid() && without_height > 0)
    spdlog::warn("{}: {} tracks have points outside the geoid grid; their positions are written without height",
                 data.source, without_height);
  Json out = Json::object();
  out["type"] = "FeatureCollection";
  out["features"] = std::move(features);
  return out;
}

GeoJsonWriteSummary write_geojson(const std::filesystem::path& path, const ExportData& data, const Geolocator& geolocator,
                                  const GeoJsonOptions& options) {
  const Json j = geojson(data, geolocator, options);
  GeoJsonWriteSummary summary;
  for (const auto& f : j["features"]) {
    if (f["properties"]["kind"] == "track") {
      ++summary.track_features;
      if (f["properties"]["height"] == "none") ++summary.features_without_height;
    } else {
      ++summary.sighting_features;
    }
  }
  // Labels come from detectors and files: invalid UTF-8 becomes U+FFFD instead of an exception.
  base::core::write_file_atomically(path, j.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n");
  spdlog::info("{}: GeoJSON with {} track features ({} without height) and {} sighting features from {}",
               path.string(), summary.track_features, summary.features_without_height, summary.sighting_features,
               data.source);
  return summary;
}

} // namespace ave::ingest::track_export
