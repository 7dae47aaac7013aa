#include "ave/app/scene/queue_source.hpp"
#include "ave/app/scene/timeline.hpp"

#include <gtest/gtest.h>

#include <thread>

namespace {

using ave::app::scene::PosedFrame;

PosedFrame at(std::int64_t id, std::int64_t t_ns) {
  PosedFrame f;
  f.frame_id = id;
  f.time_ns = t_ns;
  return f;
}

TEST(Timeline, OrdersByTimeThenIdAndReplacesById) {
  ave::app::scene::Timeline t;
  EXPECT_TRUE(t.empty());
  EXPECT_EQ(t.start_ns(), 0);
  t.add(at(3, 300));
  t.add(at(1, 100));
  t.add(at(2, 100));
  t.add(at(4, 50));
  ASSERT_EQ(t.frames().size(), 4u);
  EXPECT_EQ(t.frames()[0].frame_id, 4);
  EXPECT_EQ(t.frames()[1].frame_id, 1);
  EXPECT_EQ(t.frames()[2].frame_id, 2);
  t.add(at(4, 400));  // a new pose/time for frame 4 moves it
  ASSERT_EQ(t.frames().size(), 4u);
  EXPECT_EQ(t.frames().back().frame_id, 4);
  EXPECT_EQ(t.start_ns(), 100);
  EXPECT_EQ(t.end_ns(), 400);
}

TEST(Timeline, FramesAtAndWindow) {
  ave::app::scene::Timeline t;
  for (int i = 1; i <= 5; ++i) t.add(at(i, i * 100));
  EXPECT_TRUE(t.frames_at(99).empty());
  EXPECT_EQ(t.frames_at(300).size(), 3u);
  const auto w = t.frames_at(300, 150);  // (150, 300]
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0]->frame_id, 2);
  EXPECT_EQ(w[1]->frame_id, 3);
  EXPECT_EQ(t.latest_at(350)->frame_id, 3);
  EXPECT_EQ(t.latest_at(50), nullptr);
  EXPECT_EQ(t.find(5)->time_ns, 500);
  EXPECT_EQ(t.find(9), nullptr);
}

TEST(Timeline, AdvanceSaturatesAtTheEnds) {
  ave::app::scene::Timeline t;
  t.add(at(1, 1000));
  t.add(at(2, 5000));
  EXPECT_EQ(t.advance(1000, 1000, 2.0), 3000);
  EXPECT_EQ(t.advance(1000, 1000000, 2.0), 5000);
  EXPECT_EQ(t.advance(4000, 1000, -10.0), 1000);  // playing backwards stops at the start
  EXPECT_EQ(t.advance(4000, std::numeric_limits<std::int64_t>::max(), 1e9), 5000);
}

TEST(Timeline, IncludedTimesWidenTheAxisWithoutFrames) {
  ave::app::scene::Timeline t;
  t.include(700);  // a track seen before any frame arrived
  EXPECT_FALSE(t.empty());
  EXPECT_TRUE(t.frames().empty());
  EXPECT_EQ(t.start_ns(), 700);
  EXPECT_EQ(t.end_ns(), 700);
  t.include(200);
  EXPECT_EQ(t.start_ns(), 200);
  EXPECT_EQ(t.advance(200, 100, 2.0), 400);  // playable although no frame exists
  t.add(at(1, 500));
  t.add(at(2, 900));
  EXPECT_EQ(t.start_ns(), 200);  // the earlier included time
  EXPECT_EQ(t.end_ns(), 900);    // the later frame
  EXPECT_TRUE(t.frames_at(450).empty());
  EXPECT_EQ(t.frames_at(900).size(), 2u);
}

TEST(QueueFrameSource, DeliversInTimeOrderAndDropsOldestWhenFull) {
  ave::app::scene::QueueFrameSource q("test", 3);
  q.push(at(1, 30));
  q.push(at(2, 10));
  q.push(at(1, 40));  // replaces the queued frame 1, no drop
  EXPECT_EQ(q.dropped(), 0u);
  q.push(at(3, 20));
  q.push(at(4, 50));  // full: frame 1 (oldest pushed) goes
  EXPECT_EQ(q.dropped(), 1u);
  const auto got = q.poll();
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[0].frame_id, 2);
  EXPECT_EQ(got[1].frame_id, 3);
  EXPECT_EQ(got[2].frame_id, 4);
  EXPECT_TRUE(q.poll().empty());
  EXPECT_EQ(q.describe(), "test");
}

TEST(QueueFrameSource, ProducerThreadsLoseNothingBelowCapacity) {
  ave::app::scene::QueueFrameSource q("threads", 10000);
  std::thread a([&] { for (int i = 0; i < 2000; ++i) q.push(at(i, i)); });
  std::thread b([&] { for (int i = 2000; i < 4000; ++i) q.push(at(i, i)); });
  std::size_t seen = 0;
  while (seen < 4000) seen += q.poll().size();
  a.join();
  b.join();
  EXPECT_EQ(seen, 4000u);
  EXPECT_EQ(q.dropped(), 0u);
}

} // namespace
