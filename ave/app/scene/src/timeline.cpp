#include "ave/app/scene/timeline.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ave::app::scene {
namespace {

bool frame_earlier(const PosedFrame& a, const PosedFrame& b) {
  return a.time_ns != b.time_ns ? a.time_ns < b.time_ns : a.frame_id < b.frame_id;
}

} // namespace

void Timeline::add(const PosedFrame& frame) {
  const auto same = std::find_if(frames_.begin(), frames_.end(), [&](const PosedFrame& f) { return f.frame_id == frame.frame_id; });
  if (same != frames_.end()) frames_.erase(same);
  frames_.insert(std::upper_bound(frames_.begin(), frames_.end(), frame, frame_earlier), frame);
}

void Timeline::include(std::int64_t t_ns) {
  if (!included_) included_ = Span{t_ns, t_ns};
  included_->first_ns = std::min(included_->first_ns, t_ns);
  included_->last_ns = std::max(included_->last_ns, t_ns);
}

std::int64_t Timeline::start_ns() const {
  if (frames_.empty()) return included_ ? included_->first_ns : 0;
  return included_ ? std::min(frames_.front().time_ns, included_->first_ns) : frames_.front().time_ns;
}

std::int64_t Timeline::end_ns() const {
  if (frames_.empty()) return included_ ? included_->last_ns : 0;
  return included_ ? std::max(frames_.back().time_ns, included_->last_ns) : frames_.back().time_ns;
}

std::vector<const PosedFrame*> Timeline::frames_at(std::int64_t t_ns, std::optional<std::int64_t> window_ns) const {
  std::vector<const PosedFrame*> out;
  for (const auto& f : frames_) {
    if (f.time_ns > t_ns) break;
    if (window_ns && f.time_ns <= t_ns - *window_ns) continue;
    out.push_back(&f);
  }
  return out;
}

const PosedFrame* Timeline::latest_at(std::int64_t t_ns) const {
  const PosedFrame* latest = nullptr;
  for (const auto& f : frames_) {
    if (f.time_ns > t_ns) break;
    latest = &f;
  }
  return latest;
}

const PosedFrame* Timeline::find(std::int64_t frame_id) const {
  const auto it = std::find_if(frames_.begin(), frames_.end(), [&](const PosedFrame& f) { return f.frame_id == frame_id; });
  return it == frames_.end() ? nullptr : &*it;
}

std::int64_t Timeline::advance(std::int64_t t_ns, std::int64_t wall_elapsed_ns, double speed) const {
  if (empty()) return t_ns;
  const double step = static_cast<double>(wall_elapsed_ns) * speed;
  // Saturate rather than overflow: a huge speed or a long pause just reaches the end.
  const double target = static_cast<double>(t_ns) + step;
  if (target >= static_cast<double>(end_ns())) return end_ns();
  if (target <= static_cast<double>(start_ns())) return start_ns();
  return static_cast<std::int64_t>(std::llround(target));
}

} // namespace ave::app::scene
