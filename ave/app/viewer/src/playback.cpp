// Timeline playback; see playback.hpp.
#include "ave/app/viewer/playback.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace ave::app::viewer {

std::int64_t Playback::cursor_ns(const app::scene::Timeline& timeline) const {
  if (live_) return timeline.end_ns();
  return t_ns_;
}

void Playback::scrub(const app::scene::Timeline& timeline, std::int64_t t_ns) {
  live_ = false;
  playing_ = false;
  t_ns_ = std::clamp(t_ns, timeline.start_ns(), std::max(timeline.start_ns(), timeline.end_ns()));
}

void Playback::play(const app::scene::Timeline& timeline) {
  const std::int64_t t = cursor_ns(timeline);
  live_ = false;
  playing_ = true;
  // Playing from the end would stop at once; replaying the session from its start is what an
  // operator pressing play there means.
  t_ns_ = t >= timeline.end_ns() ? timeline.start_ns() : t;
}

void Playback::pause() { playing_ = false; }

void Playback::go_live() {
  live_ = true;
  playing_ = false;
}

void Playback::set_speed(double speed) {
  if (!(speed > 0) || !std::isfinite(speed)) throw std::invalid_argument("play speed must be > 0");
  speed_ = speed;
}

void Playback::tick(const app::scene::Timeline& timeline, std::int64_t wall_elapsed_ns) {
  if (live_ || !playing_) return;
  if (wall_elapsed_ns < 0) wall_elapsed_ns = 0;
  t_ns_ = timeline.advance(t_ns_, wall_elapsed_ns, speed_);
  if (t_ns_ >= timeline.end_ns()) {
    t_ns_ = timeline.end_ns();
    playing_ = false;
  }
}

std::optional<std::int64_t> Playback::at_time_ns(const app::scene::Timeline& timeline) const {
  if (live_) return std::nullopt;
  return cursor_ns(timeline);
}

std::vector<const app::scene::PosedFrame*> Playback::frames_at_cursor(const app::scene::Timeline& timeline) const {
  if (timeline.empty()) return {};
  return timeline.frames_at(cursor_ns(timeline));
}

} // namespace ave::app::viewer
