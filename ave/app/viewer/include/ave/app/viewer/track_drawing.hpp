#pragma once
// Tracks as the viewer and `ave render` draw them (GL-free): the Tracks panel's state turned into
// a scene::TrackFilter, the shown tracks turned into the renderer's overlay lines and markers
// (a marker at each object's latest shown sighting, a line through its sightings, a colour per
// class), and the sightings' times as labels at their pixels for the ImGui overlay.
#include "ave/app/render/scene_renderer.hpp"  // plain structs: ViewCamera, OverlayLine, OverlayMarker
#include "ave/app/scene/track_overlay.hpp"

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace ave::app::viewer {

// The colour of a class's markers and lines: people magenta, vehicles amber, others cyan —
// apart from each other and from the town's sky, terrain, walls and roofs.
std::array<float, 4> class_colour(std::string_view object_class);

struct TrackStyle {
  bool markers = true;
  bool lines = true;
  float line_width_px = 3.0f;
  float line_outline_px = 1.0f;
  float marker_size_px = 16.0f;
  float marker_stem_px = 10.0f;
  float marker_outline_px = 2.0f;
  bool dots = true;          // a small diamond at each shown sighting but the current one
  float dot_size_px = 7.0f;
  // Sightings lie on the ground (or a roof): lines and markers are drawn this far above them,
  // so the terrain's own unevenness does not swallow them.
  double lift_m = 0.3;
  std::optional<std::int64_t> selected_track;  // drawn wider, with a larger marker
};

struct TrackPrimitives {
  std::vector<app::render::OverlayLine> lines;      // one per shown track with two or more sightings shown
  std::vector<app::render::OverlayMarker> markers;  // pins, one per shown track, at ShownTrack::current()
  std::vector<app::render::OverlayMarker> dots;     // the other shown sightings (with lines and dots on)
  // What SceneRenderer::set_overlay_markers takes: the pins and the dots.
  std::vector<app::render::OverlayMarker> markers_and_dots() const;
};

TrackPrimitives track_primitives(std::span<const app::scene::ShownTrack> shown, const TrackStyle& style = {});

// A sighting's time as its label says it: UTC times as "HH:MM:SS.s" (UTC), others as seconds
// since `origin_ns` ("+12.3 s", the timeline's own labels).
std::string sighting_time_text(const app::scene::TrackSighting& sighting, std::int64_t origin_ns);

struct TimeLabel {
  std::int64_t track_id = 0, point_id = 0;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // where the (lifted) sighting projects, top-left origin
  std::string text;
  bool current = false;  // the track's latest shown sighting (its marker)
};

// Labels for the sightings of `shown` that lie in front of `camera` and inside its image
// (distortion ignored, as the view is drawn). Per track, the latest sighting is always labelled
// and an earlier one only when it is at least `min_spacing_px` from the last one labelled, so a
// dense track does not become a smear of text. Occlusion is not tested.
std::vector<TimeLabel> time_labels(std::span<const app::scene::ShownTrack> shown, const app::render::ViewCamera& camera,
                                   std::int64_t origin_ns, double lift_m = 0.3, double min_spacing_px = 48.0);

// The Tracks panel's state. Classes are those present in the tracks; a class seen for the first
// time is shown unless `--classes` named others.
struct TrackControls {
  bool show = true;
  bool lines = true;
  bool labels = true;
  std::map<std::string, bool> classes;  // every class of the tracks: shown or not
  bool window = false;                  // limit to [from_ns, to_ns]
  std::int64_t from_ns = 0, to_ns = 0;
  std::optional<std::int64_t> selected;

  // Adds the overlay's classes not seen before: shown when `initial` is nullopt or names them.
  void update_classes(const app::scene::TrackOverlay& overlay, const std::optional<std::set<std::string>>& initial);
  // The filter for the timeline's cursor (nullopt: live, everything up to now).
  app::scene::TrackFilter filter(std::optional<std::int64_t> at_time_ns) const;
};

} // namespace ave::app::viewer
