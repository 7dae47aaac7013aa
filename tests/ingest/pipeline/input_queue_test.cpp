#include "ingest/pipeline/input_queue.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

namespace ave::ingest::pipeline {
namespace {

base::core::DeviceMessage gyro(std::int64_t host_ns, const std::string& device = "d") {
  base::core::GyroSample g;
  g.t.host_ns = host_ns;
  g.t.device_ns = host_ns;
  return {device, g};
}

TEST(InputQueue, FullQueueBlocksTheProducerAndLosesNothing) {
  auto hub = std::make_shared<InputHub>();
  auto q = hub->add_queue("phone", QueueLimits{8, 64u << 20}, hub);
  constexpr int n = 10000;
  std::thread producer([&] {
    for (int i = 1; i <= n; ++i) ASSERT_TRUE(q->push(gyro(i)));
  });
  std::int64_t expected = 1;
  while (expected <= n) {
    for (auto& m : hub->pop_batch(3, std::chrono::milliseconds(100))) {
      EXPECT_EQ(std::get<base::core::GyroSample>(m.payload).t.host_ns, expected);
      ++expected;
    }
  }
  producer.join();
  const auto c = q->counters();
  EXPECT_EQ(c.pushed, static_cast<std::uint64_t>(n));
  EXPECT_EQ(c.popped, static_cast<std::uint64_t>(n));
  EXPECT_LE(c.max_depth, 8u);
  EXPECT_GT(c.producer_waits, 0u);  // the consumer takes 3 at a time; the producer must have waited
}

TEST(InputQueue, FrameBytesBoundTheQueue) {
  auto hub = std::make_shared<InputHub>();
  auto q = hub->add_queue("camera", QueueLimits{1000, 32u << 20}, hub);
  base::core::CameraFrame f;
  f.timing.exposure_start.host_ns = 1;
  f.data.assign(12u << 20, 0xAB);
  ASSERT_TRUE(q->push({"cam", f}));
  ASSERT_TRUE(q->push({"cam", f}));
  std::atomic<bool> third_done{false};
  std::thread producer([&] {
    EXPECT_TRUE(q->push({"cam", f}));  // 36 MiB would exceed 32: waits for a pop
    third_done = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_FALSE(third_done.load());
  EXPECT_EQ(q->counters().frame_bytes, 24u << 20);
  ASSERT_TRUE(q->try_pop());
  producer.join();
  EXPECT_TRUE(third_done.load());
  EXPECT_EQ(q->counters().frame_bytes, 24u << 20);
}

TEST(InputQueue, CloseUnblocksProducersAndKeepsWhatWasQueued) {
  auto hub = std::make_shared<InputHub>();
  auto q = hub->add_queue("phone", QueueLimits{2, 64u << 20}, hub);
  ASSERT_TRUE(q->push(gyro(1)));
  ASSERT_TRUE(q->push(gyro(2)));
  std::thread producer([&] { EXPECT_FALSE(q->push(gyro(3))); });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  hub->close_all();
  producer.join();
  EXPECT_EQ(q->counters().refused_closed, 1u);
  const auto batch = hub->pop_batch(10, std::chrono::milliseconds(10));
  ASSERT_EQ(batch.size(), 2u);
}

TEST(InputHub, MergesQueuesByHostArrivalTime) {
  auto hub = std::make_shared<InputHub>();
  auto a = hub->add_queue("a", QueueLimits{}, hub);
  auto b = hub->add_queue("b", QueueLimits{}, hub);
  for (std::int64_t t : {1, 4, 5}) ASSERT_TRUE(a->push(gyro(t, "a")));
  for (std::int64_t t : {2, 3, 5, 6}) ASSERT_TRUE(b->push(gyro(t, "b")));
  const auto batch = hub->pop_batch(100, std::chrono::milliseconds(10));
  ASSERT_EQ(batch.size(), 7u);
  std::vector<std::pair<std::int64_t, std::string>> got;
  for (const auto& m : batch) got.emplace_back(base::core::host_time_ns(m.payload), m.device);
  const std::vector<std::pair<std::int64_t, std::string>> want{{1, "a"}, {2, "b"}, {3, "b"}, {4, "a"}, {5, "a"}, {5, "b"}, {6, "b"}};
  EXPECT_EQ(got, want);  // equal times: the queue added first
}

TEST(InputQueue, RefusesLimitsThatCannotHoldOneFrame) {
  EXPECT_THROW(InputQueue("x", QueueLimits{0, 64u << 20}, {}), std::invalid_argument);
  EXPECT_THROW(InputQueue("x", QueueLimits{10, 1u << 20}, {}), std::invalid_argument);
}

} // namespace
} // namespace ave::ingest::pipeline
