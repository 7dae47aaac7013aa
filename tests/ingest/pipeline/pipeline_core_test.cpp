#include "ingest/pipeline/pipeline_core.hpp"
#include "ingest/pipeline/store_digest.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/geo/geoid.hpp"
#include "ingest/synthetic/synthetic_phone.hpp"
#include "pipeline_test_util.hpp"
#include "test_support.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <sys/resource.h>

#include <cmath>
#include <csignal>
#include <numbers>

namespace ave::ingest::pipeline {
namespace {

const ingest::synthetic::SyntheticPhoneLog& core_phone_log() {
  static const ingest::synthetic::SyntheticPhoneLog log = [] {
    ingest::synthetic::SyntheticPhoneOptions o;
    o.duration_s = 30;
    o.start_W_m = Eigen::Vector3d(0, 0, 10);
    o.photo_width_px = 64;
    o.photo_height_px = 48;
    return ingest::synthetic::simulate_phone(o, ingest::synthetic::pattern_jpeg);
  }();
  return log;
}

struct CoreCollect final : PosedFrameSubscriber {
  std::vector<PosedFrameEvent> frames;
  void on_posed_frame(const PosedFrameEvent& f) override { frames.push_back(f); }
};
struct CountRecorder final : MessageRecorder {
  std::size_t n = 0;
  void record(const base::core::DeviceMessage&) override { ++n; }
};

// Runs the log through a core in batches of `batch` messages; returns the published frames.
std::vector<PosedFrameEvent> run(const std::filesystem::path& db, const std::vector<base::core::DeviceMessage>& messages, std::size_t batch,
                                 PipelineCounters* counters = nullptr) {
  auto store = ingest::store::Store::open(db);
  PipelineOptions o;
  o.world = test_util::add_test_world(store);
  o.session_kind = ingest::store::SessionKind::replay;
  o.clock_anchor = {core_phone_log().utc_ns_at_host_epoch, core_phone_log().host_epoch_ns};
  PipelineCore core(o, store, std::make_shared<const base::geo::Egm96Geoid>());
  CoreCollect c;
  CountRecorder r;
  core.add_subscriber(&c);
  core.set_recorder(&r);
  for (std::size_t i = 0; i < messages.size(); i += batch) {
    const std::size_t n = std::min(batch, messages.size() - i);
    core.process_batch(std::span<const base::core::DeviceMessage>(messages.data() + i, n));
  }
  core.finish();
  EXPECT_EQ(r.n, messages.size());
  if (counters) *counters = core.counters();
  return c.frames;
}

TEST(PipelineCore, PosesEveryFrameOfASimulatedPhoneNearTheTruth) {
  const auto& log = core_phone_log();
  ASSERT_GE(log.truth.size(), 6u);
  test::ScratchDir dir;
  PipelineCounters counters;
  const auto frames = run(dir / "a.db", log.messages, 64, &counters);
  ASSERT_EQ(frames.size(), log.truth.size());
  double sum_p2 = 0, sum_r2 = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const auto& f = frames[i];
    const auto& t = log.truth[i].true_pose;
    EXPECT_TRUE(std::filesystem::exists(f.image_path));
    const Eigen::Vector3d p(f.p_W_m[0], f.p_W_m[1], f.p_W_m[2]);
    const Eigen::Quaterniond q(f.q_W_C[0], f.q_W_C[1], f.q_W_C[2], f.q_W_C[3]);
    sum_p2 += (p - t.p_W_m).squaredNorm();
    const double a = q.angularDistance(t.q_W_C);
    sum_r2 += a * a;
  }
  const double rms_p = std::sqrt(sum_p2 / static_cast<double>(frames.size()));
  const double rms_deg = std::sqrt(sum_r2 / static_cast<double>(frames.size())) * 180 / std::numbers::pi;
  RecordProperty("rms_position_m", std::to_string(rms_p));
  RecordProperty("rms_rotation_deg", std::to_string(rms_deg));
  EXPECT_LT(rms_p, 6.0);
  EXPECT_LT(rms_deg, 4.0);
  const auto& dc = counters.devices.at(log.device);
  EXPECT_EQ(dc.frames_stored, log.truth.size());
  EXPECT_EQ(dc.poses, log.truth.size());
  EXPECT_EQ(dc.hellos, 1u);
  EXPECT_EQ(counters.messages, log.messages.size());

