#include "aved_run.hpp"

#include "device_sources.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/token_file.hpp"
#include "ingest/config/config.hpp"
#include "ingest/service/service_notifier.hpp"
#include "ave/base/geo/geoid.hpp"
#include "ave/base/geo/world_frame.hpp"
#include "ingest/pipeline/live_pipeline.hpp"
#include "ingest/pipeline/publish_sink.hpp"
#include "ingest/pipeline/recording_sink.hpp"
#include "ingest/pipeline/replay.hpp"
#include "ingest/publish/publisher.hpp"
#include "ingest/store/store.hpp"
#include "ave/world/files/world_cache.hpp"
#include "ingest/store/world_records.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <csignal>
#include <ctime>
#include <fstream>
#include <iostream>
#include <sstream>
#include <unistd.h>

namespace aved {
namespace {

std::int64_t clock_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

ave::ingest::store::DeviceKind store_kind(ave::ingest::config::DeviceKind k) {
  using K = ave::ingest::config::DeviceKind;
  switch (k) {
    case K::phone: return ave::ingest::store::DeviceKind::phone;
    case K::rig: return ave::ingest::store::DeviceKind::rig;
    case K::imu: return ave::ingest::store::DeviceKind::imu;
    case K::camera: return ave::ingest::store::DeviceKind::camera;
    case K::gnss: return ave::ingest::store::DeviceKind::other;
  }
  return ave::ingest::store::DeviceKind::other;
}

ave::ingest::pipeline::DeviceSettings settings_of(const ave::ingest::config::DeviceConfig& d) {
  ave::ingest::pipeline::DeviceSettings s;
  s.fusion_group = d.fusion_group;
  s.drives_imu = d.imu;
  s.kind = store_kind(d.kind);
  s.clock = d.clock;
  if (d.extrinsics) {
    Eigen::Matrix3d R;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R(r, c) = d.extrinsics->R_B_C[static_cast<std::size_t>(r * 3 + c)];
    const auto& t = d.extrinsics->t_B_C_m;
    s.extrinsics = ave::fusion::navigation::CameraExtrinsics::from_matrix(R, Eigen::Vector3d(t[0], t[1], t[2]));
  }
  if (d.intrinsics) s.intrinsics_fx_fy_cx_cy_px = std::array<double, 4>{d.intrinsics->fx_px, d.intrinsics->fy_px, d.intrinsics->cx_px, d.intrinsics->cy_px};
  return s;
}

ave::ingest::store::WorldRecord world_of(const ave::ingest::config::DaemonConfig& cfg, ave::ingest::store::Store& store) {
  if (const auto* cache = std::get_if<ave::ingest::config::WorldCache>(&cfg.world)) {
    const auto model = ave::world::files::read_world_cache(cache->cache);
    const std::string name = cache->name.empty() ? cache->cache.stem().string() : cache->name;
    const std::int64_t id = ave::ingest::store::ensure_world_record(store, model.anchor, name);
    for (const auto& w : store.worlds())
      if (w.id == id) return w;
    throw ave::base::core::InputError(cfg.source.string(), "world: the store lost its world record");
  }
  if (const auto* anchor = std::get_if<ave::ingest::config::WorldAnchor>(&cfg.world)) {
    const ave::base::geo::WorldFrame frame(ave::base::geo::Geodetic{anchor->lat_deg, anchor->lon_deg});
    ave::ingest::store::WorldRecord w;
    w.name = fmt::format("anchor {:.6f},{:.6f}", anchor->lat_deg, anchor->lon_deg);
    w.anchor_lat_deg = anchor->lat_deg;
    w.anchor_lon_deg = anchor->lon_deg;
    w.anchor_h_msl_m = anchor->h_msl_m;
    w.utm_zone = frame.projection().zone().zone;
    w.northern = frame.projection().zone().northern;
    return ave::ingest::pipeline::ensure_world(store, w, cfg.source.string());
  }
  throw ave::base::core::InputError(cfg.source.string(), "world: required (a \"cache\" .aveworld file or an \"anchor\")");
}

std::string utc_stamp(std::int64_t utc_ns) {
  const std::time_t t = static_cast<std::time_t>(utc_ns / 1'000'000'000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y%m%dT%H%M%SZ", &tm);
  return buf;
}

} // namespace

#if AVE_HAVE_DETECTION
std::unique_ptr<ave::ingest::detection_stage::DetectionStage> make_detection_stage(const ave::ingest::config::DaemonConfig& cfg,
                                                                     const std::filesystem::path& db, bool blocking) {
  if (!cfg.detection.enabled) return nullptr;
  ave::ingest::detection_stage::DetectionStageOptions o;
  if (const auto model = cfg.detection_model()) o.detector.model_path = *model;
  o.detector.classes = cfg.detection.classes;
  o.detector.confidence_threshold = cfg.detection.confidence;
  o.workers = cfg.detection.workers;
  o.queue_capacity = cfg.detection.queue_capacity;
  o.mode = blocking ? ave::ingest::detection_stage::QueueMode::blocking : ave::ingest::detection_stage::QueueMode::live;
  o.tracker = cfg.detection.tracker;
  o.database = db;
  std::optional<std::filesystem::path> cache;
  if (const auto* c = std::get_if<ave::ingest::config::WorldCache>(&cfg.world)) cache = c->cache;
  return std::make_unique<ave::ingest::detection_stage::DetectionStage>(std::move(o), ave::ingest::detection_stage::make_world_raycaster(cache));
}

void log_detection_counters(const ave::ingest::detection_stage::DetectionStage* stage, const std::string& what) {
  if (stage) spdlog::info("{}: detection: {}", what, ave::ingest::detection_stage::summary(stage->counters()));
}
#else
std::unique_ptr<ave::ingest::detection_stage::DetectionStage> make_detection_stage(const ave::ingest::config::DaemonConfig& cfg,
                                                                     const std::filesystem::path&, bool) {
  if (cfg.detection.enabled) spdlog::warn("{}: detection is enabled but not part of this build of aved", cfg.source.string());
  return nullptr;
}
void log_detection_counters(const ave::ingest::detection_stage::DetectionStage*, const std::string&) {}
#endif

void add_run_options(CLI::App& run, RunArguments& args) {
  run.add_option("--config", args.config, "The configuration file (docs/CONFIG.md)")->required();
  run.add_flag("--print-config", args.print_config, "Print the effective configuration (defaults filled) and exit");
  run.add_flag("--check", args.check, "Validate the configuration and exit");
  run.add_option("--duration-s", args.duration_s, "Stop after this many seconds (0: run until SIGTERM)");
}

int run_daemon(const RunArguments& args) {
  const auto cfg = ave::ingest::config::load_daemon_config(args.config);
  if (args.print_config) {
    std::cout << cfg.to_json() << "\n";
    return 0;
  }
  if (args.check) {
    std::cout << args.config << ": configuration is valid\n";
    return 0;
  }
  if (geteuid() == 0) {
    spdlog::error("aved must not run as root: run it as the service user '{}' (systemd/aved.service does)", cfg.user);
    return static_cast<int>(ave::base::core::ExitCode::failure);
  }
  spdlog::set_level(spdlog::level::from_str(std::string(ave::ingest::config::to_string(cfg.log_level))));

  // Signals are taken synchronously by the main thread; every other thread inherits the mask.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  ave::ingest::service::ServiceNotifier notifier;
  auto store = ave::ingest::store::Store::open(cfg.store.path);
  {
    // A daemon killed (kill -9, power loss) left its session open: end it at its last row.
    ave::ingest::store::Transaction tx(store);
    const std::int64_t ended = store.end_interrupted_sessions();
    tx.commit();
    if (ended > 0) spdlog::warn("store {}: ended {} session(s) an earlier aved left open (marked interrupted)", cfg.store.path.string(), ended);
  }
  auto geoid = cfg.geoid_grid ? std::make_shared<const ave::base::geo::Egm96Geoid>(*cfg.geoid_grid)
                              : std::make_shared<const ave::base::geo::Egm96Geoid>();
  ave::ingest::pipeline::SessionDescription session;
  session.clock_anchor = {clock_ns(CLOCK_REALTIME), clock_ns(CLOCK_MONOTONIC)};
  session.world = world_of(cfg, store);
  for (const auto& d : cfg.devices) session.devices.emplace(d.id, settings_of(d));
  session.label = "aved live " + utc_stamp(session.clock_anchor.utc_ns);

  std::unique_ptr<ave::ingest::pipeline::LogRecorder> recorder;
  if (cfg.recording.enabled) {
    {
      // A folder that is a file, a device or a symlink loop is a configuration mistake: say which key.
      std::error_code ec;
      std::filesystem::create_directories(cfg.recording.dir, ec);
      if (ec || !std::filesystem::is_directory(cfg.recording.dir, ec))
        throw ave::base::core::InputError(cfg.source.string(), fmt::format("recording.dir: '{}' is not a usable folder ({})",
                                                                           cfg.recording.dir.string(),
                                                                           ec ? ec.message() : "not a directory"));
    }
    const auto path = cfg.recording.dir / ("aved-" + utc_stamp(session.clock_anchor.utc_ns) + ".mcap");
    ave::ingest::recording::DeviceLogOptions lo;
    using C = ave::ingest::config::Compression;
    lo.mcap.compression = cfg.recording.compression == C::none   ? ave::ingest::recording::Compression::none
                          : cfg.recording.compression == C::lz4 ? ave::ingest::recording::Compression::lz4
                                                                : ave::ingest::recording::Compression::zstd;
    lo.mcap.chunk_size_bytes = cfg.recording.chunk_bytes;
    lo.mcap.fsync_each_chunk = cfg.recording.fsync_each_chunk;
    lo.mcap.max_chunk_duration_ns = 1'000'000'000;  // a crash loses at most about a second
    recorder = std::make_unique<ave::ingest::pipeline::LogRecorder>(path, session, lo);
  }

  ave::ingest::publish::PublisherOptions po;
  po.unix_socket = cfg.publish.socket;
  po.unix_socket_mode = cfg.publish.socket_mode;
  po.subscriber_queue_messages = cfg.queues.subscriber_capacity;
  if (cfg.publish.tcp.enabled) {
    po.tcp = ave::ingest::publish::TcpListenOptions{cfg.publish.tcp.bind, cfg.publish.tcp.port};
    if (cfg.publish.tcp.token_file) po.token = ave::base::core::read_token_file(*cfg.publish.tcp.token_file);
  }
  po.hello.daemon_version = AVE_VERSION;
  po.hello.store_path = std::filesystem::absolute(cfg.store.path).string();
  po.hello.world = ave::ingest::publish::WorldInfo{session.world.name, session.world.anchor_lat_deg, session.world.anchor_lon_deg,
                                           session.world.anchor_h_msl_m, session.world.utm_zone, session.world.northern};
  ave::ingest::publish::Publisher publisher(po);
  ave::ingest::pipeline::PublisherSink publish_sink(publisher);

  ave::ingest::pipeline::PipelineOptions pipeline_options;
  pipeline_options.world = session.world;
  pipeline_options.session_label = session.label;
  pipeline_options.session_kind = ave::ingest::store::SessionKind::live;
  pipeline_options.clock_anchor = session.clock_anchor;
  pipeline_options.devices = session.devices;
  if (recorder) pipeline_options.recording_path = recorder->path().string();
  ave::ingest::pipeline::PipelineCore core(pipeline_options, store, geoid);
  core.set_recorder(recorder.get());
  core.add_subscriber(&publish_sink);
  // Detection beside ingest: live mode, so a slow detector skips frames instead of stalling the pipeline.
  auto detection = make_detection_stage(cfg, cfg.store.path, false);
  if (detection) core.add_subscriber(detection.get());

  ave::ingest::pipeline::LivePipelineOptions lo;
  lo.queue.max_messages = cfg.queues.samples_capacity;
  lo.queue.max_frame_bytes = std::max<std::size_t>(cfg.queues.frame_bytes_capacity, ave::base::core::max_frame_bytes);
  ave::ingest::pipeline::LivePipeline live(core, lo);
  std::atomic<std::int64_t> pipeline_alive_ns{clock_ns(CLOCK_MONOTONIC)};
  std::mutex status_mutex;
  std::string status_text = "starting";
  std::int64_t detection_logged_ns = clock_ns(CLOCK_MONOTONIC);
  live.on_stats([&](const ave::ingest::pipeline::PipelineCounters& c, const ave::ingest::pipeline::LiveCounters& lc) {
    const std::int64_t now = clock_ns(CLOCK_MONOTONIC);
    pipeline_alive_ns = now;
    publish_sink.publish_stats(c);
    std::string detection_text;
#if AVE_HAVE_DETECTION
    if (detection) {
      const auto dc = detection->counters();
      detection_text = fmt::format(", detection: {} frames, {} skipped, {} tracks", dc.frames_detected, dc.frames_skipped,
                                   dc.tracks_confirmed);
      if (now - detection_logged_ns >= 60'000'000'000) {  // once a minute in the journal
        log_detection_counters(detection.get(), "aved");
        detection_logged_ns = now;
      }
    }
#endif
    std::lock_guard lock(status_mutex);
    status_text = fmt::format("{} devices, {} messages, {} frames stored, {} posed, {} store errors{}", c.devices.size(),
                              c.messages, c.frames_stored, c.poses_stored, lc.store_errors, detection_text);
  });
  for (auto& source : make_device_sources(cfg)) live.add_source(std::move(source));
  live.start();
  notifier.ready();
  spdlog::info("aved: running (store {}, publish {}, world '{}')", cfg.store.path.string(), cfg.publish.socket.string(),
               session.world.name);

  const std::int64_t start_ns = clock_ns(CLOCK_MONOTONIC);
  std::string status_sent;
  for (;;) {
    timespec wait{0, 200'000'000};
    const int sig = sigtimedwait(&signals, nullptr, &wait);
    if (sig == SIGTERM || sig == SIGINT) {
      spdlog::info("aved: signal {}: stopping", sig);
      break;
    }
    if (sig == SIGHUP) spdlog::info("aved: SIGHUP: the configuration is read at start only; restart to apply changes");
    const std::int64_t now = clock_ns(CLOCK_MONOTONIC);
    // The watchdog is fed only while the pipeline thread makes progress: a hung pipeline makes
    // systemd restart the daemon.
    if (now - pipeline_alive_ns.load() < 5'000'000'000) notifier.ping_if_due(now);
    {
      std::lock_guard lock(status_mutex);
      if (status_text != status_sent) {
        notifier.status(status_text);
        status_sent = status_text;
      }
    }
    if (args.duration_s > 0 && static_cast<double>(now - start_ns) / 1e9 >= args.duration_s) break;
  }
  notifier.stopping();
  live.stop();
  if (detection) detection->stop();  // live: what still waits is skipped, frames being detected are stored
  log_detection_counters(detection.get(), "aved");
  if (recorder) recorder->close();
  publisher.stop();
  const auto& c = core.counters();
  spdlog::info("aved: stopped; {} messages, {} frames stored, {} posed", c.messages, c.frames_stored, c.poses_stored);
  return 0;
}

} // namespace aved
