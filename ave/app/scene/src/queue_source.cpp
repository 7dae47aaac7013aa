#include "ave/app/scene/queue_source.hpp"

#include <algorithm>

namespace ave::app::scene {

QueueFrameSource::QueueFrameSource(std::string description, std::size_t capacity)
    : description_(std::move(description)), capacity_(std::max<std::size_t>(capacity, 1)) {}

void QueueFrameSource::push(PosedFrame frame) {
  std::lock_guard lock(mutex_);
  // A newer pose of a frame still waiting supersedes it: the viewer only ever needs the latest.
  const auto same = std::find_if(queue_.begin(), queue_.end(),
                                 [&](const PosedFrame& f) { return f.frame_id == frame.frame_id; });
  if (same != queue_.end()) {
    *same = std::move(frame);
    return;
  }
  if (queue_.size() >= capacity_) {
    queue_.pop_front();
    ++dropped_;
  }
  queue_.push_back(std::move(frame));
}

std::vector<PosedFrame> QueueFrameSource::poll() {
  std::deque<PosedFrame> taken;
  {
    std::lock_guard lock(mutex_);
    taken.swap(queue_);
  }
  std::vector<PosedFrame> out(std::make_move_iterator(taken.begin()), std::make_move_iterator(taken.end()));
  std::stable_sort(out.begin(), out.end(), [](const PosedFrame& a, const PosedFrame& b) { return a.time_ns < b.time_ns; });
  return out;
}

std::size_t QueueFrameSource::dropped() const {
  std::lock_guard lock(mutex_);
  return dropped_;
}

} // namespace ave::app::scene