  auto store = ingest::store::Store::open(dir / "a.db", {ingest::store::OpenMode::read_only});
  const auto stored = store.frames_of_session(frames.front().session_id);
  EXPECT_EQ(stored.size(), log.truth.size());
  EXPECT_EQ(store.poses_of_frame(frames.front().frame_id).size(), 1u);
}

TEST(PipelineCore, SameMessagesGiveBitIdenticalStoreRowsWhateverTheBatching) {
  const auto& log = core_phone_log();
  test::ScratchDir dir;
  run(dir / "a.db", log.messages, 64);
  run(dir / "b.db", log.messages, 64);
  run(dir / "c.db", log.messages, 1);
  const auto a = digest_store(dir / "a.db"), b = digest_store(dir / "b.db"), c = digest_store(dir / "c.db");
  EXPECT_EQ(a.tables, b.tables);
  EXPECT_EQ(a.tables, c.tables);
  EXPECT_GT(a.rows.at("poses"), 0);
  EXPECT_EQ(a.rows.at("poses"), a.rows.at("frames"));
}

TEST(PipelineCore, MalformedFramesAndSamplesAreCountedAndTheRestGoesOn) {
  auto messages = core_phone_log().messages;
  const std::string dev = core_phone_log().device;
  std::size_t corrupted = 0, nan_samples = 0;
  for (auto& m : messages) {
    if (auto* f = std::get_if<base::core::CameraFrame>(&m.payload); f && corrupted < 2) {
      if (corrupted == 0) f->data.resize(2);      // truncated
      else f->width_px = 1 << 20;                  // absurd size
      ++corrupted;
    }
    if (auto* g = std::get_if<base::core::GyroSample>(&m.payload); g && nan_samples < 5 && g->t.host_ns % 7 == 0) {
      g->omega_B_rad_s.x() = std::numeric_limits<double>::quiet_NaN();
      ++nan_samples;
    }
  }
  ASSERT_EQ(corrupted, 2u);
  test::ScratchDir dir;
  PipelineCounters counters;
  const auto frames = run(dir / "a.db", messages, 64, &counters);
  const auto& dc = counters.devices.at(dev);
  EXPECT_EQ(dc.frames_rejected, 2u);
  EXPECT_EQ(dc.samples_rejected, nan_samples);
  EXPECT_EQ(frames.size(), core_phone_log().truth.size() - 2);
}

// Issue 14, cases 1, 8 and 9, through the core itself (as a crafted log replays them): a HELLO
// the store cannot hold, images that only start like a JPEG, a frame time that would overflow.
// Each is rejected and counted for its device; the phone beside them loses nothing.
TEST(PipelineCore, HostileMessagesAreRejectedOneByOneAndTheRestIsStored) {
  auto messages = core_phone_log().messages;
  const std::string dev = core_phone_log().device;
  base::core::DeviceHello evil;
  evil.kind = "phone";
  evil.platform = "android";
  evil.serial = "EVIL-1";
  evil.config_json = "{\"a\":" + std::string(2000, '[') + std::string(2000, ']') + "}";
  messages.insert(messages.begin() + 10, base::core::DeviceMessage{"EVIL-1", evil});
  std::size_t spoiled = 0;
  for (auto& m : messages) {
    auto* f = std::get_if<base::core::CameraFrame>(&m.payload);
    if (!f || spoiled >= 4) continue;
    switch (spoiled++) {
    case 0:  // random bytes after FF D8 FF
      for (std::size_t i = 3; i < f->data.size(); ++i) f->data[i] = static_cast<std::uint8_t>(i * 2654435761U >> 13);
      break;
    case 1: f->data.resize(f->data.size() / 2); break;  // a truncated JPEG
    case 2: f->width_px = f->height_px = 16384; break;  // a small image claiming to be huge
    case 3: f->timing.exposure_start.device_ns = std::numeric_limits<std::int64_t>::max() - 1; break;
    }
  }
  ASSERT_EQ(spoiled, 4u);
  test::ScratchDir dir;
  PipelineCounters counters;
  std::vector<PosedFrameEvent> frames;
  ASSERT_NO_THROW(frames = run(dir / "hostile.db", messages, 64, &counters));
  EXPECT_EQ(counters.messages_rejected, 1u);
  EXPECT_EQ(counters.devices.at("EVIL-1").messages_rejected, 1u);
  EXPECT_EQ(counters.devices.at(dev).messages_rejected, 0u);
  EXPECT_EQ(counters.devices.at(dev).frames_rejected, 4u);
  EXPECT_EQ(frames.size(), core_phone_log().truth.size() - 4);
  for (const auto& f : frames) EXPECT_GE(f.device_ns, 0);
}

TEST(PipelineCore, DevicesWithoutIntrinsicsAreStoredButNotPosed) {
  auto messages = core_phone_log().messages;
  for (auto& m : messages)
    if (auto* f = std::get_if<base::core::CameraFrame>(&m.payload)) f->fx_px = f->fy_px = 0;
  test::ScratchDir dir;
  PipelineCounters counters;
  const auto frames = run(dir / "a.db", messages, 64, &counters);
  EXPECT_TRUE(frames.empty());
  EXPECT_EQ(counters.devices.at(core_phone_log().device).frames_stored, core_phone_log().truth.size());
}

// Issue 14, case 4: a batch the store cannot take (a full disk: here a file-size limit on the
// store's files) is rolled back whole, and so are the counters: they never say a frame is stored
// that the store does not hold.
TEST(PipelineCore, ABatchTheStoreCannotTakeLeavesTheCountersAsTheStoreHolds) {
  test::ScratchDir dir;
  std::signal(SIGXFSZ, SIG_IGN);
  auto store = ingest::store::Store::open(dir / "full.db");
  PipelineOptions o;
  o.world = test_util::add_test_world(store);
  o.clock_anchor = {core_phone_log().utc_ns_at_host_epoch, core_phone_log().host_epoch_ns};
  PipelineCore core(o, store, std::make_shared<const base::geo::Egm96Geoid>());
  const auto& messages = core_phone_log().messages;
  rlimit saved{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &saved), 0);
  std::size_t i = 0, failed_batches = 0;
  constexpr std::size_t kBatch = 256;
  for (; i < messages.size() / 3; i += kBatch)
    core.process_batch(std::span<const base::core::DeviceMessage>(messages.data() + i, std::min(kBatch, messages.size() - i)));
  const std::uint64_t stored_before = core.counters().frames_stored;
  ASSERT_GT(stored_before, 0u);
  rlimit tight = saved;
  tight.rlim_cur = 4096;  // below the store's files: every write that grows one fails
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &tight), 0);
  for (; i < messages.size(); i += kBatch) {
    try {
      core.process_batch(std::span<const base::core::DeviceMessage>(messages.data() + i, std::min(kBatch, messages.size() - i)));
    } catch (const base::core::OutputError&) {
      ++failed_batches;
    }
  }
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &saved), 0);
  EXPECT_GT(failed_batches, 0u);
  EXPECT_EQ(core.counters().frames_stored, static_cast<std::uint64_t>(store.frames_after(0).size()));
  EXPECT_EQ(core.counters().poses_stored, static_cast<std::uint64_t>(store.poses_after(0).size()));
}

