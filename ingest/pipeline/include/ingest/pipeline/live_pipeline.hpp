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
#include <set>
#include <string>
#include <thread>
#include <vector>

namespace ave::ingest::pipeline {

// Where a source puts what it read. Blocks while the device's queue is full (that is the flow
// control); returns false once the pipeline is stopping or the device was refused.
using DeliverFn = std::function<bool(base::core::DeviceMessage&&)>;

// What a source is given: delivery, and the device slots. A source whose devices come and go
// (phones over TCP or USB) asks admit() when one says HELLO (false: no room; tell the device) and
// calls release() when its connection ends, so the slot returns once its messages are processed.
struct DeviceSink {
  DeliverFn deliver;
  std::function<bool(const std::string& device)> admit;
  std::function<void(const std::string& device)> release;
};

// A device backend adapted to the pipeline (TCP phones, AOA phones, HID sensor hubs, V4L2,
// libcamera, gpsd). start() returns once its threads run; stop() joins them.
class DeviceSource {
public:
  virtual ~DeviceSource() = default;
  virtual std::string name() const = 0;  // "tcp 127.0.0.1:7421", "aoa", "v4l2 /dev/video0"
  virtual void start(DeviceSink sink) = 0;
  virtual void stop() = 0;
};

struct LivePipelineOptions {
  QueueLimits queue;                 // per device
  // Devices with a slot at once; messages of further devices are refused and counted. A slot is
  // given back when its device's source releases it and its queue is empty.
  std::size_t max_devices = 64;
  std::size_t max_batch = 512;       // messages per store transaction
  std::chrono::milliseconds stats_interval{1000};
};

struct LiveCounters {
  std::uint64_t refused_devices = 0;   // messages or admissions of devices beyond max_devices
  std::uint64_t released_devices = 0;  // slots given back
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
  // The same delivery and slots the sources get (for in-process producers and tests). Thread-safe.
  bool deliver(base::core::DeviceMessage&& message);
  bool admit(const std::string& device);
  void release(const std::string& device);
  LiveCounters counters() const;

private:
  void run();
  // The queue of `device`, made when there is a slot for it; null when there is none.
  // devices_mutex_ held.
  std::shared_ptr<InputQueue> queue_for(const std::string& device);
  // Gives back the slots of released devices whose queues are empty. devices_mutex_ held.
  void reclaim_slots();

  PipelineCore& core_;
  LivePipelineOptions options_;
  std::shared_ptr<InputHub> hub_ = std::make_shared<InputHub>();
  mutable std::mutex devices_mutex_;
  std::map<std::string, std::shared_ptr<InputQueue>, std::less<>> device_queues_;
  std::set<std::string, std::less<>> released_;  // devices whose source let go of them
  std::vector<std::unique_ptr<DeviceSource>> sources_;
  std::function<void(const PipelineCounters&, const LiveCounters&)> stats_callback_;
  std::atomic<bool> running_{false};
  std::atomic<bool> draining_{false};
  std::atomic<std::uint64_t> refused_devices_{0};
  std::atomic<std::uint64_t> store_errors_{0};
  std::atomic<std::uint64_t> released_devices_{0};
  std::thread thread_;
};

} // namespace ave::ingest::pipeline
