// The `ave exif --json` object. Every key is always present (null when unknown) so tools can
// rely on the shape; numbers keep full double precision.
#include "ave/perception/photo/photo_metadata.hpp"

#include "exif_time.hpp"

#include <fmt/format.h>

namespace ave::perception::photo {
namespace {

template <class T>
nlohmann::json opt(const std::optional<T>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}
nlohmann::json text(const std::string& s) { return s.empty() ? nlohmann::json(nullptr) : nlohmann::json(s); }

nlohmann::json skeleton(const std::string& file) {
  nlohmann::json j;
  for (const char* k : {"format", "make", "model", "lens", "lens_make", "datetime_original", "datetime_original_utc",
                        "utc_offset_min", "time_zone", "gps", "focal_length_mm", "focal_length_35mm",
                        "image_width", "image_height", "stored_width", "stored_height", "orientation",
                        "intrinsics", "pose_hint", "error"})
    j[k] = nullptr;
  j["file"] = file;
  j["warnings"] = nlohmann::json::array();
  return j;
}

}  // namespace

nlohmann::json to_exif_json(const PhotoMetadata& m) {
  nlohmann::json j = skeleton(m.file);
  j["format"] = text(m.format);
  j["make"] = text(m.make);
  j["model"] = text(m.model);
  j["lens"] = text(m.lens);
  j["lens_make"] = text(m.lens_make);
  if (m.capture_time) {
    const CaptureTime& t = *m.capture_time;
    j["datetime_original"] = detail::format_iso8601(t.local_ns, "");
    j["utc_offset_min"] = opt(t.utc_offset_min);
    j["time_zone"] = t.state == TimeZoneState::utc_known ? "utc_known" : "local_zone_unknown";
    if (const auto utc = t.utc_ns()) j["datetime_original_utc"] = detail::format_iso8601(*utc, "Z");
  }
  if (m.gps) {
    const GpsInfo& g = *m.gps;
    j["gps"] = {{"lat", g.lat_deg},
                {"lon", g.lon_deg},
                {"alt_m", opt(g.alt_m)},
                {"alt_ref", g.alt_ref ? nlohmann::json(to_string(*g.alt_ref)) : nlohmann::json(nullptr)},
                {"gps_time_utc", g.gps_time_utc_ns ? nlohmann::json(detail::format_iso8601(*g.gps_time_utc_ns, "Z"))
                                                   : nlohmann::json(nullptr)},
                {"img_direction_deg", opt(g.img_direction_deg)},
                {"img_direction_ref",
                 g.img_direction_ref ? nlohmann::json(to_string(*g.img_direction_ref)) : nlohmann::json(nullptr)},
                {"dest_bearing_deg", opt(g.dest_bearing_deg)},
                {"dest_bearing_ref",
                 g.dest_bearing_ref ? nlohmann::json(to_string(*g.dest_bearing_ref)) : nlohmann::json(nullptr)},
                {"hpos_error_m", opt(g.hpos_error_m)},
                {"dop", opt(g.dop)},
                {"source", g.source}};
  }
  j["focal_length_mm"] = opt(m.focal_length_mm);
  j["focal_length_35mm"] = opt(m.focal_length_35mm_mm);
  j["image_width"] = opt(m.image_width_px);
  j["image_height"] = opt(m.image_height_px);
  j["stored_width"] = opt(m.stored_width_px);
  j["stored_height"] = opt(m.stored_height_px);
  j["orientation"] = m.orientation;
  if (m.intrinsics) {
    const Intrinsics& k = *m.intrinsics;
    j["intrinsics"] = {{"fx", k.fx_px}, {"fy", k.fy_px},          {"cx", k.cx_px},
                       {"cy", k.cy_px}, {"width", k.width_px},    {"height", k.height_px},
                       {"source", to_string(k.source)}};
  }
  if (m.pose_hint) {
    j["pose_hint"] = {{"yaw_deg", opt(m.pose_hint->yaw_deg)},
                      {"pitch_deg", opt(m.pose_hint->pitch_deg)},
                      {"roll_deg", opt(m.pose_hint->roll_deg)},
                      {"source", m.pose_hint->source}};
  }
  j["warnings"] = m.warnings;
  return j;
}

nlohmann::json exif_error_json(const std::string& file, const std::string& error) {
  nlohmann::json j = skeleton(file);
  j["error"] = error;
  return j;
}

}  // namespace ave::perception::photo
