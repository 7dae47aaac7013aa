#include "ave/app/projection/baked_store.hpp"

#include "ave/base/core/error.hpp"
#include "ave/app/scene/store_frames.hpp"
#include "ave/app/scene/surface_textures.hpp"
#include "ingest/store/store.hpp"
#include "ingest/store/world_records.hpp"

#include <spdlog/spdlog.h>

#include <stdexcept>

namespace ave::app::projection {
namespace {

// OSM's own short form ("w123", "r45"), and back; "terrain" for the ground.
std::string surface_name(const std::optional<world::model::OsmId>& building) { return building ? building->to_string() : "terrain"; }

std::optional<std::optional<world::model::OsmId>> parse_surface(const std::string& name) {
  if (name == "terrain") return std::optional<world::model::OsmId>();
  if (name.size() < 2) return std::nullopt;
  world::model::OsmId id;
  switch (name[0]) {
    case 'n': id.type = world::model::OsmType::node; break;
    case 'w': id.type = world::model::OsmType::way; break;
    case 'r': id.type = world::model::OsmType::relation; break;
    default: return std::nullopt;
  }
  try {
    std::size_t used = 0;
    id.id = std::stoll(name.substr(1), &used);
    if (used != name.size() - 1) return std::nullopt;
  } catch (const std::exception&) {
    return std::nullopt;
  }
  return std::optional<world::model::OsmId>(id);
}

} // namespace

std::size_t save_baked_surfaces(ingest::store::Store& store, std::int64_t world_id, const app::render::SceneRenderer& renderer) {
  std::vector<app::scene::SurfaceTexture> textures;
  for (const auto& b : renderer.baked_surfaces()) {
    app::scene::SurfaceTexture t;
    t.surface = surface_name(b.building);
    t.width_px = b.colour.width_px;
    t.height_px = b.colour.height_px;
    t.rgba = b.colour.rgba;
    t.source_index = b.source_index;
    for (const auto& s : b.sources) t.sources.push_back({s.frame_id, s.time_ns});
    textures.push_back(std::move(t));
  }
  app::scene::save_surface_textures(store, world_id, textures);
  spdlog::info("{}: saved {} baked surfaces", store.database_path().string(), textures.size());
  return textures.size();
}

std::size_t load_baked_surfaces(const ingest::store::Store& store, const world::model::WorldModel& world, app::render::SceneRenderer& renderer) {
  for (const auto world_id : ingest::store::world_record_ids(store, world.anchor)) {
    const auto textures = app::scene::load_surface_textures(store, world_id);
    if (textures.empty()) continue;
    std::vector<app::render::BakedSurface> surfaces;
    for (const auto& t : textures) {
      const auto surface = parse_surface(t.surface);
      if (!surface) {
        spdlog::warn("{}: baked surface '{}' is not an OSM id; skipped", store.database_path().string(), t.surface);
        continue;
      }
      app::render::BakedSurface b;
      b.building = *surface;
      b.colour.width_px = t.width_px;
      b.colour.height_px = t.height_px;
      b.colour.rgba = t.rgba;
      b.source_index = t.source_index;
      for (const auto& s : t.sources) b.sources.push_back({s.frame_id, s.time_ns});
      surfaces.push_back(std::move(b));
    }
    std::size_t loaded = 0;
    try {
      const std::size_t skipped = renderer.load_baked_surfaces(surfaces);
      loaded = surfaces.size() - std::min(skipped, surfaces.size());
      if (skipped > 0)
        spdlog::warn("{}: {} baked surfaces name buildings this world does not have; skipped", store.database_path().string(), skipped);
    } catch (const std::invalid_argument& e) {
      throw base::core::InputError(store.database_path().string(), std::string("baked surfaces do not fit this world: ") + e.what());
    }
    spdlog::info("{}: loaded {} baked surfaces (world record {})", store.database_path().string(), loaded, world_id);
    return loaded;
  }
  return 0;
}

} // namespace ave::app::projection
