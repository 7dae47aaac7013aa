// `ave demo`: the main job on its default input, and `ave world synth`.
#include "commands.hpp"

#include "ave/base/core/atomic_file.hpp"
#include "ave/base/core/json_text.hpp"
#include "ave/base/core/error.hpp"
#include "ave/base/core/temp_dir.hpp"
#include "ave/app/scene/live_source.hpp"
#include "ave/app/viewer/viewer.hpp"
#include "ave/world/files/gltf_export.hpp"
#include "ave/world/synth/synth_town.hpp"
#include "ave/world/build/world_builder.hpp"
#include "ave/world/files/world_cache.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <spawn.h>
#include <string>
#include <sys/wait.h>
#include <vector>

extern char** environ;

namespace ave::app::cli {
namespace {

namespace fs = std::filesystem;

fs::path executable_path() {
  std::error_code ec;
  fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::current_path() : p;
}

struct DemoOptions {
  std::string out_dir = "build/demo";
  bool headless = false;           // snapshots even when a display is available
  std::int64_t max_frames = 0;     // windowed: quit after this many displayed frames (0: until closed)
  double speed = 1.0;              // windowed: replay speed (multiple of real time)
};

// The demo's store is its own output: made anew on every run so the session is the same each time.
void remove_store(const fs::path& db) {
  std::error_code ec;
  for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(fs::path(db.string() + suffix), ec);
  fs::remove_all(fs::path(db.string() + ".images"), ec);
}

// The bundled log and the daemon: beside the source and build trees this program was built in
// (AVE_SOURCE_DIR, AVE_BINARY_DIR), else found relative to this executable.
fs::path bundled_log() {
  for (const fs::path& p : {fs::path(AVE_SOURCE_DIR) / "replay_logs/town-pan.mcap",
                            executable_path().parent_path() / "../../../replay_logs/town-pan.mcap",
                            fs::path("/usr/share/ave/replay_logs/town-pan.mcap")})
    if (fs::exists(p)) return p.lexically_normal();
  throw base::core::InputError("replay_logs/town-pan.mcap", "the bundled replay log is not found beside the source tree");
}

fs::path aved_program() {
  for (const fs::path& p : {executable_path().parent_path() / "../../ingest/pipeline/aved", fs::path(AVE_BINARY_DIR) / "ingest/pipeline/aved",
                            executable_path().parent_path() / "aved"})
    if (fs::exists(p)) return p.lexically_normal();
  throw base::core::InputError("aved", "the daemon program is not built (cmake --build --preset release)");
}

// `aved replay` as a child process; stopped (SIGTERM) when the demo ends first.
class DaemonProcess {
public:
  explicit DaemonProcess(std::vector<std::string> argv) {
    std::vector<char*> args;
    for (auto& a : argv) args.push_back(a.data());
    args.push_back(nullptr);
    if (posix_spawn(&pid_, args[0], nullptr, nullptr, args.data(), environ) != 0)
      throw base::core::InputError(argv[0], "cannot start the daemon");
  }
  ~DaemonProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      wait();
    }
  }
  DaemonProcess(const DaemonProcess&) = delete;
  DaemonProcess& operator=(const DaemonProcess&) = delete;
  int wait() {
    int status = 0;
    if (pid_ > 0 && waitpid(pid_, &status, 0) == pid_) pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }

private:
  pid_t pid_ = -1;
};

