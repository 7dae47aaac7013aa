#include "ingest/pipeline/input_queue.hpp"

#include <algorithm>

#include <limits>
#include <stdexcept>
#include <variant>

namespace ave::ingest::pipeline {
namespace {

std::size_t frame_bytes_of(const base::core::DeviceMessage& m) {
  if (const auto* f = std::get_if<base::core::CameraFrame>(&m.payload)) return f->data.size();
  return 0;
}

} // namespace

InputQueue::InputQueue(std::string name, QueueLimits limits, std::weak_ptr<InputHub> hub)
    : name_(std::move(name)), limits_(limits), hub_(std::move(hub)) {
  if (limits_.max_messages == 0) throw std::invalid_argument("input queue " + name_ + ": max_messages must be > 0");
  // One largest frame must always fit, or a big frame would wait forever.
  if (limits_.max_frame_bytes < base::core::max_frame_bytes)
    throw std::invalid_argument("input queue " + name_ + ": max_frame_bytes must be at least one largest frame (16 MiB)");
}

bool InputQueue::push(base::core::DeviceMessage&& message) {
  const std::size_t bytes = frame_bytes_of(message);
  {
    std::unique_lock lock(mutex_);
    const auto full = [&] {
      return queue_.size() >= limits_.max_messages || (bytes > 0 && counters_.frame_bytes + bytes > limits_.max_frame_bytes);
    };
    if (!closed_ && full()) {
      ++counters_.producer_waits;
      const auto start = std::chrono::steady_clock::now();
      space_.wait(lock, [&] { return closed_ || !full(); });
      counters_.producer_wait_ns += std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start).count();
    }
    if (closed_) {
      ++counters_.refused_closed;
      return false;
    }
    queue_.push_back(std::move(message));
    ++counters_.pushed;
    counters_.frame_bytes += bytes;
    counters_.depth = queue_.size();
    if (counters_.depth > counters_.max_depth) counters_.max_depth = counters_.depth;
  }
  if (const auto hub = hub_.lock()) hub->notify();
  return true;
}

std::optional<base::core::DeviceMessage> InputQueue::try_pop() {
  std::optional<base::core::DeviceMessage> out;
  {
    std::lock_guard lock(mutex_);
    if (queue_.empty()) return std::nullopt;
    out = std::move(queue_.front());
    queue_.pop_front();
    ++counters_.popped;
    counters_.frame_bytes -= frame_bytes_of(*out);
    counters_.depth = queue_.size();
  }
  space_.notify_all();
  return out;
}

std::optional<std::int64_t> InputQueue::head_host_ns() const {
  std::lock_guard lock(mutex_);
  if (queue_.empty()) return std::nullopt;
  return base::core::host_time_ns(queue_.front().payload);
}

void InputQueue::close() {
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  space_.notify_all();
  if (const auto hub = hub_.lock()) hub->notify();
}

bool InputQueue::closed() const {
  std::lock_guard lock(mutex_);
  return closed_;
}

bool InputQueue::empty() const {
  std::lock_guard lock(mutex_);
  return queue_.empty();
}

QueueCounters InputQueue::counters() const {
  std::lock_guard lock(mutex_);
  return counters_;
}

std::shared_ptr<InputQueue> InputHub::add_queue(std::string name, QueueLimits limits, const std::shared_ptr<InputHub>& self) {
  auto q = std::make_shared<InputQueue>(std::move(name), limits, self);
  std::lock_guard lock(mutex_);
  queues_.push_back(q);
  return q;
}

void InputHub::remove_queue(const std::shared_ptr<InputQueue>& queue) {
  queue->close();
  std::lock_guard lock(mutex_);
  queues_.erase(std::remove(queues_.begin(), queues_.end(), queue), queues_.end());
}

void InputHub::notify() {
  {
    std::lock_guard lock(mutex_);
    ++generation_;
  }
  arrived_.notify_all();
}

void InputHub::close_all() {
  for (const auto& q : queues()) q->close();
  notify();
}

std::vector<std::shared_ptr<InputQueue>> InputHub::queues() const {
  std::lock_guard lock(mutex_);
  return queues_;
}

std::vector<base::core::DeviceMessage> InputHub::pop_batch(std::size_t max_messages, std::chrono::milliseconds timeout) {
  std::vector<base::core::DeviceMessage> out;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (out.size() < max_messages) {
    std::uint64_t seen;
    std::vector<std::shared_ptr<InputQueue>> qs;
    {
      std::lock_guard lock(mutex_);
      seen = generation_;
      qs = queues_;
    }
    std::shared_ptr<InputQueue> best;
    std::int64_t best_ns = std::numeric_limits<std::int64_t>::max();
    for (const auto& q : qs) {
      const auto head = q->head_host_ns();
      if (head && (!best || *head < best_ns)) {
        best = q;
        best_ns = *head;
      }
    }
    if (best) {
      if (auto m = best->try_pop()) out.push_back(std::move(*m));
      continue;
    }
    if (!out.empty()) break;
    std::unique_lock lock(mutex_);
    if (!arrived_.wait_until(lock, deadline, [&] { return generation_ != seen; })) break;
  }
  return out;
}

} // namespace ave::ingest::pipeline
