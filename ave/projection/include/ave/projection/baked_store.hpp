#pragma once
// Between the renderer and the store: baked projections (render::BakedSurface, per building and
// terrain) saved as the store's surface textures (scene::SurfaceTexture, schema v2) and loaded
// back, so the world stays textured from one session to the next.
#include "ave/render/scene_renderer.hpp"
#include "ave/world/world_model.hpp"

#include <cstddef>
#include <cstdint>
#include <optional>

namespace ave::store {
class Store;
}

namespace ave::projection {

// Saves every baked surface of `renderer` under `world_id` (replacing what the store had for the
// same surfaces). Returns how many were written. Throws ave::OutputError when the store cannot be
// written; nothing of the batch is then recorded.
std::size_t save_baked_surfaces(store::Store& store, std::int64_t world_id, const render::SceneRenderer& renderer);

// Loads the store's baked surfaces of this world (the first of its world records that has any)
// into `renderer`. Returns how many were loaded; surfaces of buildings this world lacks, or of
// another size, are skipped with a warning. Throws ave::InputError naming a missing or corrupt file.
std::size_t load_baked_surfaces(const store::Store& store, const world::WorldModel& world, render::SceneRenderer& renderer);

} // namespace ave::projection
