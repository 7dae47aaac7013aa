#include "ingest/pipeline/replay.hpp"

#include "ave/base/core/error.hpp"
#include "ingest/recording/device_log.hpp"
#include "ingest/recording/mcap_reader.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <stdexcept>
#include <thread>

namespace ave::ingest::pipeline {

SessionDescription read_session_description(const std::filesystem::path& log) {
  ingest::recording::McapReaderOptions ro;
  ro.tolerate_truncation = true;
  ingest::recording::McapReader reader(log, ro);
  // aved writes the description right after the header: without an intact summary (a log cut
  // short) the linear path meets it before the first message.
  for (int attempt = 0; attempt < 2; ++attempt) {
    for (const auto& m : reader.metadata())
      if (m.name == session_metadata_name) return session_from_metadata(m.metadata, log.string());
    if (reader.indexed() || !reader.next()) break;
  }
  throw base::core::InputError(log.string(), "has no '" + std::string(session_metadata_name) + "' metadata: not a log written by aved");
}

ingest::store::WorldRecord ensure_world(ingest::store::Store& store, const ingest::store::WorldRecord& world, const std::string& input) {
  for (const auto& w : store.worlds()) {
    if (w.name != world.name) continue;
    if (w.utm_zone != world.utm_zone || w.northern != world.northern || std::abs(w.anchor_lat_deg - world.anchor_lat_deg) > 1e-12 ||
        std::abs(w.anchor_lon_deg - world.anchor_lon_deg) > 1e-12)
      throw base::core::InputError(input, "world '" + world.name + "' exists in the store with another anchor or zone");
    return w;
  }
  ingest::store::WorldRecord w = world;
  ingest::store::Transaction tx(store);
  w.id = store.add_world(w);
  tx.commit();
  return w;
}

ReplayResult replay_log(const std::filesystem::path& log, ingest::store::Store& store, std::shared_ptr<const base::geo::Egm96Geoid> geoid,
                        const std::vector<PosedFrameSubscriber*>& subscribers, const ReplayOptions& o) {
  if (!o.fast && !(o.speed > 0 && o.speed <= 1000)) throw std::invalid_argument("replay: speed must be in (0, 1000]");
  const SessionDescription session = read_session_description(log);
  PipelineOptions po;
  po.world = ensure_world(store, session.world, log.string());
  po.session_kind = ingest::store::SessionKind::replay;
  po.session_label = o.label.empty() ? "replay of " + log.filename().string() : o.label;
  po.clock_anchor = session.clock_anchor;
  po.devices = session.devices;
  po.recording_path = log.filename().string();  // not the directory: rows must not depend on where the log lies
  PipelineCore core(po, store, std::move(geoid));
  for (auto* s : subscribers) core.add_subscriber(s);

  ingest::recording::McapReaderOptions ro;
  ro.tolerate_truncation = true;
  ingest::recording::DeviceLogReader reader;
  reader.open(log, ro);

  ReplayResult result;
  result.session_id = core.session_id();
  const auto wall_start = std::chrono::steady_clock::now();
  std::optional<std::int64_t> first_ns, last_ns;
  std::int64_t next_progress_ns = 0;
  std::vector<base::core::DeviceMessage> batch;
  batch.reserve(o.max_batch);
  auto flush = [&] {
    if (batch.empty()) return;
    core.process_batch(batch);
    batch.clear();
  };
  while (auto entry = reader.next()) {
    const std::int64_t t = base::core::host_time_ns(entry->message.payload);
    if (!first_ns) first_ns = t;
    if (!last_ns || t > *last_ns) last_ns = t;
    if (!o.fast) {
      // The simulated host clock: this message is due (t - first) / speed after the start.
      const auto due = wall_start + std::chrono::nanoseconds(static_cast<std::int64_t>(static_cast<double>(t - *first_ns) / o.speed));
      if (due > std::chrono::steady_clock::now()) {
        flush();
        std::this_thread::sleep_until(due);
      }
    }
    batch.push_back(std::move(entry->message));
    ++result.messages;
    if (batch.size() >= o.max_batch) flush();
    if (o.progress && t - *first_ns >= next_progress_ns) {
      o.progress(result.messages, t - *first_ns);
      next_progress_ns = t - *first_ns + 1'000'000'000;
    }
  }
  flush();
  core.finish();
  result.log_complete = !reader.truncation().has_value();
  if (!result.log_complete)
    spdlog::warn("replay {}: the log was cut short; replayed up to its last complete chunk", log.string());
  result.log_span_ns = first_ns ? *last_ns - *first_ns : 0;
  result.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  result.counters = core.counters();
  return result;
}

} // namespace ave::ingest::pipeline
