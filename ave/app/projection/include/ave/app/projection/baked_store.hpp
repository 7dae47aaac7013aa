#pragma once
// Between the renderer and the store: baked projections (render::BakedSurface, per building and
// terrain) saved as the store's surface textures (scene::SurfaceTexture, schema v2) and loaded
// back, so the world stays textured from one session to the next.
#include "ave/app/render/scene_renderer.hpp"
#include "ave/world/model/world_model.hpp"

#include <cstddef>
#include <cstdint>
#include <optional>

namespace ave::ingest::store {
class Store;
}

namespace ave::app::projection {

// Saves every baked surface of `renderer` under `world_id` (replacing what the store had for the
// same surfaces). Returns how many were written. Throws ave::base::core::OutputError when the store cannot be
// written; nothing of the batch is then recorded.
std::size_t save_baked_surfaces(ingest::store::Store& store, std::int64_t world_id, const app::render::SceneRenderer& renderer);

// Loads the store's baked surfaces of this world (the first of its world records that has any)
// into `renderer`. Returns how many were loaded; surfaces of buildings this world lacks, or of
// another size, are skipped with a warning. Throws ave::base::core::InputError naming a missing or corrupt file.
std::size_t load_baked_surfaces(const ingest::store::Store& store, const world::model::WorldModel& world, app::render::SceneRenderer& renderer);

} // namespace ave::app::projection
