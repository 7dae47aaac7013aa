#pragma once
// Tracks of the store as the viewer and `ave render` draw them: each object a marker at its
// latest shown sighting, each track a line through its sightings, filtered by class and time.
// GL-free. Positions are in the world frame W (x east, y grid north, z up, metres); times are
// int64 ns on the frames' clock rule (utc_ns when the point has it, else host_ns), so the
// timeline's cursor filters frames and tracks alike.
#include "ave/world/model/world_model.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace ave::ingest::store {
class Store;
}

namespace ave::app::scene {

// One track point: where and when the object was seen.
struct TrackSighting {
  std::int64_t point_id = 0;  // the store's track_points id
  std::int64_t time_ns = 0;   // utc_ns when the point has it, else host_ns
  bool utc = false;           // whether time_ns is UTC (else the host's monotonic clock)
  Eigen::Vector3d p_W_m = Eigen::Vector3d::Zero();
  std::optional<std::int64_t> detection_id, device_id;

  bool operator==(const TrackSighting&) const = default;
};

struct Track {
  std::int64_t track_id = 0;
  std::int64_t session_id = 0;
  std::string label;         // as stored, e.g. "person", "car 3"
  std::string object_class;  // track_class(label): "person", "car"
  std::vector<TrackSighting> sightings;  // by (time_ns, point_id)

  std::int64_t first_ns() const { return sightings.empty() ? 0 : sightings.front().time_ns; }
  std::int64_t last_ns() const { return sightings.empty() ? 0 : sightings.back().time_ns; }
  bool operator==(const Track&) const = default;
};

// The class a track's label names: its first word, lower-cased ("Car 3" -> "car"); "unlabelled"
// for an empty label.
std::string track_class(std::string_view label);

// What colour family a class is drawn in: people and vehicles must be told apart at a glance.
enum class ClassGroup { person, vehicle, other };
// "person", "pedestrian", "people", "rider" -> person; COCO's vehicles (car, truck, bus,
// motorcycle, bicycle, train, boat, airplane) and "vehicle", "van" -> vehicle; the rest other.
ClassGroup class_group(std::string_view object_class);

// Which points are shown. A point is shown when its class is shown, its time is within
// [from_ns, to_ns] (each bound optional) and not after at_time_ns (the timeline's cursor; nullopt
// when the timeline follows the live end: everything).
struct TrackFilter {
  std::optional<std::set<std::string>> classes;  // nullopt: every class
  std::optional<std::int64_t> from_ns, to_ns;
  std::optional<std::int64_t> at_time_ns;

  bool shows_class(const std::string& object_class) const;
  bool shows_time(std::int64_t t_ns) const;
};

// A track with the contiguous run of its sightings that the filter shows (never empty).
struct ShownTrack {
  const Track* track = nullptr;
  std::size_t begin = 0, end = 0;  // sightings [begin, end)

  std::span<const TrackSighting> sightings() const;
  // The marker's sighting: the latest one shown.
  const TrackSighting& current() const { return track->sightings[end - 1]; }
};

class TrackOverlay {
public:
  TrackOverlay() = default;
  // Tracks without sightings are kept (they are listed) but never shown. Sorted by track id.
  explicit TrackOverlay(std::vector<Track> tracks);

  const std::vector<Track>& tracks() const { return tracks_; }
  bool empty() const { return tracks_.empty(); }
  const Track* find(std::int64_t track_id) const;
  std::size_t sighting_count() const;
  // The distinct classes of the tracks, sorted.
  std::vector<std::string> classes() const;
  // The earliest and latest sighting times; nullopt when there are no sightings.
  std::optional<std::int64_t> start_ns() const;
  std::optional<std::int64_t> end_ns() const;

  // The tracks with at least one sighting shown, by track id; the ShownTracks point into this
  // overlay, valid until it is changed or destroyed.
  std::vector<ShownTrack> shown(const TrackFilter& filter) const;

  bool operator==(const TrackOverlay&) const = default;

private:
  std::vector<Track> tracks_;
};

struct TrackLoadOptions {
  std::optional<std::int64_t> session_id;  // only this session's tracks; nullopt: all sessions
};

struct TrackLoadReport {
  std::size_t tracks = 0, points = 0;
  std::size_t points_in_other_worlds = 0;  // points of a world record with another anchor: skipped
};

// The store's tracks with their points in `world` (the world records whose anchor and zone are
// the world's, as for poses). An unknown session has no tracks: the overlay is empty.
TrackOverlay load_tracks(const ingest::store::Store& store, const world::model::WorldModel& world, const TrackLoadOptions& options = {},
                         TrackLoadReport* report = nullptr);

// The viewer's source of tracks in a store another process may be writing (a live session):
// the database stays open read-only; each load() reads the tracks afresh.
class StoreTrackSource {
public:
  // Opens the database read-only. Throws ave::base::core::InputError naming it.
  StoreTrackSource(const std::filesystem::path& database, const world::model::WorldModel& world, TrackLoadOptions options = {});
  ~StoreTrackSource();
  StoreTrackSource(StoreTrackSource&&) noexcept;
  StoreTrackSource& operator=(StoreTrackSource&&) noexcept;

  TrackOverlay load(TrackLoadReport* report = nullptr) const;
  std::string describe() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

} // namespace ave::app::scene
