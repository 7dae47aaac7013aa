#pragma once
// The boundary between the device threads and the pipeline thread: one bounded queue per source,
// and a hub the pipeline thread waits on.
//
// Policy when a queue is full: the producer BLOCKS (backpressure) — nothing that reached a queue
// is ever dropped, IMU and GNSS included. A device that sends faster than the pipeline takes is
// thereby throttled at its own transport (its reader thread waits, the kernel's socket or USB
// buffers fill, the device sees flow control or drops on its side, which its sequence numbers
// show); other devices, with queues of their own, are unaffected. Memory is bounded by
// max_messages per queue and max_frame_bytes of image data per queue. Every wait is counted.
#include "ave/base/core/device_messages.hpp"

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace ave::ingest::pipeline {

struct QueueLimits {
  std::size_t max_messages = 65536;             // > 0
  std::size_t max_frame_bytes = 64u << 20;      // image bytes held, > ave::base::core::max_frame_bytes
};

struct QueueCounters {
  std::uint64_t pushed = 0;
  std::uint64_t popped = 0;
  std::uint64_t producer_waits = 0;   // pushes that found the queue full and waited
  std::int64_t producer_wait_ns = 0;  // total time producers waited (steady clock)
  std::uint64_t refused_closed = 0;   // pushes after close()
  std::size_t depth = 0;              // messages queued now
  std::size_t max_depth = 0;
  std::size_t frame_bytes = 0;        // image bytes queued now
};

class InputHub;

class InputQueue {
public:
  // Throws std::invalid_argument for limits out of range.
  // `hub` (may be null) is notified of every push; it is held weakly, since the hub owns its queues.
  InputQueue(std::string name, QueueLimits limits, std::weak_ptr<InputHub> hub);

  // Any thread. Blocks while full; returns false (message not taken) once closed.
  bool push(base::core::DeviceMessage&& message);
  // Pipeline thread.
  std::optional<base::core::DeviceMessage> try_pop();
  std::optional<std::int64_t> head_host_ns() const;
  // Wakes blocked producers; later pushes are refused. Queued messages can still be popped.
  void close();
  bool closed() const;
  bool empty() const;

  const std::string& name() const { return name_; }
  QueueCounters counters() const;

private:
  std::string name_;
  QueueLimits limits_;
  std::weak_ptr<InputHub> hub_;
  mutable std::mutex mutex_;
  std::condition_variable space_;
  std::deque<base::core::DeviceMessage> queue_;
  QueueCounters counters_;
  bool closed_ = false;
};

// Where the pipeline thread sleeps until any queue has something.
class InputHub {
public:
  // `self` is this hub's own shared_ptr (the queue notifies it through a weak reference).
  std::shared_ptr<InputQueue> add_queue(std::string name, QueueLimits limits, const std::shared_ptr<InputHub>& self);
  // Pops up to max_messages, always taking the queued message with the lowest host arrival time
  // next (ties: the queue added first), waiting up to `timeout` for the first one.
  std::vector<base::core::DeviceMessage> pop_batch(std::size_t max_messages, std::chrono::milliseconds timeout);
  // Takes `queue` out of the merge (its device's slot is given back); pushes to it are refused.
  void remove_queue(const std::shared_ptr<InputQueue>& queue);
  void notify();
  // Closes every queue (producers unblock) and wakes the pipeline thread.
  void close_all();
  std::vector<std::shared_ptr<InputQueue>> queues() const;

private:
  mutable std::mutex mutex_;
  std::condition_variable arrived_;
  std::uint64_t generation_ = 0;
  std::vector<std::shared_ptr<InputQueue>> queues_;
};

} // namespace ave::ingest::pipeline
