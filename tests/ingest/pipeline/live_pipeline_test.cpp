#include "ingest/pipeline/live_pipeline.hpp"

#include "ave/base/geo/geoid.hpp"
#include "ingest/synthetic/synthetic_phone.hpp"
#include "pipeline_test_util.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <thread>

namespace ave::ingest::pipeline {
namespace {

ingest::synthetic::SyntheticPhoneLog phone(std::uint64_t seed) {
  ingest::synthetic::SyntheticPhoneOptions o;
  o.duration_s = 20;
  o.seed = seed;
  o.start_W_m = Eigen::Vector3d(10.0 * static_cast<double>(seed), 0, 10);
  o.photo_width_px = 32;
  o.photo_height_px = 24;
  return ingest::synthetic::simulate_phone(o, ingest::synthetic::pattern_jpeg);
}

struct LiveCollect final : PosedFrameSubscriber {
  std::map<std::string, std::size_t> per_device;
  void on_posed_frame(const PosedFrameEvent& f) override { ++per_device[f.device]; }
};

// A source that replays a prepared message list from its own thread, as fast as it is let.
class ListSource final : public DeviceSource {
public:
  explicit ListSource(std::vector<base::core::DeviceMessage> m) : messages_(std::move(m)) {}
  std::string name() const override { return "list " + (messages_.empty() ? std::string() : messages_.front().device); }
  void start(DeviceSink sink) override {
    thread_ = std::thread([this, deliver = sink.deliver] {
      for (auto& m : messages_)
        if (!deliver(base::core::DeviceMessage(m))) return;
      done_ = true;
    });
  }
  void stop() override {
    if (thread_.joinable()) thread_.join();
  }
  bool done() const { return done_; }

private:
  std::vector<base::core::DeviceMessage> messages_;
  std::thread thread_;
  std::atomic<bool> done_{false};
};

TEST(LivePipeline, ThreePhonesAtOnceLoseNothingAndAreAllPosed) {
  test::ScratchDir dir;
  auto store = ingest::store::Store::open(dir / "live.db");
  const std::vector<ingest::synthetic::SyntheticPhoneLog> logs{phone(1), phone(2), phone(3)};
  PipelineOptions o;
  o.world = test_util::add_test_world(store);
  o.clock_anchor = {logs[0].utc_ns_at_host_epoch, logs[0].host_epoch_ns};
  PipelineCore core(o, store, std::make_shared<const base::geo::Egm96Geoid>());
  LiveCollect c;
  core.add_subscriber(&c);
  LivePipelineOptions lo;
  lo.queue.max_messages = 64;  // small: the producers are throttled, not dropped
  LivePipeline live(core, lo);
  std::vector<ListSource*> sources;
  for (const auto& l : logs) {
    auto s = std::make_unique<ListSource>(l.messages);
    sources.push_back(s.get());
    live.add_source(std::move(s));
  }
  live.start();
  for (auto* s : sources)
    while (!s->done()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const auto before_stop = live.counters();
  live.stop();
  for (const auto& l : logs) {
    const auto& dc = core.counters().devices.at(l.device);
    EXPECT_EQ(dc.messages, l.messages.size()) << l.device;  // every IMU and GNSS sample processed
    EXPECT_EQ(c.per_device[l.device], l.truth.size()) << l.device;
    EXPECT_LE(before_stop.queues.at(l.device).max_depth, 64u);
  }
  std::uint64_t waits = 0;
  for (const auto& [id, q] : live.counters().queues) waits += q.producer_waits;
  EXPECT_GT(waits, 0u);  // the producers outran the pipeline and were held back
}

TEST(LivePipeline, DevicesBeyondTheLimitAreRefusedAndCounted) {
  test::ScratchDir dir;
  auto store = ingest::store::Store::open(dir / "live.db");
  PipelineOptions o;
  o.world = test_util::add_test_world(store);
  PipelineCore core(o, store, std::make_shared<const base::geo::Egm96Geoid>());
  LivePipelineOptions lo;
  lo.max_devices = 2;
  LivePipeline live(core, lo);
  live.start();
  for (int d = 0; d < 5; ++d) {
    base::core::GyroSample g;
    g.t.host_ns = 1000 + d;
    const bool taken = live.deliver({"dev" + std::to_string(d), g});
    EXPECT_EQ(taken, d < 2);
  }
  live.stop();
  EXPECT_EQ(live.counters().refused_devices, 3u);
  EXPECT_EQ(core.counters().messages, 2u);
}

// Issue 14, case 2: connections that come and go (each a new id) give their slot back, so the
// 71st device gets one as the first did, and its messages are processed.
TEST(LivePipeline, SlotsOfReleasedDevicesAreGivenBack) {
  test::ScratchDir dir;
  auto store = ingest::store::Store::open(dir / "live.db");
  PipelineOptions o;
  o.world = test_util::add_test_world(store);
  PipelineCore core(o, store, std::make_shared<const base::geo::Egm96Geoid>());
  LivePipelineOptions lo;
  lo.max_devices = 4;
  lo.stats_interval = std::chrono::milliseconds(20);
  LivePipeline live(core, lo);
  live.start();
  // Admission waits (briefly) for the pipeline to drain a released device's queue.
  const auto admit_soon = [&](const std::string& id) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (!live.admit(id))
      if (std::chrono::steady_clock::now() > until) return false;
    return true;
  };
  for (int d = 0; d < 70; ++d) {
    const std::string id = "tcp:127.0.0.1:" + std::to_string(40000 + d);
    ASSERT_TRUE(admit_soon(id)) << d;
    base::core::GyroSample g;
    g.t.host_ns = 1000 + d;
    EXPECT_TRUE(live.deliver({id, g}));
    live.release(id);
  }
  ASSERT_TRUE(admit_soon("REAL-PHONE"));
  base::core::GyroSample g;
  g.t.host_ns = 5000;
  EXPECT_TRUE(live.deliver({"REAL-PHONE", g}));
  live.stop();
  EXPECT_GE(live.counters().released_devices, 66u);
  EXPECT_EQ(core.counters().messages, 71u);
  EXPECT_EQ(core.counters().devices.at("REAL-PHONE").gyro, 1u);
  // A device holding its slot keeps it: the limit still holds for devices that stay.
  EXPECT_LE(live.counters().queues.size(), 4u);
}

} // namespace
} // namespace ave::ingest::pipeline
