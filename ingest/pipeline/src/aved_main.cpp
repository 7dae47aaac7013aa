// aved: the AVE daemon. `aved run` reads the configured devices live (docs/CONFIG.md);
// `aved replay` runs a recorded log through the same pipeline on the log's clock.
#include "aved_run.hpp"

#include "ave/base/core/error.hpp"
#include "ingest/config/config.hpp"
#include "ave/base/geo/geoid.hpp"
#include "ingest/pipeline/publish_sink.hpp"
#include "ingest/pipeline/replay.hpp"
#include "ingest/pipeline/store_digest.hpp"
#include "ingest/publish/publisher.hpp"
#include "ingest/store/store.hpp"

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <csignal>
#include <thread>
#include <fstream>
#include <iostream>

namespace {

using ave::base::core::ExitCode;

int run_replay(const std::string& log, const std::string& db, double speed, bool fast, const std::string& publish_socket,
               const std::string& digest_out, const std::string& geoid_grid, const std::string& config) {
  // Only the detection (and world cache) sections of a configuration apply to a replay.
  std::optional<ave::ingest::config::DaemonConfig> cfg;
  if (!config.empty()) cfg = ave::ingest::config::load_daemon_config(config);
  std::error_code ec;
  const bool existed = std::filesystem::exists(db, ec);
  auto store = ave::ingest::store::Store::open(db);
  // A damaged store is refused before anything is written into it (`ave db check` says more).
  if (existed) {
    if (const std::string damage = store.quick_check(); !damage.empty())
      throw ave::base::core::InputError(db, "the store is damaged, nothing was written into it (quick_check: " + damage +
                                                "); `ave db check --db " + db + "` says more");
  }
  auto geoid = geoid_grid.empty() ? std::make_shared<const ave::base::geo::Egm96Geoid>()
                                   : std::make_shared<const ave::base::geo::Egm96Geoid>(geoid_grid);
  std::vector<ave::ingest::pipeline::PosedFrameSubscriber*> subscribers;
  ave::ingest::pipeline::PublishedDigest published;
  subscribers.push_back(&published);
  std::unique_ptr<ave::ingest::publish::Publisher> publisher;
  std::unique_ptr<ave::ingest::pipeline::PublisherSink> sink;
  if (!publish_socket.empty()) {
    ave::ingest::publish::PublisherOptions po;
    po.unix_socket = publish_socket;
    po.replay_frames = 4096;  // a viewer that connects late still gets the frames so far
    po.hello.store_path = std::filesystem::absolute(db).string();
    const auto session = ave::ingest::pipeline::read_session_description(log);
    po.hello.daemon_version = AVE_VERSION;
    po.hello.world = ave::ingest::publish::WorldInfo{session.world.name, session.world.anchor_lat_deg, session.world.anchor_lon_deg,
                                             session.world.anchor_h_msl_m, session.world.utm_zone, session.world.northern};
    publisher = std::make_unique<ave::ingest::publish::Publisher>(po);
    sink = std::make_unique<ave::ingest::pipeline::PublisherSink>(*publisher);
    subscribers.push_back(sink.get());
    spdlog::info("replay: publishing posed frames on {}", publish_socket);
  }
  // Blocking mode: the replay waits for the detectors, so every frame is detected and two replays
  // of one log write identical detection and track rows.
  std::unique_ptr<ave::ingest::detection_stage::DetectionStage> detection;
  if (cfg) detection = aved::make_detection_stage(*cfg, db, true);
  if (detection) subscribers.push_back(detection.get());
  ave::ingest::pipeline::ReplayOptions ro;
  ro.speed = speed;
  ro.fast = fast;
  ro.progress = [&](std::uint64_t n, std::int64_t t_ns) {
    spdlog::info("replay {}: {} messages, {:.0f} s of log time", log, n, static_cast<double>(t_ns) / 1e9);
  };
  const auto r = ave::ingest::pipeline::replay_log(log, store, geoid, subscribers, ro);
  if (detection) detection->stop();  // drains: every frame's rows are in the store before the digest
  aved::log_detection_counters(detection.get(), "replay " + log);
  const double log_s = static_cast<double>(r.log_span_ns) / 1e9;
  spdlog::info("replay {}: {} messages, {:.1f} s of log in {:.2f} s ({:.1f}x real time); {} frames stored, {} posed; session {}",
               log, r.messages, log_s, r.wall_s, r.wall_s > 0 ? log_s / r.wall_s : 0.0, r.counters.frames_stored,
               r.counters.poses_stored, r.session_id);
  if (sink) sink->publish_stats(r.counters);
  if (!digest_out.empty()) {
    store = ave::ingest::store::Store::open(db, {ave::ingest::store::OpenMode::read_only});
    const auto d = ave::ingest::pipeline::digest_store(db);
    nlohmann::json j;
    j["log"] = std::filesystem::path(log).filename().string();
    j["messages"] = r.messages;
    j["frames_stored"] = r.counters.frames_stored;
    j["poses_stored"] = r.counters.poses_stored;
    j["published_frames"] = published.frames();
    j["published_sha256"] = published.hex();
    j["store_tables_sha256"] = d.tables;
    j["store_rows"] = d.rows;
    j["log_complete"] = r.log_complete;
    std::ofstream out(digest_out);
    out << j.dump(2) << "\n";
    if (!out) throw ave::base::core::OutputError(digest_out, "cannot write the digest");
  }
  if (publisher) {
    // Let the subscribers take what is queued for them (bounded: a stuck one is not waited for).
    for (int i = 0; i < 100; ++i) {
      bool queued = false;
      for (const auto& sub : publisher->stats().subscribers) queued = queued || sub.queued > 0;
      if (!queued) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    publisher->stop();
  }
  return 0;
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"aved: the AVE daemon — devices, fusion, store, recording, the published stream"};
  app.require_subcommand(1);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, critical")->capture_default_str();

  auto* replay = app.add_subcommand("replay", "Run a recorded log (MCAP) through the pipeline on the log's clock");
  std::string log, db, publish_socket, digest_out, geoid_grid;
  double speed = 1.0;
  bool fast = false;
  replay->add_option("LOG", log, "The replay log (.mcap) written by aved")->required();
  replay->add_option("--db", db, "The store to write (created when absent)")->required();
  auto* speed_opt = replay->add_option("--speed", speed, "Multiple of real time, (0, 1000]")->capture_default_str();
  replay->add_flag("--fast", fast, "As fast as the pipeline goes")->excludes(speed_opt);
  replay->add_option("--publish", publish_socket, "Publish posed frames on this local socket (docs/PUBLISH.md)");
  replay->add_option("--digest", digest_out, "Write the store's and the published stream's digests (JSON) here");
  replay->add_option("--geoid", geoid_grid, "EGM96 grid (GTX); default: PROJ's egm96_15.gtx");
  std::string replay_config;
  replay->add_option("--config", replay_config,
                     "Detect, place and track with this configuration's `detection` section (and `world.cache`); "
                     "every frame is detected (docs/CONFIG.md)");

  aved::RunArguments run_args;
  auto* run = app.add_subcommand("run", "Read the configured devices live (the service)");
  aved::add_run_options(*run, run_args);

  auto* version = app.add_subcommand("version", "Print the version");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  const auto level = spdlog::level::from_str(log_level);
  if (level == spdlog::level::off && log_level != "off") {
    std::cerr << "aved: unknown --log-level '" << log_level << "'\n";
    return static_cast<int>(ExitCode::usage);
  }
  // Logs go to stderr (journald takes both; stdout stays for what a command prints).
  auto logger = spdlog::stderr_color_mt("aved");
  logger->set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
  spdlog::set_default_logger(logger);
  spdlog::set_level(level);
  try {
    if (*version) {
      std::cout << "aved " << AVE_VERSION << "\n";
      return 0;
    }
    if (*replay) return run_replay(log, db, speed, fast, publish_socket, digest_out, geoid_grid, replay_config);
    if (*run) return aved::run_daemon(run_args);
  } catch (const ave::base::core::InputError& e) {
    spdlog::error("{}", e.what());
    return static_cast<int>(ExitCode::bad_input);
  } catch (const ave::base::core::OutputError& e) {
    spdlog::error("{}", e.what());
    return static_cast<int>(ExitCode::output_failed);
  } catch (const std::invalid_argument& e) {
    spdlog::error("{}", e.what());
    return static_cast<int>(ExitCode::usage);
  } catch (const std::exception& e) {
    spdlog::error("internal error: {}", e.what());
    return static_cast<int>(ExitCode::failure);
  }
  return 0;
}
