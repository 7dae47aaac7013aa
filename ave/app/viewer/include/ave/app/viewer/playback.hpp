#pragma once
// The timeline as the viewer's UI drives it: a time cursor that follows the live end of the
// session until the operator scrubs or plays, play/pause at a speed, and what existed at the
// cursor. GL-free; times in int64 ns on the frame source's clock.
#include "ave/app/scene/timeline.hpp"

#include <cstdint>
#include <optional>
#include <vector>

namespace ave::app::viewer {

class Playback {
public:
  // Following the live end: the cursor is always the timeline's end (new frames show at once).
  bool live() const { return live_; }
  bool playing() const { return playing_; }
  double speed() const { return speed_; }
  // The cursor; when live, the timeline's end.
  std::int64_t cursor_ns(const app::scene::Timeline& timeline) const;

  // Moves the cursor (clamped to [start, end]); leaves live mode and pauses playback.
  void scrub(const app::scene::Timeline& timeline, std::int64_t t_ns);
  // Starts playing from the cursor (from the start when the cursor is at the end).
  void play(const app::scene::Timeline& timeline);
  void pause();
  void go_live();  // back to following the end
  void set_speed(double speed);  // > 0 (session seconds per wall second); throws std::invalid_argument

  // Called once per displayed frame with the wall time since the previous one (>= 0): advances
  // the cursor while playing; playback stops at the end (and stays there, not live).
  void tick(const app::scene::Timeline& timeline, std::int64_t wall_elapsed_ns);

  // The renderer's DrawOptions::at_time_ns: nullopt when live (everything), else the cursor.
  std::optional<std::int64_t> at_time_ns(const app::scene::Timeline& timeline) const;
  // The frames that existed at the cursor, oldest first.
  std::vector<const app::scene::PosedFrame*> frames_at_cursor(const app::scene::Timeline& timeline) const;

private:
  bool live_ = true;
  bool playing_ = false;
  double speed_ = 1.0;
  std::int64_t t_ns_ = 0;
};

} // namespace ave::app::viewer