// Issue 14 (the soak): devices that come and go under new ids must not grow memory. A HELLO or
// rejected data costs no pose estimator; beyond max_groups the idlest group is forgotten.
TEST(PipelineCore, PoseEstimatorsAreMadeForDataAndBoundedInNumber) {
  test::ScratchDir dir;
  auto store = ingest::store::Store::open(dir / "groups.db");
  PipelineOptions o;
  o.world = test_util::add_test_world(store);
  o.max_groups = 2;
  PipelineCore core(o, store, std::make_shared<const base::geo::Egm96Geoid>());
  base::core::DeviceHello hello;
  hello.serial = "HELLO-ONLY";
  core.process({"HELLO-ONLY", hello});
  base::core::GyroSample bad;
  bad.t.host_ns = 10;
  bad.omega_B_rad_s = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  core.process({"NAN-ONLY", bad});
  EXPECT_EQ(core.estimator("HELLO-ONLY"), nullptr);
  EXPECT_EQ(core.estimator("NAN-ONLY"), nullptr);
  for (const auto& [id, t] : std::vector<std::pair<std::string, std::int64_t>>{{"A", 100}, {"B", 200}, {"A", 300}, {"C", 400}}) {
    base::core::GyroSample g;
    g.t.host_ns = t;
    g.t.device_ns = t;
    core.process({id, g});
  }
  EXPECT_NE(core.estimator("A"), nullptr);  // used at 300: B was the idlest when C came
  EXPECT_EQ(core.estimator("B"), nullptr);
  EXPECT_NE(core.estimator("C"), nullptr);
  EXPECT_EQ(core.counters().devices.at("B").gyro, 1u);  // what it sent is still counted
}

