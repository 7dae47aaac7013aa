// `ave log synth --out LOG.mcap [--world W.aveworld] [--scenario pan|walk] [--seed N] [--duration-s S]`:
// the fusion simulator's phone as the daemon would have recorded it: a HELLO, every gyroscope,
// accelerometer, magnetometer and GNSS sample with both clocks, and photos rendered by the
// synthetic camera (procedural facades) from the phone's true poses; the session description
// (clock anchor, world) as the log's "ave.session" metadata. Without --world the synthetic town
// is built (deterministic), so the log needs nothing outside the project.
#include "log_synth_command.hpp"

#include "commands.hpp"

#include "ave/base/core/error.hpp"
#include "ingest/synthetic/synthetic_phone.hpp"
#include "ave/app/synthetic/synthetic_session.hpp"
#include "ingest/pipeline/session_description.hpp"
#include "ingest/recording/device_log.hpp"
#include "ave/app/render/gl_context.hpp"
#include "ave/app/render/scene_renderer.hpp"
#include "ave/world/build/world_builder.hpp"
#include "ave/world/synth/synth_town.hpp"
#include "ave/world/files/world_cache.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

namespace ave::app::cli {
namespace {

namespace fs = std::filesystem;

struct SynthOptions {
  std::string out;
  std::string world;  // .aveworld; empty: the synthetic town
  std::string scenario = "pan";
  std::uint64_t seed = 1;
  double duration_s = 30.0;
  double photo_interval_s = 3.0;
  double convergence_s = 10.0;
  int width_px = 360, height_px = 480;
  std::string truth_out;
};

void run_synth(const SynthOptions& o) {
  world::model::WorldModel model;
  std::string world_name;
  if (o.world.empty()) {
    const fs::path dir = fs::path(o.out).parent_path() / (fs::path(o.out).stem().string() + ".town");
    const auto town = world::synth::write_synth_town(dir);
    world::build::WorldBuildOptions wo;
    wo.osm_file = town.osm_file;
    wo.dem_file = town.dem_file;
    model = world::build::build_world(wo, {}).world;
    world_name = "synth-town";
    fs::remove_all(dir);
  } else {
    model = world::files::read_world_cache(o.world);
    world_name = fs::path(o.world).stem().string();
  }
  auto context = app::render::OffscreenContext::create();
  app::render::SceneRenderer facades(model);

  ingest::synthetic::SyntheticPhoneOptions po;
  po.scenario = o.scenario == "walk" ? fusion::sim::Scenario::walk : fusion::sim::Scenario::pan;
  po.duration_s = o.duration_s;
  po.seed = o.seed;
  po.anchor = base::geo::Geodetic{model.anchor.lat_deg, model.anchor.lon_deg};
  po.zone = base::geo::UtmZone{model.anchor.utm_zone, model.anchor.northern_hemisphere};
  po.start_W_m = app::synthetic::synthetic_standing_point(model, facades);
  po.photo_interval_s = o.photo_interval_s;
  po.convergence_s = o.convergence_s;
  po.photo_width_px = o.width_px;
  po.photo_height_px = o.height_px;
  auto render = [&](const world::camera::CameraPose& pose, const world::camera::CameraIntrinsics& k) {
    return app::synthetic::render_synthetic_photo_jpeg(facades, pose, k, 90);
  };
  spdlog::info("log synth: simulating {} s of a {} phone at W ({:.1f}, {:.1f}, {:.1f}) m in '{}'", o.duration_s, o.scenario,
               po.start_W_m.x(), po.start_W_m.y(), po.start_W_m.z(), world_name);
  const ingest::synthetic::SyntheticPhoneLog log = ingest::synthetic::simulate_phone(po, render);

  ingest::pipeline::SessionDescription session;
  session.clock_anchor = {log.utc_ns_at_host_epoch, log.host_epoch_ns};
  session.world.name = world_name;
  session.world.anchor_lat_deg = model.anchor.lat_deg;
  session.world.anchor_lon_deg = model.anchor.lon_deg;
  session.world.utm_zone = model.anchor.utm_zone;
  session.world.northern = model.anchor.northern_hemisphere;
  session.label = fmt::format("simulated phone ({}, seed {}, {} s)", o.scenario, o.seed, o.duration_s);

  ingest::recording::DeviceLogOptions lo;
  lo.mcap.compression = ingest::recording::Compression::zstd;
  lo.mcap.compression_level = 19;  // committed files: small matters more than write speed
  ingest::recording::DeviceLogWriter writer;
  writer.open(o.out, lo);
  writer.add_metadata(ingest::pipeline::session_metadata_name, ingest::pipeline::to_metadata(session));
  for (const auto& m : log.messages) writer.write(m);
  writer.close();

  if (!o.truth_out.empty()) {
    nlohmann::json truth = nlohmann::json::array();
    for (const auto& t : log.truth) {
      const auto& q = t.true_pose.q_W_C;
      const auto& p = t.true_pose.p_W_m;
      truth.push_back({{"device_frame_number", t.device_frame_number},
                       {"p_W_m", {p.x(), p.y(), p.z()}},
                       {"q_W_C", {q.w(), q.x(), q.y(), q.z()}}});
    }
    std::ofstream out(o.truth_out);
    out << truth.dump(1) << "\n";
    if (!out) throw base::core::OutputError(o.truth_out, "cannot write the truth file");
  }
  std::printf("%s: %zu messages, %zu photos, %lld bytes\n", o.out.c_str(), log.messages.size(), log.truth.size(),
              static_cast<long long>(fs::file_size(o.out)));
}

} // namespace

void register_log_synth_command(CLI::App& log_cmd) {
  auto o = std::make_shared<SynthOptions>();
  CLI::App* synth = log_cmd.add_subcommand("synth", "Write a replay log of a simulated phone with synthetic-camera photos");
  synth->add_option("--out", o->out, "The log to write (.mcap)")->required();
  synth->add_option("--world", o->world, "World cache (.aveworld); default: AVE's synthetic town");
  synth->add_option("--scenario", o->scenario, "pan (standing, looking around) or walk")->check(CLI::IsMember({"pan", "walk"}));
  synth->add_option("--seed", o->seed, "Same seed, same log")->capture_default_str();
  synth->add_option("--duration-s", o->duration_s, "Length of the session, (0, 3600]")->capture_default_str();
  synth->add_option("--photo-interval-s", o->photo_interval_s, "Seconds between photos")->capture_default_str();
  synth->add_option("--convergence-s", o->convergence_s, "No photos before this many seconds (the filters settle)")
      ->capture_default_str();
  synth->add_option("--width", o->width_px, "Photo width, pixels")->capture_default_str();
  synth->add_option("--height", o->height_px, "Photo height, pixels")->capture_default_str();
  synth->add_option("--truth-out", o->truth_out, "Also write the photos' true poses (JSON)");
  synth->callback([o] { run_synth(*o); });
}

} // namespace ave::app::cli
