#pragma once
// Baked textures (projected photos painted onto a building or the terrain) saved with the store:
// the colour as a PNG and the per-texel source map as a 16-bit PNG in the store's image
// directory, with a `surface_textures` row naming both and the frames the map refers to.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace ave::ingest::store {
class Store;
}

namespace ave::app::scene {

struct SurfaceTexture {
  std::string surface;  // the building's OSM id ("w123") or "terrain"
  int width_px = 0, height_px = 0;
  std::vector<std::uint8_t> rgba;          // width*height*4, top row first
  std::vector<std::int32_t> source_index;  // width*height; -1: no frame painted the texel
  struct Source {
    std::int64_t frame_id = 0;
    std::int64_t time_ns = 0;
  };
  std::vector<Source> sources;  // at most 65535
};

// Writes every texture (image files first, then all rows in one transaction). Throws
// std::invalid_argument for inconsistent sizes or indices, ave::base::core::OutputError when the store
// cannot be written (nothing of the batch is then recorded).
void save_surface_textures(ingest::store::Store& store, std::int64_t world_id, const std::vector<SurfaceTexture>& textures);

// Reads them back. Throws ave::base::core::InputError naming the image file when one is missing or corrupt.
std::vector<SurfaceTexture> load_surface_textures(const ingest::store::Store& store, std::int64_t world_id);

} // namespace ave::app::scene
