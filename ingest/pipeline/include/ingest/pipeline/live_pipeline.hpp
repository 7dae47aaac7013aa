#pragma once
// The live daemon's threads: every device source runs on threads of its own and delivers into a
// bounded queue per device (input_queue.hpp: backpressure, nothing dropped); one pipeline thread
// merges the queues by arrival time and runs PipelineCore. The core is exactly what a replay
// runs; only the threads around it are live-only.
#include "ingest/pipeline/input_queue.hpp"
#include "ingest/pipeline/pipeline_core.hpp"

#include <atomic>
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace ave::ingest::pipeline {

// Where a source puts what it read. Blocks while the device's queue is full (that is the flow
// control); returns false once the pipeline is stopping or the device was refused.
using DeliverFn = std::function<bool(base::core::DeviceMessage&&)>;

// A device backend adapted to the pipeline (TCP phones, AOA phones, HID sensor hubs, V4L2,
// libcamera, gpsd). start() returns once its threads run; stop() joins them.
class DeviceSource {
public:
  virtual ~DeviceSource() = default;
  virtual std::string name() const = 0;  // "tcp 127.0.0.1:7421", "aoa", "v4l2 /dev/video0"
  virtual void start(DeliverFn deliver) = 0;
  virtual void stop() = 0;
};

struct LivePipelineOptions {
  QueueLimits queue;                 // per device
  std::size_t max_devices = 64;      // messages of further devices are refused and counted
  std::size_t max_batch = 512;       // messages per store transaction
  std::chrono::milliseconds stats_interval{1000};
};

struct LiveCounters {
  std::uint64_t refused_devices = 0;   // messages of devices beyond max_devices
  std::uint64_t store_errors = 0;      // batches the store could not take (kept in the recording)
  std::map<std::string, QueueCounters> queues;
};

class LivePipeline {
public:
  LivePipeline(PipelineCore& core, LivePipelineOptions options);
  ~LivePipeline();
  LivePipeline(const LivePipeline&) = delete;
  LivePipeline& operator=(const LivePipeline&) = delete;

  void add_source(std::unique_ptr<DeviceSource> source);  // before start()
  // Called on the pipeline thread every stats_interval (sd_notify STATUS, published stats).
  void on_stats(std::function<void(const PipelineCounters&, const LiveCounters&)> callback);

  void start();
  // Stops the sources, processes everything already queued, then finishes the core.
  void stop();
  // The same delivery the sources get (for in-process producers and tests).
  bool deliver(base::core::DeviceMessage&& message);
  LiveCounters counters() const;

private:
  void run();

  PipelineCore& core_;
  LivePipelineOptions options_;
  std::shared_ptr<InputHub> hub_ = std::make_shared<InputHub>();
  mutable std::mutex devices_mutex_;
  std::map<std::string, std::shared_ptr<InputQueue>, std::less<>> device_queues_;
  std::vector<std::unique_ptr<DeviceSource>> sources_;
  std::function<void(const PipelineCounters&, const LiveCounters&)> stats_callback_;
  std::atomic<bool> running_{false};
  std::atomic<bool> draining_{false};
  std::atomic<std::uint64_t> refused_devices_{0};
  std::atomic<std::uint64_t> store_errors_{0};
  std::thread thread_;
};

} // namespace ave::ingest::pipeline
