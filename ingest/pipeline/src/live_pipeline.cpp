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

bool LivePipeline::deliver(base::core::DeviceMessage&& message) {
  std::shared_ptr<InputQueue> q;
  {
    std::lock_guard lock(devices_mutex_);
    if (draining_) return false;
    const auto it = device_queues_.find(message.device);
    if (it != device_queues_.end()) {
      q = it->second;
    } else {
      if (device_queues_.size() >= options_.max_devices || message.device.empty() || message.device.size() > base::core::max_device_id_bytes) {
        if (refused_devices_++ % 1000 == 0)
          spdlog::warn("pipeline: refusing messages of device '{}' ({} devices already, limit {})", message.device.substr(0, 64),
                       device_queues_.size(), options_.max_devices);
        return false;
      }
      q = hub_->add_queue(message.device, options_.queue, hub_);
      device_queues_.emplace(message.device, q);
    }
  }
  return q->push(std::move(message));  // outside the lock: it may block (backpressure)
}

void LivePipeline::start() {
  if (running_.exchange(true)) return;
  thread_ = std::thread([this] { run(); });
  const DeliverFn deliver = [this](base::core::DeviceMessage&& m) { return this->deliver(std::move(m)); };
  for (auto& s : sources_) {
    spdlog::info("pipeline: starting source {}", s->name());
    s->start(deliver);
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
      }
    } else if (draining_) {
      bool all_empty = true;
      for (const auto& q : hub_->queues()) all_empty = all_empty && q->empty();
      if (all_empty) break;
    }
    if (stats_callback_ && std::chrono::steady_clock::now() >= next_stats) {
      stats_callback_(core_.counters(), counters());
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
  std::lock_guard lock(devices_mutex_);
  for (const auto& [id, q] : device_queues_) c.queues[id] = q->counters();
  return c;
}

} // namespace ave::ingest::pipeline
