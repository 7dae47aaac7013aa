// The timeline as the viewer's UI uses it: live follow, scrub, play at a speed, what existed at t.
#include "ave/app/viewer/playback.hpp"

#include <gtest/gtest.h>

namespace {

constexpr std::int64_t s = 1'000'000'000;

ave::app::scene::PosedFrame frame(std::int64_t id, std::int64_t t) {
  ave::app::scene::PosedFrame f;
  f.frame_id = id;
  f.time_ns = t;
  f.intrinsics = ave::world::camera::CameraIntrinsics::from_hfov(640, 480, 60.0);
  return f;
}

std::vector<std::int64_t> ids(const std::vector<const ave::app::scene::PosedFrame*>& frames) {
  std::vector<std::int64_t> out;
  for (const auto* f : frames) out.push_back(f->frame_id);
  return out;
}

TEST(Playback, LiveFollowsNewFramesUntilScrubbed) {
  ave::app::scene::Timeline timeline;
  ave::app::viewer::Playback p;
  EXPECT_TRUE(p.live());
  EXPECT_TRUE(p.frames_at_cursor(timeline).empty());
  timeline.add(frame(1, 100 * s));
  timeline.add(frame(2, 110 * s));
  EXPECT_EQ(p.cursor_ns(timeline), 110 * s);
  EXPECT_FALSE(p.at_time_ns(timeline));  // live: the renderer draws everything
  timeline.add(frame(3, 130 * s));       // a frame arrives: it shows at once
  EXPECT_EQ(p.cursor_ns(timeline), 130 * s);
  EXPECT_EQ(ids(p.frames_at_cursor(timeline)), (std::vector<std::int64_t>{1, 2, 3}));

  p.scrub(timeline, 105 * s);
  EXPECT_FALSE(p.live());
  EXPECT_EQ(p.at_time_ns(timeline), 105 * s);
  EXPECT_EQ(ids(p.frames_at_cursor(timeline)), (std::vector<std::int64_t>{1}));
  timeline.add(frame(4, 140 * s));  // scrubbed: new frames do not move the cursor
  EXPECT_EQ(p.cursor_ns(timeline), 105 * s);
  // Scrubbing is clamped to the session.
  p.scrub(timeline, 0);
  EXPECT_EQ(p.cursor_ns(timeline), 100 * s);
  p.scrub(timeline, 1000 * s);
  EXPECT_EQ(p.cursor_ns(timeline), 140 * s);
  p.go_live();
  EXPECT_TRUE(p.live());
  EXPECT_FALSE(p.at_time_ns(timeline));
}

TEST(Playback, PlaysAtItsSpeedAndStopsAtTheEnd) {
  ave::app::scene::Timeline timeline;
  for (int i = 0; i < 5; ++i) timeline.add(frame(10 + i, (100 + 10 * i) * s));  // 100 .. 140 s
  ave::app::viewer::Playback p;
  p.play(timeline);  // from the live end: replays from the start
  EXPECT_TRUE(p.playing());
  EXPECT_EQ(p.cursor_ns(timeline), 100 * s);
  p.set_speed(4.0);
  p.tick(timeline, s);  // one wall second at 4x
  EXPECT_EQ(p.cursor_ns(timeline), 104 * s);
  EXPECT_EQ(ids(p.frames_at_cursor(timeline)), (std::vector<std::int64_t>{10}));
  p.tick(timeline, 2 * s);
  EXPECT_EQ(p.cursor_ns(timeline), 112 * s);
  EXPECT_EQ(ids(p.frames_at_cursor(timeline)), (std::vector<std::int64_t>{10, 11}));
  p.pause();
  p.tick(timeline, 10 * s);  // paused: no movement
  EXPECT_EQ(p.cursor_ns(timeline), 112 * s);
  p.play(timeline);  // resumes where it was
  EXPECT_EQ(p.cursor_ns(timeline), 112 * s);
  p.tick(timeline, 100 * s);
  EXPECT_EQ(p.cursor_ns(timeline), 140 * s);
  EXPECT_FALSE(p.playing());  // stopped at the end, not live
  EXPECT_FALSE(p.live());
  EXPECT_EQ(p.frames_at_cursor(timeline).size(), 5u);
  EXPECT_THROW(p.set_speed(0.0), std::invalid_argument);
  EXPECT_THROW(p.set_speed(-1.0), std::invalid_argument);
  // Scrubbing pauses.
  p.play(timeline);
  p.scrub(timeline, 120 * s);
  EXPECT_FALSE(p.playing());
}

} // namespace
