// Cursor-on-Target events for the tracks (docs/EXPORT.md).
#include "ingest/track_export/cot.hpp"

#include "ave/base/core/atomic_file.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <stdexcept>

namespace ave::ingest::track_export {
namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

std::string trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return std::string(s.substr(b, e - b + 1));
}

// The type after "a-<affiliation>-", or empty when the label is not one AVE knows.
std::string_view type_tail(const std::string& label) {
  // MITRE CoTtypes.xml: G = ground track; G-E-V-C = "Gnd/Equip/Vehic/Civilian";
  // G-E-V-U-B = "Gnd/Equip/Vehic/Bus". No CoT atom describes one civilian person (G-U-C-I is an
  // infantry unit, a combatant claim a camera cannot make), so a person is a plain ground track.
  if (label == "person" || label == "pedestrian" || label == "people") return "G";
  if (label == "car" || label == "truck" || label == "motorbike" || label == "motorcycle" || label == "bicycle" ||
      label == "van")
    return "G-E-V-C";
  if (label == "bus") return "G-E-V-U-B";
  return {};
}

std::string fixed(double v, int decimals) {
  // -0.000 reads as a sign error to people; print 0 for it.
  std::string s = fmt::format("{:.{}f}", v, decimals);
  if (s.find_first_not_of("-0.") == std::string::npos && s.front() == '-') s.erase(0, 1);
  return s;
}

std::string event_xml(const Track& t, const TrackPoint& p, const GeoPosition& g, const CotOptions& o,
                      const std::string& type) {
  const std::string time = iso8601_utc_ms(p.utc_ns);
  const auto stale_ns = static_cast<std::int64_t>(std::llround(o.stale_s * 1e9));
  const std::string stale = iso8601_utc_ms(p.utc_ns + stale_ns);
  const std::string uid = fmt::format("{}{}", o.uid_prefix, t.id);

  // hae: h_msl + N(lat, lon); le describes hae, so without it le is unknown too.
  const std::optional<double> ce = p.cov_W_m2 ? ce90_m(*p.cov_W_m2) : std::nullopt;
  const std::optional<double> le = p.cov_W_m2 && g.hae_m ? le90_m(*p.cov_W_m2) : std::nullopt;
  const auto or_unknown = [](const std::optional<double>& v, int decimals) {
    return v ? fixed(*v, decimals) : fixed(cot_unknown, 1);
  };

  std::string xml = R"(<?xml version="1.0" encoding="UTF-8" standalone="yes"?>)";
  xml += fmt::format(R"(<event version="2.0" uid="{}" type="{}" how="{}" time="{}" start="{}" stale="{}">)",
                     xml_escape(uid), xml_escape(type), xml_escape(o.how), time, time, stale);
  xml += fmt::format(R"(<point lat="{}" lon="{}" hae="{}" ce="{}" le="{}"/>)", fixed(g.lat_deg, 9), fixed(g.lon_deg, 9),
                     or_unknown(g.hae_m, 3), or_unknown(ce, 2), or_unknown(le, 2));
  xml += "<detail>";
  if (p.v_W_mps) {
    double course = course_true_deg(*p.v_W_mps, g.convergence_rad);
    if (std::round(course * 100.0) / 100.0 >= 360.0) course = 0.0;  // 359.996 would print as 360.00
    xml += fmt::format(R"(<track course="{}" speed="{}"/>)", fixed(course, 2), fixed(ground_speed_mps(*p.v_W_mps), 3));
  }
  xml += fmt::format(R"(<contact callsign="{}"/>)", xml_escape(fmt::format("{} {}", t.label, t.id)));
  std::string remarks = fmt::format("AVE track {} ({}), session {}, track point {} ({} points exported): {} m above "
                                    "sea level (EGM96)",
                                    t.id, t.label, t.session_id, p.id, t.points.size(), fixed(g.h_msl_m, 2));
  if (p.confidence) remarks += fmt::format(", confidence {}", fixed(*p.confidence, 2));
  if (!p.placement.empty()) remarks += ", placed on " + p.placement;
  if (!p.range_check.empty()) remarks += ", range check " + p.range_check;
  if (p.device_id) remarks += fmt::format(", device {}", *p.device_id);
  xml += "<remarks>" + xml_escape(remarks) + "</remarks>";
  xml += "</detail></event>";
  return xml;
}

} // namespace

std::string cot_type_for_label(std::string_view label, char affiliation) {
  const std::string l = lower(trim(label));
  std::string_view tail = type_tail(l);
  if (tail.empty()) {
    const auto space = l.find_first_of(" \t");
    if (space != std::string::npos) tail = type_tail(l.substr(0, space));
  }
  if (tail.empty()) tail = "G";
  return fmt::format("a-{}-{}", affiliation, tail);
}

std::vector<std::string> cot_events(const ExportData& data, const Geolocator& geolocator, const CotOptions& options) {
  if (!(options.stale_s > 0) || !std::isfinite(options.stale_s) || options.stale_s > 1e9)
    throw std::invalid_argument(fmt::format("CoT stale time must be in (0, 1e9] s, got {}", options.stale_s));
  if (!std::isalpha(static_cast<unsigned char>(options.affiliation)))
    throw std::invalid_argument(fmt::format("CoT affiliation must be a letter, got '{}'", options.affiliation));
  if (options.how.empty()) throw std::invalid_argument("CoT how must not be empty");
  if (!geolocator.has_geoid())
    spdlog::warn("{}: no EGM96 geoid grid: heights in W are orthometric and cannot be made ellipsoidal, so every "
                 "CoT hae (and le) is written as unknown ({})",
                 data.source, fixed(cot_unknown, 1));
  std::vector<std::string> events;
  std::size_t without_hae = 0;
  for (const auto& t : data.tracks) {
    const auto o = options.type_overrides.find(t.label);
    const std::string type = o != options.type_overrides.end() ? o->second : cot_type_for_label(t.label, options.affiliation);
    const auto emit = [&](const TrackPoint& p) {
      const GeoPosition g = geolocator.locate(p);
      if (!g.hae_m) ++without_hae;
      events.push_back(event_xml(t, p, g, options, type));
    };
    if (options.mode == CotMode::latest) emit(t.points.back());
    else
      for (const auto& p : t.points) emit(p);
  }
  if (geolocator.has_geoid() && without_hae > 0)
    spdlog::warn("{}: {} events lie outside the geoid grid; their hae is written as unknown", data.source, without_hae);
  return events;
}

CotWriteSummary write_cot(const std::filesystem::path& path, const ExportData& data, const Geolocator& geolocator,
                          const CotOptions& options) {
  const std::vector<std::string> events = cot_events(data, geolocator, options);
  std::string text;
  CotWriteSummary summary;
  for (const auto& e : events) {
    text += e;
    text += '\n';
    // Counted from the text so the summary says what the file holds.
    if (e.find(fmt::format(R"(hae="{}")", fixed(cot_unknown, 1))) != std::string::npos) ++summary.events_without_hae;
  }
  summary.events = events.size();
  base::core::write_file_atomically(path, text);
  spdlog::info("{}: {} CoT events ({} without hae) from {} tracks of {}", path.string(), summary.events,
               summary.events_without_hae, data.tracks.size(), data.source);
  return summary;
}

} // namespace ave::ingest::track_export
