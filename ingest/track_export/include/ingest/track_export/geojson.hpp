#pragma once
// Tracks as an RFC 7946 GeoJSON FeatureCollection (WGS84, [longitude, latitude(, ellipsoidal
// height)]): one LineString Feature per track (a Point Feature for a track of one sighting) and,
// optionally, one Point Feature per sighting. Schema in docs/EXPORT.md.
#include "ingest/track_export/track_export.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <filesystem>

namespace ave::ingest::track_export {

struct GeoJsonOptions {
  bool sightings = false;  // also a Point Feature per sighting
};

// Positions carry a third element, the height above the WGS84 ellipsoid (RFC 7946 §4), only when
// every point of the feature has one (a geoid at it); otherwise they are [lon, lat] and the
// orthometric heights stay in the properties ("h_msl_m"). Throws ave::base::core::InputError for points that
// cannot be placed.
nlohmann::ordered_json geojson(const ExportData& data, const Geolocator& geolocator, const GeoJsonOptions& options = {});

struct GeoJsonWriteSummary {
  std::size_t track_features = 0;
  std::size_t sighting_features = 0;
  std::size_t features_without_height = 0;
};

// Writes geojson() to `path` atomically. Throws ave::base::core::OutputError naming `path`.
GeoJsonWriteSummary write_geojson(const std::filesystem::path& path, const ExportData& data,
                                  const Geolocator& geolocator, const GeoJsonOptions& options = {});

} // namespace ave::ingest::track_export
