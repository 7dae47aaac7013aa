#pragma once
// The session's time axis as the viewer scrubs and plays it: which frames (and, later,
// detections and tracks) existed at a moment. GL-free; time in int64 ns on the source's clock.
#include "ave/app/scene/posed_frame.hpp"

#include <cstdint>
#include <optional>
#include <vector>

namespace ave::app::scene {

class Timeline {
public:
  // Adds or replaces (by frame_id) a frame.
  void add(const PosedFrame& frame);
  // Makes the time axis reach `t_ns` without a frame there (e.g. a track's sightings), so the
  // cursor can be scrubbed and played over it.
  void include(std::int64_t t_ns);
  // No frames and no included times.
  bool empty() const { return frames_.empty() && !included_; }
  std::int64_t start_ns() const;  // earliest frame or included time; 0 when empty
  std::int64_t end_ns() const;    // latest frame or included time; 0 when empty
  const std::vector<PosedFrame>& frames() const { return frames_; }  // sorted by (time_ns, frame_id)

  // Frames with time_ns <= t, oldest first; `window_ns` limits it to (t - window, t].
  std::vector<const PosedFrame*> frames_at(std::int64_t t_ns, std::optional<std::int64_t> window_ns = std::nullopt) const;
  // The latest frame with time_ns <= t, if any.
  const PosedFrame* latest_at(std::int64_t t_ns) const;
  const PosedFrame* find(std::int64_t frame_id) const;

  // Playback: advances `t_ns` by `wall_elapsed_ns * speed`, stopping at end_ns().
  std::int64_t advance(std::int64_t t_ns, std::int64_t wall_elapsed_ns, double speed) const;

private:
  std::vector<PosedFrame> frames_;
  struct Span {
    std::int64_t first_ns, last_ns;
  };
  std::optional<Span> included_;
};

} // namespace ave::app::scene
