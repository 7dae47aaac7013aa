#pragma once
// A FrameSource that other threads push into (the live stream, a simulator): a bounded queue
// between the producer and the viewer thread. When full, the oldest undelivered frame is dropped
// and counted (a newer pose of a frame replaces its queued one).
#include "ave/app/scene/posed_frame.hpp"

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <mutex>

namespace ave::app::scene {

class QueueFrameSource final : public FrameSource {
public:
  explicit QueueFrameSource(std::string description, std::size_t capacity = 256);
  void push(PosedFrame frame);  // any thread
  std::vector<PosedFrame> poll() override;  // viewer thread: everything queued, in time order
  std::string describe() const override { return description_; }
  std::size_t dropped() const;

private:
  std::string description_;
  std::size_t capacity_;
  mutable std::mutex mutex_;
  std::deque<PosedFrame> queue_;
  std::size_t dropped_ = 0;
};

} // namespace ave::app::scene
