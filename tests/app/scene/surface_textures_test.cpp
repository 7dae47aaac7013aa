#include "ave/base/core/error.hpp"
#include "ave/app/scene/store_frames.hpp"
#include "ave/app/scene/surface_textures.hpp"
#include "ingest/store/store.hpp"
#include "ingest/store/world_records.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <fstream>

namespace {

using namespace ave;

app::scene::SurfaceTexture make_texture(const std::string& name, int w, int h, std::uint8_t seed) {
  app::scene::SurfaceTexture t;
  t.surface = name;
  t.width_px = w;
  t.height_px = h;
  t.sources = {{11, 1000}, {12, 2000}};
  for (int i = 0; i < w * h; ++i) {
    for (int c = 0; c < 4; ++c) t.rgba.push_back(static_cast<std::uint8_t>(seed + i * 7 + c * 31));
    t.source_index.push_back(i % 3 - 1);
  }
  return t;
}

TEST(SurfaceTextures, SaveLoadRoundTripAndNewerReplaces) {
  test::ScratchDir dir;
  auto store = ingest::store::Store::open(dir / "ave.db");
  world::model::WorldModel w;
  w.anchor = {43.7, 7.4, 32, true, 0, 0};
  const auto world_id = ave::ingest::store::ensure_world_record(store, w.anchor, "m");
  const std::vector<app::scene::SurfaceTexture> in{make_texture("w123", 17, 9, 1), make_texture("terrain", 4, 4, 9)};
  app::scene::save_surface_textures(store, world_id, in);
  auto out = app::scene::load_surface_textures(store, world_id);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].surface, "terrain");  // by surface name
  EXPECT_EQ(out[1].surface, "w123");
  EXPECT_EQ(out[1].rgba, in[0].rgba);
  EXPECT_EQ(out[1].source_index, in[0].source_index);
  ASSERT_EQ(out[1].sources.size(), 2u);
  EXPECT_EQ(out[1].sources[1].frame_id, 12);
  EXPECT_EQ(out[1].sources[1].time_ns, 2000);

  app::scene::save_surface_textures(store, world_id, {make_texture("w123", 5, 5, 3)});
  out = app::scene::load_surface_textures(store, world_id);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[1].width_px, 5);
  EXPECT_TRUE(store.info(true).ok());
  EXPECT_EQ(store.info().orphan_images, 2);  // the replaced w123 files stay until a cleanup
}

TEST(SurfaceTextures, InvalidInputIsRejectedBeforeAnythingIsWritten) {
  test::ScratchDir dir;
  auto store = ingest::store::Store::open(dir / "ave.db");
  world::model::WorldModel w;
  w.anchor = {43.7, 7.4, 32, true, 0, 0};
  const auto world_id = ave::ingest::store::ensure_world_record(store, w.anchor, "m");
  auto bad = make_texture("w1", 3, 3, 0);
  bad.source_index[4] = 5;  // only 2 sources
  EXPECT_THROW(app::scene::save_surface_textures(store, world_id, {make_texture("w2", 2, 2, 0), bad}), std::invalid_argument);
  EXPECT_TRUE(app::scene::load_surface_textures(store, world_id).empty());
  auto wrong = make_texture("w1", 3, 3, 0);
  wrong.rgba.pop_back();
  EXPECT_THROW(app::scene::save_surface_textures(store, world_id, {wrong}), std::invalid_argument);
}

TEST(SurfaceTextures, CorruptFileIsNamed) {
  test::ScratchDir dir;
  auto store = ingest::store::Store::open(dir / "ave.db");
  world::model::WorldModel w;
  w.anchor = {43.7, 7.4, 32, true, 0, 0};
  const auto world_id = ave::ingest::store::ensure_world_record(store, w.anchor, "m");
  app::scene::save_surface_textures(store, world_id, {make_texture("w9", 6, 6, 0)});
  const auto row = store.surface_textures(world_id).at(0);
  const auto path = store.image_path(row.colour_sha256, row.colour_ext);
  std::filesystem::permissions(path, std::filesystem::perms::owner_write, std::filesystem::perm_options::add);
  { std::ofstream(path, std::ios::binary | std::ios::trunc) << "not a png"; }
  try {
    app::scene::load_surface_textures(store, world_id);
    FAIL() << "expected InputError";
  } catch (const base::core::InputError& e) {
    EXPECT_EQ(e.input(), path.string());
  }
  std::filesystem::remove(path);
  EXPECT_THROW(app::scene::load_surface_textures(store, world_id), base::core::InputError);
}

} // namespace