void run_demo(const DemoOptions& demo) {
  const fs::path out_dir = fs::absolute(demo.out_dir);
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw base::core::OutputError(out_dir.string(), ec.message());

  // The world the bundled log was recorded in: AVE's synthetic town (OSM XML + GeoTIFF terrain),
  // generated, so the main job needs nothing from outside the project.
  const fs::path log = bundled_log();
  const fs::path aved = aved_program();
  spdlog::info("demo: building AVE's synthetic town, the world of {}", log.string());
  const world::synth::SynthTownManifest town = world::synth::write_synth_town(out_dir / "synth");
  world::build::WorldBuildOptions options;
  options.osm_file = town.osm_file;
  options.dem_file = town.dem_file;
  auto progress = [](std::string_view stage, std::size_t done, std::size_t total) { spdlog::info("{}: {}/{}", stage, done, total); };
  world::build::WorldBuildResult built = world::build::build_world(options, progress);
  const auto t_export = std::chrono::steady_clock::now();
  const world::files::GlbWriteStats glb = world::files::write_glb(built.world, out_dir / "world.glb");
  world::files::write_world_cache(built.world, out_dir / "world.aveworld");
  built.stats.add_stage("export", std::chrono::duration<double>(std::chrono::steady_clock::now() - t_export).count());
  const fs::path stats_path = out_dir / "world-stats.json";
  base::core::write_file_atomically(stats_path, base::core::json_text(built.stats.to_json(), 2) + "\n");
  std::printf("AVE demo: %zu buildings (%zu parts), %zu triangles, %zu bytes of glTF\n", built.stats.buildings,
              built.stats.building_parts, built.stats.triangles, glb.bytes);
  std::printf("  world:  %s\n  cache:  %s\n  stats:  %s\n", (out_dir / "world.glb").c_str(), (out_dir / "world.aveworld").c_str(),
              stats_path.c_str());

  // The daemon replays the bundled log (a simulated phone: IMU, magnetometer, GNSS, photos) on
  // the log's clock through its real pipeline: fusion, the store, and the published stream the
  // viewer subscribes to.
  const fs::path db = out_dir / "demo.db";
  remove_store(db);
  const bool headless = demo.headless || !app::viewer::display_available();
  const fs::path socket_dir = base::core::make_temporary_directory("ave-demo-");
  const fs::path socket = socket_dir / "aved.sock";
  // Headless, the replay runs at 20x (30 s of log in 1.5 s); in a window at --speed, real time by default.
  const double speed = headless ? 20.0 : demo.speed;
  std::printf("  daemon: %s replay %s --speed %g --publish %s\n", aved.c_str(), log.c_str(), speed, socket.c_str());
  std::fflush(stdout);

  app::scene::LiveSourceOptions lo;
  lo.endpoint = socket.string();
  lo.world = built.world.anchor;
  lo.capacity = 4096;
  app::scene::LiveFrameSource live(lo);
  app::viewer::ViewerOptions view;
  view.world_file = out_dir / "world.aveworld";
  view.database = db;  // where manual poses are saved
  view.world_name = "synth-town";
  if (demo.max_frames > 0) view.max_frames = demo.max_frames;
  app::viewer::ViewerResult shown;
  int daemon_rc = 0;
  {
    DaemonProcess daemon({aved.string(), "replay", log.string(), "--db", db.string(), "--speed", fmt::format("{}", speed),
                          "--publish", socket.string()});
    if (headless) {
      daemon_rc = daemon.wait();
      view.snapshot_dir = out_dir / "snapshots";
    }
    shown = app::viewer::run_viewer(view, live);
    if (!headless) daemon_rc = 0;  // the window may close before the replay ends; the daemon is stopped
  }
  fs::remove_all(socket_dir, ec);
  if (daemon_rc != 0) throw base::core::InputError(log.string(), fmt::format("the daemon's replay failed (exit {})", daemon_rc));
  const auto c = live.counters();
  std::printf("  stream: %llu posed frames received live from the daemon\n", static_cast<unsigned long long>(c.received));
  std::printf("  store:  %s\n", db.c_str());
  if (shown.windowed) {
    std::printf("  viewer: %lld frames displayed, %zu projectors\n", static_cast<long long>(shown.displayed_frames), shown.projectors);
  } else {
    std::printf("  no display: %zu snapshots in %s (renderer %s)\n", shown.snapshots.files.size(), (out_dir / "snapshots").c_str(),
                shown.snapshots.renderer.c_str());
  }
}

} // namespace

void register_demo_commands(CLI::App& app, CLI::App& world_cmd) {
  auto demo_options = std::make_shared<DemoOptions>();
  CLI::App* demo = app.add_subcommand(
      "demo", "Run the main job on its default input: the daemon replays the bundled log (a simulated phone in AVE's "
              "synthetic town) through its pipeline, live into the viewer (headless snapshots without a display)");
  demo->add_option("--out-dir", demo_options->out_dir, "Where the outputs go")->capture_default_str();
  demo->add_flag("--headless", demo_options->headless, "Write snapshots even when a display is available");
  demo->add_option("--frames", demo_options->max_frames, "Quit the viewer after this many displayed frames")->check(CLI::PositiveNumber);
  demo->add_option("--speed", demo_options->speed, "Replay speed in a window, multiple of real time")
      ->check(CLI::Range(0.1, 100.0))
      ->capture_default_str();
  demo->callback([demo_options] { run_demo(*demo_options); });

  auto synth_dir = std::make_shared<std::string>();
  auto seed = std::make_shared<unsigned>(1);
  CLI::App* synth = world_cmd.add_subcommand("synth", "Write AVE's synthetic town: town.osm and town_dem.tif");
  synth->add_option("--out-dir", *synth_dir, "Directory to write into")->required();
  synth->add_option("--seed", *seed, "Same seed, same town")->capture_default_str();
  synth->callback([synth_dir, seed] {
    world::synth::SynthTownOptions o;
    o.seed = *seed;
    const world::synth::SynthTownManifest town = world::synth::write_synth_town(*synth_dir, o);
    std::printf("%s\n%s\n", town.osm_file.c_str(), town.dem_file.c_str());
  });
}

} // namespace ave::app::cli
