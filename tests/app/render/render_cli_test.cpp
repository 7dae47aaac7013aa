// `ave render` through the real `ave` program: output, sizes,
// exit codes 2 / 3 / 4.
#include "render_test_support.hpp"

#include "ave/app/scene/store_frames.hpp"
#include "ingest/store/store.hpp"
#include "ave/world/files/world_cache.hpp"
#include "ingest/store/world_records.hpp"
#include "test_support.hpp"

#include <cmath>
#include <fstream>
#include <iterator>

namespace ave::app::render::test {
namespace {

const std::string ave_program = AVE_CLI_PROGRAM;

world::model::WorldModel anchored_world() {
  world::model::WorldModel w = block_world();
  w.anchor.lat_deg = 43.7384;
  w.anchor.lon_deg = 7.4246;
  w.anchor.utm_zone = 32;
  w.anchor.northern_hemisphere = true;
  return w;
}

// From 60 m south of the anchor, 15 m above sea level, looking north and a little down.
std::string camera_south() {
  return std::to_string(43.7384 - 60.0 / 111132.0) + ",7.4246,15,0,-10,0,60";
}

TEST_F(RenderTest, CliRendersAPngFromPeoplesAngles) {
  ave::test::ScratchDir dir;
  world::files::write_world_cache(anchored_world(), dir / "w.aveworld");
  const auto out = dir / "view.png";
  const auto r = ave::test::run_process({ave_program, "render", "--world", (dir / "w.aveworld").string(), "--camera",
                                         camera_south(), "--out", out.string(), "--size", "320x180", "--style", "facades"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("wrote"), std::string::npos);
  const Rgba8Image img = read_image(out);
  EXPECT_EQ(img.width_px, 320);
  EXPECT_EQ(img.height_px, 180);
  // Looking north at the block: the centre is a building or the ground, the top row is sky.
  const std::uint8_t* centre = img.pixel(160, 120);
  EXPECT_FALSE(centre[0] == 158 && centre[1] == 189 && centre[2] == 219);
  const std::uint8_t* top = img.pixel(160, 0);
  EXPECT_EQ(top[0], 158);
  EXPECT_EQ(top[2], 219);
  // Yaw 180 looks south, away from the town: only ground and sky, different from the first image.
  const auto away = dir / "away.png";
  std::string cam = camera_south();
  cam.replace(cam.find(",0,-10,"), 7, ",180,-10,");
  ASSERT_EQ(ave::test::run_process({ave_program, "render", "--world", (dir / "w.aveworld").string(), "--camera", cam, "--out",
                                    away.string(), "--size", "320x180", "--style", "facades"})
                .exit_code,
            0);
  EXPECT_NE(read_image(away).rgba, img.rgba);
}

TEST(RenderCli, ExitCodes) {
  ave::test::ScratchDir dir;
  world::files::write_world_cache(anchored_world(), dir / "w.aveworld");
  const std::string world = (dir / "w.aveworld").string();
  // 2: bad command line.
  EXPECT_EQ(ave::test::run_process({ave_program, "render", "--world", world, "--out", (dir / "a.png").string()}).exit_code, 2);
  EXPECT_EQ(ave::test::run_process({ave_program, "render", "--world", world, "--camera", "1,2,3", "--out",
                                    (dir / "a.png").string()})
                .exit_code,
            2);
  EXPECT_EQ(ave::test::run_process({ave_program, "render", "--world", world, "--camera", camera_south(), "--style", "neon",
                                    "--out", (dir / "a.png").string()})
                .exit_code,
            2);
  EXPECT_EQ(ave::test::run_process({ave_program, "render", "--world", world, "--from-frame", "3", "--out",
                                    (dir / "a.png").string()})
                .exit_code,
            2);  // --from-frame without --db
  // 3: the world cannot be read (named in the message).
  std::ofstream(dir / "bad.aveworld") << "not a world";
  const auto bad = ave::test::run_process({ave_program, "render", "--world", (dir / "bad.aveworld").string(), "--camera",
                                           camera_south(), "--out", (dir / "a.png").string()});
  EXPECT_EQ(bad.exit_code, 3);
  EXPECT_NE(bad.err.find("bad.aveworld"), std::string::npos) << bad.err;
  EXPECT_EQ(ave::test::run_process({ave_program, "render", "--world", world, "--db", (dir / "none.db").string(),
                                    "--camera", camera_south(), "--out", (dir / "a.png").string()})
                .exit_code,
            3);  // the store does not exist
  // 4: the output cannot be written (needs a context; without one it is 1).
  const auto out = ave::test::run_process({ave_program, "render", "--world", world, "--camera", camera_south(), "--size",
                                           "64x36", "--out", (dir / "missing_dir" / "a.png").string()});
  EXPECT_TRUE(out.exit_code == 4 || out.exit_code == 1) << out.exit_code << " " << out.err;
}


// `ave render --tracks`: the store's tracks over the world, filtered by class and time.
TEST_F(RenderTest, CliDrawsTheStoresTracks) {
  ave::test::ScratchDir dir;
  const world::model::WorldModel world = anchored_world();
  world::files::write_world_cache(world, dir / "w.aveworld");
  const auto ground = [](double x, double y) { return 0.3 * std::sin(x / 17.0) * std::cos(y / 23.0); };  // ground_mesh
  {
    ingest::store::Store db = ingest::store::Store::open(dir / "ave.db");
    const std::int64_t world_id = ave::ingest::store::ensure_world_record(db, world.anchor, "block");
    ingest::store::Transaction tx(db);
    ingest::store::SessionRecord session;
    session.started_utc_ns = 1;
    const std::int64_t sid = db.add_session(session);
    const auto add = [&](const std::string& label, const std::vector<std::pair<Eigen::Vector2d, std::int64_t>>& points) {
      ingest::store::TrackRecord t;
      t.session_id = sid;
      t.label = label;
      const std::int64_t id = db.add_track(t);
      for (const auto& [xy, utc] : points) {
        ingest::store::TrackPointRecord p;
        p.track_id = id;
        p.world_id = world_id;
        p.utc_ns = utc;
        p.p_W_m = {xy.x(), xy.y(), ground(xy.x(), xy.y())};
        db.add_track_point(p);
      }
    };
    // In the street between the block's southern buildings, 35-50 m ahead of the camera.
    add("person", {{Eigen::Vector2d(2, -22), 10'000'000'000}, {Eigen::Vector2d(0, -12), 20'000'000'000}});
    add("car 1", {{Eigen::Vector2d(-4, -25), 15'000'000'000}});
    tx.commit();
  }
  const auto run_render = [&](std::vector<std::string> extra) {
    std::vector<std::string> cmd{ave_program, "render", "--world", (dir / "w.aveworld").string(), "--db",
                                 (dir / "ave.db").string(), "--camera", camera_south(), "--out",
                                 (dir / "t.png").string(), "--size", "320x180"};
    cmd.insert(cmd.end(), extra.begin(), extra.end());
    return ave::test::run_process(cmd);
  };
  const auto count = [&](int r, int g, int b) {
    const Rgba8Image img = read_image(dir / "t.png");
    std::size_t n = 0;
    for (std::size_t i = 0; i < img.rgba.size(); i += 4)
      n += std::abs(img.rgba[i] - r) <= 8 && std::abs(img.rgba[i + 1] - g) <= 8 && std::abs(img.rgba[i + 2] - b) <= 8 ? 1 : 0;
    return n;
  };
  // The viewer's class colours (viewer::class_colour) in 8 bits: people magenta, vehicles amber.
  const auto magenta = [&] { return count(242, 26, 217); };
  const auto amber = [&] { return count(255, 184, 0); };
  auto r = run_render({"--tracks"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("2 tracks"), std::string::npos) << r.out;
  EXPECT_GT(magenta(), 60u);
  EXPECT_GT(amber(), 60u);
  r = run_render({"--tracks", "--classes", "Car"});  // the class of "car 1", however it is spelt
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("1 tracks"), std::string::npos) << r.out;
  EXPECT_EQ(magenta(), 0u);
  EXPECT_GT(amber(), 60u);
  r = run_render({"--tracks", "--at-ns", "12000000000"});  // only the person's first sighting yet
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_GT(magenta(), 60u);
  EXPECT_EQ(amber(), 0u);
  ASSERT_EQ(run_render({}).exit_code, 0);
  EXPECT_EQ(magenta() + amber(), 0u);  // without --tracks: none
  // Bad command lines: exit 2.
  EXPECT_EQ(ave::test::run_process({ave_program, "render", "--world", (dir / "w.aveworld").string(), "--camera",
                                    camera_south(), "--out", (dir / "t.png").string(), "--tracks"})
                .exit_code,
            2);  // --tracks without --db
  EXPECT_EQ(run_render({"--classes", "car"}).exit_code, 2);  // --classes without --tracks
}

// End to end through the store: a frame whose image is the facade world seen from its pose is
// rendered from that frame (--from-frame) on the plain world with the store's frames projected:
// the result is the photo again.
TEST_F(RenderTest, CliFromFrameWithStoreProjectorsReproducesThePhoto) {
  ave::test::ScratchDir dir;
  const world::model::WorldModel world = anchored_world();
  world::files::write_world_cache(world, dir / "w.aveworld");
  const ViewCamera pc = look_at({-45, -50, 12}, {0, 0, 6}, 320, 240, 70);
  Rgba8Image photo;
  {
    SceneRenderer renderer(world);
    DrawOptions facades;
    facades.style = SurfaceStyle::procedural_facades;
    facades.lighting = false;
    photo = renderer.render_image(pc, facades);
  }
  write_png(dir / "photo.png", photo);
  std::ifstream in(dir / "photo.png", std::ios::binary);
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::int64_t frame_id = 0;
  {
    ingest::store::Store db = ingest::store::Store::open(dir / "ave.db");
    const std::int64_t world_id = ave::ingest::store::ensure_world_record(db, world.anchor, "block");
    const ingest::store::StoredImage image = db.put_image(bytes, "png");
    ingest::store::Transaction tx(db);
    ingest::store::SessionRecord session;
    session.started_utc_ns = 1;
    ingest::store::FrameRecord f;
    f.session_id = db.add_session(session);
    f.utc_ns = 1'000'000'000;
    f.image_sha256 = image.sha256;
    f.image_ext = "png";
    f.image_bytes = image.bytes;
    f.width_px = 320;
    f.height_px = 240;
    f.intrinsics = ingest::store::FrameIntrinsics{pc.intrinsics.fx_px, pc.intrinsics.fy_px, pc.intrinsics.cx_px,
                                          pc.intrinsics.cy_px, "test"};
    frame_id = db.add_frame(f).frame_id;
    ingest::store::PoseRecord pose;
    pose.world_id = world_id;
    pose.frame_id = frame_id;
    pose.source = ingest::store::PoseSource::manual;
    pose.p_W_m = {pc.pose.p_W_m.x(), pc.pose.p_W_m.y(), pc.pose.p_W_m.z()};
    pose.q_W_C = {pc.pose.q_W_C.w(), pc.pose.q_W_C.x(), pc.pose.q_W_C.y(), pc.pose.q_W_C.z()};
    db.add_pose(pose);
    tx.commit();
  }
  const auto out = dir / "again.png";
  const auto r = ave::test::run_process({ave_program, "render", "--world", (dir / "w.aveworld").string(), "--db",
                                         (dir / "ave.db").string(), "--from-frame", std::to_string(frame_id), "--out",
                                         out.string(), "--size", "320x100", "--style", "plain"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("1 projectors"), std::string::npos) << r.out;
  const Rgba8Image again = read_image(out);
  ASSERT_EQ(again.width_px, 320);
  ASSERT_EQ(again.height_px, 240);  // the frame's aspect, not --size's
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < photo.rgba.size(); i += 4) {
    if (photo.rgba[i] == 158 && photo.rgba[i + 1] == 189 && photo.rgba[i + 2] == 219) continue;  // sky
    ++n;
    for (std::size_t c = 0; c < 3; ++c) sum += std::abs(photo.rgba[i + c] - again.rgba[i + c]);
  }
  ASSERT_GT(n, 320u * 240u / 3);
  EXPECT_LT(sum / (3.0 * static_cast<double>(n)), 2.0);
  // --no-projectors: the plain world.
  const auto bare = ave::test::run_process({ave_program, "render", "--world", (dir / "w.aveworld").string(), "--db",
                                            (dir / "ave.db").string(), "--from-frame", std::to_string(frame_id),
                                            "--out", out.string(), "--size", "320x100", "--style", "plain",
                                            "--no-projectors"});
  ASSERT_EQ(bare.exit_code, 0) << bare.err;
  const Rgba8Image bare_img = read_image(out);
  const std::uint8_t* g = bare_img.pixel(160, 200);  // lit plain grey: r = g = b
  EXPECT_EQ(g[0], g[1]);
  EXPECT_EQ(g[1], g[2]);
  EXPECT_NE(bare_img.rgba, again.rgba);
  // A frame that does not exist: exit 3.
  EXPECT_EQ(ave::test::run_process({ave_program, "render", "--world", (dir / "w.aveworld").string(), "--db",
                                    (dir / "ave.db").string(), "--from-frame", "999", "--out", out.string()})
                .exit_code,
            3);

  // Persistence: `ave bake` paints the photo onto the surfaces and saves the textures with the
  // store; a later render without projectors (a new process) still shows the photo there.
  const auto bake = ave::test::run_process({ave_program, "bake", "--world", (dir / "w.aveworld").string(), "--db",
                                            (dir / "ave.db").string(), "--world-name", "block"});
  ASSERT_EQ(bake.exit_code, 0) << bake.err;
  EXPECT_NE(bake.out.find("baked 1 projectors"), std::string::npos) << bake.out;
  {
    const ingest::store::Store db = ingest::store::Store::open(dir / "ave.db", {ingest::store::OpenMode::read_only});
    EXPECT_TRUE(db.info(true).ok());
    const auto worlds = db.worlds();
    ASSERT_EQ(worlds.size(), 1u);
    EXPECT_FALSE(db.surface_textures(worlds[0].id).empty());
  }
  const auto baked = ave::test::run_process({ave_program, "render", "--world", (dir / "w.aveworld").string(), "--db",
                                             (dir / "ave.db").string(), "--from-frame", std::to_string(frame_id),
                                             "--out", out.string(), "--size", "320x100", "--style", "plain",
                                             "--no-projectors", "--no-baked"});
  ASSERT_EQ(baked.exit_code, 0) << baked.err;
  EXPECT_EQ(read_image(out).rgba, bare_img.rgba);  // --no-baked: the plain world exactly
  const auto persisted = ave::test::run_process({ave_program, "render", "--world", (dir / "w.aveworld").string(), "--db",
                                                 (dir / "ave.db").string(), "--from-frame", std::to_string(frame_id),
                                                 "--out", out.string(), "--size", "320x100", "--style", "plain",
                                                 "--no-projectors"});
  ASSERT_EQ(persisted.exit_code, 0) << persisted.err;
  EXPECT_EQ(persisted.out.find("0 baked surfaces"), std::string::npos) << persisted.out;
  const Rgba8Image from_bake = read_image(out);
  double baked_sum = 0;
  for (std::size_t i = 0; i < photo.rgba.size(); i += 4) {
    if (photo.rgba[i] == 158 && photo.rgba[i + 1] == 189 && photo.rgba[i + 2] == 219) continue;
    for (std::size_t c = 0; c < 3; ++c) baked_sum += std::abs(photo.rgba[i + c] - from_bake.rgba[i + c]);
  }
  // The atlas (0.25 m texels) is coarser than the photo seen from its own camera, so this is
  // looser than the live projection's 2 levels, yet far from the plain world's difference.
  double bare_sum = 0;
  for (std::size_t i = 0; i < photo.rgba.size(); i += 4) {
    if (photo.rgba[i] == 158 && photo.rgba[i + 1] == 189 && photo.rgba[i + 2] == 219) continue;
    for (std::size_t c = 0; c < 3; ++c) bare_sum += std::abs(photo.rgba[i + c] - bare_img.rgba[i + c]);
  }
  EXPECT_LT(baked_sum / (3.0 * static_cast<double>(n)), 12.0);
  EXPECT_LT(baked_sum, bare_sum / 3.0);
}

} // namespace
} // namespace ave::app::render::test
