#include "ingest/pipeline/recording_sink.hpp"
#include "ingest/pipeline/replay.hpp"
#include "ingest/pipeline/store_digest.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/geo/geoid.hpp"
#include "ingest/synthetic/synthetic_phone.hpp"
#include "ingest/recording/device_log.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <sys/resource.h>

#include <csignal>
#include <fstream>

namespace ave::ingest::pipeline {
namespace {

const ingest::synthetic::SyntheticPhoneLog& replay_phone_log() {
  static const ingest::synthetic::SyntheticPhoneLog log = [] {
    ingest::synthetic::SyntheticPhoneOptions o;
    o.duration_s = 20;
    o.seed = 7;
    o.start_W_m = Eigen::Vector3d(5, -3, 12);
    o.photo_width_px = 64;
    o.photo_height_px = 48;
    o.photo_interval_s = 2;
    return ingest::synthetic::simulate_phone(o, ingest::synthetic::pattern_jpeg);
  }();
  return log;
}

SessionDescription description() {
  SessionDescription s;
  s.clock_anchor = {replay_phone_log().utc_ns_at_host_epoch, replay_phone_log().host_epoch_ns};
  s.world.name = "replay-test";
  s.world.anchor_lat_deg = 43.7384;
  s.world.anchor_lon_deg = 7.4246;
  s.world.utm_zone = 32;
  s.world.northern = true;
  DeviceSettings d;
  d.clock.window_ns = 30'000'000'000;
  s.devices.emplace(replay_phone_log().device, d);
  s.label = "test";
  return s;
}

void write_log(const std::filesystem::path& path, std::size_t chunk_bytes = 64 * 1024) {
  ingest::recording::DeviceLogOptions o;
  o.mcap.chunk_size_bytes = chunk_bytes;
  LogRecorder rec(path, description(), o);
  for (const auto& m : replay_phone_log().messages) rec.record(m);
  rec.close();
  ASSERT_EQ(rec.failed(), 0u);
}

struct Replayed {
  ReplayResult result;
  StoreDigest store;
  std::string published;
  std::uint64_t published_frames = 0;
};

Replayed replay(const std::filesystem::path& log, const std::filesystem::path& db, ReplayOptions o = {}) {
  Replayed r;
  {
    auto store = ingest::store::Store::open(db);
    PublishedDigest published;
    r.result = replay_log(log, store, std::make_shared<const base::geo::Egm96Geoid>(), {&published}, o);
    r.published = published.hex();
    r.published_frames = published.frames();
  }
  r.store = digest_store(db);
  return r;
}

// Issue 14, case 4: a recording that hits a full disk resumes in a new log once there is room,
// while nothing else stops. The full disk is a file-size limit (RLIMIT_FSIZE), lifted later.
TEST(LogRecorder, ResumesInANewLogAfterAFullDisk) {
  test::ScratchDir dir;
  std::signal(SIGXFSZ, SIG_IGN);  // a write past the limit fails with EFBIG instead
  ingest::recording::DeviceLogOptions o;
  o.mcap.chunk_size_bytes = 16 * 1024;
  const auto& messages = replay_phone_log().messages;
  rlimit saved{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &saved), 0);
  std::size_t i = 0;
  std::uint64_t recorded_before = 0, recorded_after = 0;
  {
    LogRecorder rec(dir / "live.mcap", description(), o);
    rlimit tight = saved;
    tight.rlim_cur = 96 * 1024;
    ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &tight), 0);
    for (; i < messages.size() && rec.failed() == 0; ++i) rec.record(messages[i]);
    ASSERT_GT(rec.failed(), 0u);
    const std::int64_t full_at_ns = base::core::host_time_ns(messages[i - 1].payload);
    // Still full for two seconds of messages (the limit per file now below a new log's first
    // bytes): nothing recorded, nothing thrown.
    tight.rlim_cur = 64;
    ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &tight), 0);
    for (; i < messages.size() && base::core::host_time_ns(messages[i].payload) < full_at_ns + 2'000'000'000; ++i)
      rec.record(messages[i]);
    EXPECT_EQ(rec.resumed(), 0u);
    recorded_before = rec.recorded();
    ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &saved), 0);  // room again
    for (; i < messages.size(); ++i) rec.record(messages[i]);
    rec.close();
    EXPECT_EQ(rec.resumed(), 1u);
    ASSERT_EQ(rec.paths().size(), 2u);
    EXPECT_EQ(rec.paths()[1], dir / "live.1.mcap");
    EXPECT_GT(rec.failed(), 0u);
    EXPECT_EQ(rec.recorded() + rec.failed(), messages.size());
    EXPECT_GT(rec.recorded(), recorded_before);
    recorded_after = rec.recorded();
  }
  // The new log is complete (its summary read) and holds every message recorded after the resume.
  ingest::recording::DeviceLogReader reader;
  reader.open(dir / "live.1.mcap");
  std::size_t n = 0;
  while (reader.next()) ++n;
  EXPECT_EQ(n, recorded_after - recorded_before);
}