TEST(PipelineCore, ADeviceClockJumpIsCountedAndTheDaemonGoesOn) {
  // The phone reboots halfway: its clock restarts 100 s earlier (host time runs on).
  auto messages = core_phone_log().messages;
  const std::size_t half = messages.size() / 2;
  std::size_t frames_before = 0;
  for (std::size_t i = 0; i < messages.size(); ++i) {
    std::visit(
        [&](auto& p) {
          using T = std::decay_t<decltype(p)>;
          if constexpr (std::is_same_v<T, base::core::CameraFrame>) {
            if (i < half) ++frames_before;
            if (i >= half) p.timing.exposure_start.device_ns -= 100'000'000'000;
          } else {
            if (i >= half) p.t.device_ns -= 100'000'000'000;
          }
        },
        messages[i].payload);
  }
  test::ScratchDir dir;
  auto store = ingest::store::Store::open(dir / "a.db");
  PipelineOptions o;
  o.world = test_util::add_test_world(store);
  o.clock_anchor = {core_phone_log().utc_ns_at_host_epoch, core_phone_log().host_epoch_ns};
  PipelineCore core(o, store, std::make_shared<const base::geo::Egm96Geoid>());
  CoreCollect c;
  core.add_subscriber(&c);
  for (std::size_t i = 0; i < messages.size(); i += 64)
    core.process_batch(std::span<const base::core::DeviceMessage>(messages.data() + i, std::min<std::size_t>(64, messages.size() - i)));
  const auto* est = core.estimator(core_phone_log().device);
  ASSERT_NE(est, nullptr);
  const auto* clock = est->clock(core_phone_log().device);
  ASSERT_NE(clock, nullptr);
  EXPECT_GE(clock->counters().jumps_detected + clock->counters().rejected(), 1u);
  core.finish();
  const auto& dc = core.counters().devices.at(core_phone_log().device);
  EXPECT_EQ(dc.messages, messages.size());                // nothing lost: every message processed
  EXPECT_EQ(dc.frames_stored, core_phone_log().truth.size());  // and every frame stored
  EXPECT_GE(c.frames.size(), frames_before > 0 ? frames_before - 1 : 0);  // the poses before the jump
}

} // namespace
} // namespace ave::ingest::pipeline
