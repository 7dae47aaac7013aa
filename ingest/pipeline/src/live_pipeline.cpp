#include "ingest/pipeline/live_pipeline.hpp"

#include "ave/base/core/error.hpp"

#include <spdlog/spdlog.h>

namespace ave::ingest::pipeline {

LivePipeline::LivePipeline(PipelineCore& core, LivePipelineOptions options) : core_(core), options_(options) {}

LivePipeline::~LivePipeline() {
  try {
    stop();
  } catch (const std::exception& e) {
    spdlog::error("pipeline: stopping failed: {}", e.what());
  }
}

void LivePipeline::add_source(std::unique_ptr<DeviceSource> source) {
  if (running_) throw std::logic_error("pipeline: add_source after start");
  sources_.push_back(std::move(source));
}

void LivePipeline::on_stats(std::function<void(const PipelineCounters&, const LiveCounters&)> callback) {
  stats_callback_ = std::move(callback);
}

std::shared_ptr<InputQueue> LivePipeline::queue_for(const std::string& device) {
  if (const auto it = device_queues_.find(device); it != device_queues_.end()) {
    released_.erase(device);  // it is back (a reconnect) before its slot was reclaimed
    return it->second;
  }
  if (device.empty() || device.size() > base::core::max_device_id_bytes) return nullptr;
  if (device_queues_.size() >= options_.max_devices) reclaim_slots();
  if (device_queues_.size() >= options_.max_devices) {
    if (refused_devices_++ % 1000 == 0)
      spdlog::warn("pipeline: refusing device '{}' ({} devices already, limit {})", device.substr(0, 64), device_queues_.size(),
                   options_.max_devices);
    return nullptr;
  }
  auto q = hub_->add_queue(device, options_.queue, hub_);
  device_queues_.emplace(device, q);
  return q;
}

void LivePipeline::reclaim_slots() {
  for (auto it = released_.begin(); it != released_.end();) {
    const auto q = device_queues_.find(*it);
    if (q != device_queues_.end() && !q->second->empty()) {
      ++it;
      continue;
    }
    if (q != device_queues_.end()) {
      hub_->remove_queue(q->second);
      device_queues_.erase(q);
      ++released_devices_;
    }
    it = released_.erase(it);
  }
}

bool LivePipeline::deliver(base::core::DeviceMessage&& message) {
  std::shared_ptr<InputQueue> q;
  {
    std::lock_guard lock(devices_mutex_);
    if (draining_) return false;
    q = queue_for(message.device);
    if (!q) return false;
  }
  return q->push(std::move(message));  // outside the lock: it may block (backpressure)
}

bool LivePipeline::admit(const std::string& device) {
  std::lock_guard lock(devices_mutex_);
  return !draining_ && queue_for(device) != nullptr;
}

void LivePipeline::release(const std::string& device) {
  std::lock_guard lock(devices_mutex_);
  if (device_queues_.count(device)) released_.insert(device);
}

void LivePipeline::start() {
  if (running_.exchange(true)) return;
  thread_ = std::thread([this] { run(); });
  DeviceSink sink;
  sink.deliver = [this](base::core::DeviceMessage&& m) { return this->deliver(std::move(m)); };
  sink.admit = [this](const std::string& device) { return this->admit(device); };
  sink.release = [this](const std::string& device) { this->release(device); };
  for (auto& s : sources_) {
    spdlog::info("pipeline: starting source {}", s->name());
    s->start(sink);
  }
}

void LivePipeline::run() {
  auto next_stats = std::chrono::steady_clock::now() + options_.stats_interval;
  for (;;) {
    auto batch = hub_->pop_batch(options_.max_batch, std::chrono::milliseconds(50));
    if (!batch.empty()) {
      try {
        core_.process_batch(batch);
      } catch (const base::core::OutputError& e) {
        // The store refused the batch (disk full, I/O error): its rows are rolled back, the
        // recording still has the messages, and the daemon keeps running.
        ++store_errors_;
        spdlog::error("pipeline: {} messages not stored: {}", batch.size(), e.what());
      } catch (const std::exception& e) {
        // Whatever else went wrong with this batch (the core rejects bad messages one by one, so
        // this is a fault of ours): rolled back and counted, never the end of the daemon.
        ++store_errors_;
        spdlog::error("pipeline: {} messages not processed: {}", batch.size(), e.what());
      }
    } else if (draining_) {
      bool all_empty = true;
      for (const auto& q : hub_->queues()) all_empty = all_empty && q->empty();
      if (all_empty) break;
    }
    if (std::chrono::steady_clock::now() >= next_stats) {
      {
        std::lock_guard lock(devices_mutex_);
        reclaim_slots();
      }
      if (stats_callback_) stats_callback_(core_.counters(), counters());
      next_stats += options_.stats_interval;
    }
  }
}

void LivePipeline::stop() {
  if (!running_.exchange(false)) return;
  for (auto& s : sources_) {
    spdlog::info("pipeline: stopping source {}", s->name());
    s->stop();
  }
  {
    std::lock_guard lock(devices_mutex_);
    draining_ = true;
  }
  hub_->close_all();
  if (thread_.joinable()) thread_.join();
  core_.finish();
  if (stats_callback_) stats_callback_(core_.counters(), counters());
}

LiveCounters LivePipeline::counters() const {
  LiveCounters c;
  c.refused_devices = refused_devices_;
  c.store_errors = store_errors_;
  c.released_devices = released_devices_;
  std::lock_guard lock(devices_mutex_);
  for (const auto& [id, q] : device_queues_) c.queues[id] = q->counters();
  return c;
}

} // namespace ave::ingest::pipeline