TEST(Replay, TwoReplaysOfOneLogAreBitIdenticalWhateverThePacing) {
  test::ScratchDir dir;
  write_log(dir / "phone.mcap");
  ReplayOptions fast;
  fast.fast = true;
  const auto a = replay(dir / "phone.mcap", dir / "a.db", fast);
  const auto b = replay(dir / "phone.mcap", dir / "b.db", fast);
  ReplayOptions paced;
  paced.speed = 200;  // 20 s of log in about 0.1 s, through the sleeping path
  paced.max_batch = 7;
  const auto c = replay(dir / "phone.mcap", dir / "c.db", paced);
  EXPECT_EQ(a.result.messages, replay_phone_log().messages.size());
  EXPECT_EQ(a.published_frames, replay_phone_log().truth.size());
  EXPECT_GT(a.published_frames, 4u);
  EXPECT_EQ(a.store.tables, b.store.tables);
  EXPECT_EQ(a.published, b.published);
  EXPECT_EQ(a.store.tables, c.store.tables);
  EXPECT_EQ(a.published, c.published);
  EXPECT_TRUE(a.result.log_complete);
  EXPECT_NEAR(static_cast<double>(a.result.log_span_ns) / 1e9, 20.0, 0.5);
}

TEST(Replay, ReplayDoesWhatTheLiveCoreDidOnTheSameMessages) {
  test::ScratchDir dir;
  // "Live": the core with the recorder attached, fed the messages directly.
  PublishedDigest live_published;
  {
    auto store = ingest::store::Store::open(dir / "live.db");
    const auto s = description();
    PipelineOptions o;
    o.world = ensure_world(store, s.world, "test");
    o.session_kind = ingest::store::SessionKind::replay;  // the same kind, so the rows compare
    o.session_label = "replay of live.mcap";
    o.clock_anchor = s.clock_anchor;
    o.devices = s.devices;
    o.recording_path = "live.mcap";
    PipelineCore core(o, store, std::make_shared<const base::geo::Egm96Geoid>());
    LogRecorder rec(dir / "live.mcap", s);
    core.set_recorder(&rec);
    core.add_subscriber(&live_published);
    const auto& m = replay_phone_log().messages;
    for (std::size_t i = 0; i < m.size(); i += 100) core.process_batch(std::span(m.data() + i, std::min<std::size_t>(100, m.size() - i)));
    core.finish();
    rec.close();
  }
  ReplayOptions fast;
  fast.fast = true;
  const auto r = replay(dir / "live.mcap", dir / "replay.db", fast);
  EXPECT_EQ(r.published, live_published.hex());
  const auto live = digest_store(dir / "live.db");
  for (const char* table : {"poses", "frames", "devices", "worlds"}) EXPECT_EQ(r.store.tables.at(table), live.tables.at(table)) << table;
}

TEST(Replay, ALogCutShortReplaysUpToItsLastCompleteChunk) {
  test::ScratchDir dir;
  write_log(dir / "phone.mcap", 16 * 1024);
  const auto full_size = std::filesystem::file_size(dir / "phone.mcap");
  std::filesystem::copy_file(dir / "phone.mcap", dir / "cut.mcap");
  std::filesystem::resize_file(dir / "cut.mcap", full_size * 6 / 10);  // as kill -9 mid-recording leaves it
  ReplayOptions fast;
  fast.fast = true;
  const auto r = replay(dir / "cut.mcap", dir / "cut.db", fast);
  EXPECT_FALSE(r.result.log_complete);
  EXPECT_GT(r.result.messages, replay_phone_log().messages.size() / 3);
  EXPECT_LT(r.result.messages, replay_phone_log().messages.size());
}

TEST(Replay, ALogWithoutSessionDescriptionIsRefusedNamingIt) {
  test::ScratchDir dir;
  ingest::recording::DeviceLogWriter w;
  w.open(dir / "bare.mcap");
  w.write(replay_phone_log().messages.front());
  w.close();
  auto store = ingest::store::Store::open(dir / "x.db");
  try {
    replay_log(dir / "bare.mcap", store, std::make_shared<const base::geo::Egm96Geoid>(), {}, {});
    FAIL() << "replayed a log without a session description";
  } catch (const base::core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bare.mcap"), std::string::npos) << e.what();
  }
}

TEST(Replay, NotAnMcapFileIsAnInputError) {
  test::ScratchDir dir;
  std::ofstream(dir / "junk.mcap") << "this is not a log";
  auto store = ingest::store::Store::open(dir / "x.db");
  EXPECT_THROW(replay_log(dir / "junk.mcap", store, std::make_shared<const base::geo::Egm96Geoid>(), {}, {}), base::core::InputError);
}

} // namespace
} // namespace ave::ingest::pipeline
