// Tracks into overlay primitives and labels; see track_drawing.hpp.
#include "ave/app/viewer/track_drawing.hpp"

#include <fmt/format.h>

#include <cmath>

namespace ave::app::viewer {
namespace {

Eigen::Vector3d lifted(const app::scene::TrackSighting& s, double lift_m) { return s.p_W_m + Eigen::Vector3d(0, 0, lift_m); }

std::int64_t floor_div(std::int64_t a, std::int64_t b) { return a / b - ((a % b != 0) && ((a < 0) != (b < 0)) ? 1 : 0); }

} // namespace

std::array<float, 4> class_colour(std::string_view object_class) {
  switch (app::scene::class_group(object_class)) {
    case app::scene::ClassGroup::person: return {0.95f, 0.10f, 0.85f, 1.0f};
    case app::scene::ClassGroup::vehicle: return {1.00f, 0.72f, 0.00f, 1.0f};
    case app::scene::ClassGroup::other: break;
  }
  return {0.05f, 0.90f, 0.95f, 1.0f};
}

TrackPrimitives track_primitives(std::span<const app::scene::ShownTrack> shown, const TrackStyle& style) {
  TrackPrimitives out;
  for (const app::scene::ShownTrack& t : shown) {
    const auto colour = class_colour(t.track->object_class);
    const bool selected = style.selected_track == t.track->track_id;
    const auto sightings = t.sightings();
    if (style.lines && sightings.size() >= 2) {
      app::render::OverlayLine line;
      for (const auto& s : sightings) line.points_W_m.push_back(lifted(s, style.lift_m));
      line.rgba = colour;
      line.width_px = selected ? style.line_width_px * 2.0f : style.line_width_px;
      line.outline_px = style.line_outline_px;
      out.lines.push_back(std::move(line));
      if (style.dots)
        for (std::size_t i = 0; i + 1 < sightings.size(); ++i) {
          app::render::OverlayMarker d;
          d.shape = app::render::OverlayMarker::Shape::dot;
          d.p_W_m = lifted(sightings[i], style.lift_m);
          d.rgba = colour;
          d.size_px = style.dot_size_px;
          d.outline_px = 1.0f;
          out.dots.push_back(d);
        }
    }
    if (style.markers) {
      app::render::OverlayMarker m;
      m.p_W_m = lifted(t.current(), style.lift_m);
      m.rgba = colour;
      m.size_px = selected ? style.marker_size_px * 1.5f : style.marker_size_px;
      m.stem_px = style.marker_stem_px;
      m.outline_px = style.marker_outline_px;
      out.markers.push_back(m);
    }
  }
  return out;
}

std::vector<app::render::OverlayMarker> TrackPrimitives::markers_and_dots() const {
  std::vector<app::render::OverlayMarker> all = markers;
  all.insert(all.end(), dots.begin(), dots.end());
  return all;
}

std::string sighting_time_text(const app::scene::TrackSighting& s, std::int64_t origin_ns) {
  if (!s.utc) return fmt::format("{:+.1f} s", static_cast<double>(s.time_ns - origin_ns) * 1e-9);
  const std::int64_t tenths = floor_div(s.time_ns, 100'000'000);  // of a second since the epoch
  const std::int64_t of_day = ((tenths % 864'000) + 864'000) % 864'000;
  return fmt::format("{:02}:{:02}:{:02}.{}", of_day / 36'000, of_day / 600 % 60, of_day / 10 % 60, of_day % 10);
}

std::vector<TimeLabel> time_labels(std::span<const app::scene::ShownTrack> shown, const app::render::ViewCamera& camera,
                                   std::int64_t origin_ns, double lift_m, double min_spacing_px) {
  std::vector<TimeLabel> out;
  world::camera::CameraIntrinsics k = camera.intrinsics;
  k.k1 = k.k2 = 0.0;  // the view is drawn as a pinhole
  const auto pixel_of = [&](const app::scene::TrackSighting& s) -> std::optional<Eigen::Vector2d> {
    const Eigen::Vector3d p_C = camera.pose.to_camera(lifted(s, lift_m));
    if (p_C.z() < camera.near_m) return std::nullopt;
    const auto px = k.project(p_C);
    if (!px || px->x() < 0 || px->y() < 0 || px->x() > k.width_px || px->y() > k.height_px) return std::nullopt;
    return px;
  };
  for (const app::scene::ShownTrack& t : shown) {
    const auto sightings = t.sightings();
    std::optional<Eigen::Vector2d> last;
    for (std::size_t i = sightings.size(); i-- > 0;) {  // latest first: it is always labelled
      const app::scene::TrackSighting& s = sightings[i];
      const auto px = pixel_of(s);
      if (!px) continue;
      const bool current = i + 1 == sightings.size();
      if (!current && last && (*px - *last).norm() < min_spacing_px) continue;
      out.push_back({t.track->track_id, s.point_id, *px, sighting_time_text(s, origin_ns), current});
      last = px;
    }
  }
  return out;
}

void TrackControls::update_classes(const app::scene::TrackOverlay& overlay, const std::optional<std::set<std::string>>& initial) {
  for (const std::string& c : overlay.classes())
    if (!classes.contains(c)) classes[c] = !initial || initial->contains(c);
}

app::scene::TrackFilter TrackControls::filter(std::optional<std::int64_t> at_time_ns) const {
  app::scene::TrackFilter f;
  std::set<std::string> on;
  for (const auto& [c, shown] : classes)
    if (shown) on.insert(c);
  f.classes = std::move(on);
  if (window) {
    f.from_ns = std::min(from_ns, to_ns);
    f.to_ns = std::max(from_ns, to_ns);
  }
  f.at_time_ns = at_time_ns;
  return f;
}

} // namespace ave::app::viewer
