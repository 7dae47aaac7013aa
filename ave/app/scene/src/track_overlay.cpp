#include "ave/app/scene/track_overlay.hpp"

#include "ave/app/scene/store_frames.hpp"
#include "ingest/store/store.hpp"
#include "ingest/store/world_records.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>

namespace ave::app::scene {
namespace {

bool sighting_earlier(const TrackSighting& a, const TrackSighting& b) {
  return a.time_ns != b.time_ns ? a.time_ns < b.time_ns : a.point_id < b.point_id;
}

} // namespace

std::string track_class(std::string_view label) {
  std::size_t i = 0;
  while (i < label.size() && std::isspace(static_cast<unsigned char>(label[i])) != 0) ++i;
  std::string out;
  for (; i < label.size() && std::isspace(static_cast<unsigned char>(label[i])) == 0; ++i)
    out.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(label[i]))));
  return out.empty() ? std::string("unlabelled") : out;
}

ClassGroup class_group(std::string_view c) {
  static constexpr std::array<std::string_view, 5> people{"person", "pedestrian", "people", "rider", "human"};
  static constexpr std::array<std::string_view, 11> vehicles{"car",   "truck", "bus",      "motorcycle", "bicycle", "train",
                                                             "boat",  "airplane", "vehicle", "van",     "motorbike"};
  if (std::find(people.begin(), people.end(), c) != people.end()) return ClassGroup::person;
  if (std::find(vehicles.begin(), vehicles.end(), c) != vehicles.end()) return ClassGroup::vehicle;
  return ClassGroup::other;
}

bool TrackFilter::shows_class(const std::string& object_class) const {
  return !classes || classes->contains(object_class);
}

bool TrackFilter::shows_time(std::int64_t t_ns) const {
  if (from_ns && t_ns < *from_ns) return false;
  if (to_ns && t_ns > *to_ns) return false;
  if (at_time_ns && t_ns > *at_time_ns) return false;
  return true;
}

std::span<const TrackSighting> ShownTrack::sightings() const {
  return std::span<const TrackSighting>(track->sightings).subspan(begin, end - begin);
}

TrackOverlay::TrackOverlay(std::vector<Track> tracks) : tracks_(std::move(tracks)) {
  std::sort(tracks_.begin(), tracks_.end(), [](const Track& a, const Track& b) { return a.track_id < b.track_id; });
  for (Track& t : tracks_) std::stable_sort(t.sightings.begin(), t.sightings.end(), sighting_earlier);
}

const Track* TrackOverlay::find(std::int64_t track_id) const {
  const auto it = std::lower_bound(tracks_.begin(), tracks_.end(), track_id,
                                   [](const Track& t, std::int64_t id) { return t.track_id < id; });
  return it != tracks_.end() && it->track_id == track_id ? &*it : nullptr;
}

std::size_t TrackOverlay::sighting_count() const {
  std::size_t n = 0;
  for (const Track& t : tracks_) n += t.sightings.size();
  return n;
}

std::vector<std::string> TrackOverlay::classes() const {
  std::set<std::string> s;
  for (const Track& t : tracks_) s.insert(t.object_class);
  return {s.begin(), s.end()};
}

std::optional<std::int64_t> TrackOverlay::start_ns() const {
  std::optional<std::int64_t> out;
  for (const Track& t : tracks_)
    if (!t.sightings.empty()) out = out ? std::min(*out, t.first_ns()) : t.first_ns();
  return out;
}

std::optional<std::int64_t> TrackOverlay::end_ns() const {
  std::optional<std::int64_t> out;
  for (const Track& t : tracks_)
    if (!t.sightings.empty()) out = out ? std::max(*out, t.last_ns()) : t.last_ns();
  return out;
}

std::vector<ShownTrack> TrackOverlay::shown(const TrackFilter& filter) const {
  std::vector<ShownTrack> out;
  for (const Track& t : tracks_) {
    if (!filter.shows_class(t.object_class)) continue;
    // Sightings are in time order and the time filter is an interval: the shown ones are one run.
    const auto& s = t.sightings;
    std::size_t b = 0;
    while (b < s.size() && !filter.shows_time(s[b].time_ns)) ++b;
    std::size_t e = b;
    while (e < s.size() && filter.shows_time(s[e].time_ns)) ++e;
    if (e > b) out.push_back({&t, b, e});
  }
  return out;
}

TrackOverlay load_tracks(const ingest::store::Store& store, const world::model::WorldModel& world, const TrackLoadOptions& options,
                         TrackLoadReport* report) {
  const std::vector<std::int64_t> ids = ingest::store::world_record_ids(store, world.anchor);
  const std::set<std::int64_t> worlds(ids.begin(), ids.end());
  TrackLoadReport r;
  std::vector<Track> tracks;
  const std::vector<ingest::store::TrackRecord> records =
      options.session_id ? store.tracks_of_session(*options.session_id) : store.tracks();
  for (const ingest::store::TrackRecord& rec : records) {
    Track t;
    t.track_id = rec.id;
    t.session_id = rec.session_id;
    t.label = rec.label;
    t.object_class = track_class(rec.label);
    for (const ingest::store::TrackPointRecord& p : store.track_points(rec.id)) {
      if (!worlds.contains(p.world_id)) {
        ++r.points_in_other_worlds;
        continue;
      }
      const std::optional<std::int64_t> time = p.utc_ns ? p.utc_ns : p.host_ns;
      if (!time) continue;  // the store refuses such points; an older file might still hold one
      const Eigen::Vector3d pos(p.p_W_m[0], p.p_W_m[1], p.p_W_m[2]);
      if (!pos.allFinite()) continue;
      t.sightings.push_back({p.id, *time, p.utc_ns.has_value(), pos, p.detection_id, p.device_id});
    }
    r.points += t.sightings.size();
    tracks.push_back(std::move(t));
  }
  r.tracks = tracks.size();
  if (r.points_in_other_worlds > 0)
    spdlog::debug("{}: {} track points belong to another world and are not shown", store.database_path().string(),
                  r.points_in_other_worlds);
  if (report != nullptr) *report = r;
  return TrackOverlay(std::move(tracks));
}

struct StoreTrackSource::Impl {
  ingest::store::Store store;
  world::model::WorldModel world;  // the anchor only
  TrackLoadOptions options;
};

StoreTrackSource::StoreTrackSource(const std::filesystem::path& database, const world::model::WorldModel& world,
                                   TrackLoadOptions options) {
  ingest::store::OpenOptions open;
  open.mode = ingest::store::OpenMode::read_only;
  world::model::WorldModel anchor_only;
  anchor_only.anchor = world.anchor;
  impl_ = std::make_unique<Impl>(Impl{ingest::store::Store::open(database, open), std::move(anchor_only), options});
}

StoreTrackSource::~StoreTrackSource() = default;
StoreTrackSource::StoreTrackSource(StoreTrackSource&&) noexcept = default;
StoreTrackSource& StoreTrackSource::operator=(StoreTrackSource&&) noexcept = default;

TrackOverlay StoreTrackSource::load(TrackLoadReport* report) const {
  return load_tracks(impl_->store, impl_->world, impl_->options, report);
}

std::string StoreTrackSource::describe() const {
  return impl_->options.session_id
             ? fmt::format("tracks of session {} in {}", *impl_->options.session_id, impl_->store.database_path().string())
             : fmt::format("tracks in {}", impl_->store.database_path().string());
}

} // namespace ave::app::scene
