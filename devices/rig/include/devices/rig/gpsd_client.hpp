#pragma once
// A gpsd client (libgps): watches gpsd's JSON stream and delivers one GnssFix per TPV with a 2D
// or 3D fix (gnss_convert.hpp says how fields map), plus a DeviceHello the first time a receiver
// reports after each (re)connect. The device id is the receiver's path as gpsd names it
// (/dev/ttyACM0, /dev/pts/3, ...). When gpsd goes away the client reconnects with a doubling
// backoff, a bounded number of times in a row.
#include "devices/rig/gnss_convert.hpp"
#include "devices/rig/rig_common.hpp"

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <stop_token>
#include <string>
#include <thread>

namespace ave::devices::rig {

struct GpsdClientConfig {
  std::string host = "localhost";
  std::string port = "2947";           // gpsd's default (DEFAULT_GPSD_PORT)
  std::string device;                  // only this receiver's reports ("" = every receiver gpsd has)
  // Consecutive failed connects (or connections that delivered nothing) before giving up; 0 = never.
  int max_reconnect_attempts = 10;
  std::chrono::milliseconds reconnect_initial{250};  // first wait, doubled per failure up to max
  std::chrono::milliseconds reconnect_max{8000};
  std::chrono::milliseconds poll_interval{250};      // one gps_waiting() wait; bounds stop latency
  GnssConvertOptions convert;
};

struct GpsdStats {
  GnssConvertStats convert;
  std::uint64_t connects = 0;          // successful gps_open + gps_stream
  std::uint64_t connect_failures = 0;
  std::uint64_t disconnects = 0;       // gps_read/gps_waiting failed on an open connection
  std::uint64_t reports = 0;           // JSON objects read
};

enum class GpsdStopReason { running, stopped, gave_up };

class GpsdClient {
public:
  // Throws std::invalid_argument for an empty host/port, negative attempts or non-positive waits.
  explicit GpsdClient(GpsdClientConfig config);
  ~GpsdClient();
  GpsdClient(const GpsdClient&) = delete;
  GpsdClient& operator=(const GpsdClient&) = delete;

  // Starts the client thread (connects there; failures are retried, not thrown).
  // Throws std::logic_error when already started.
  void start(MessageSink sink);
  void stop();  // idempotent; also the destructor

  // The loop on the caller's thread, until `stop` or the reconnect budget is spent.
  GpsdStopReason run(std::stop_token stop, const MessageSink& sink);

  GpsdStats stats() const;
  GpsdStopReason stop_reason() const { return reason_.load(); }
  // True while connected to gpsd (for tests and status displays).
  bool connected() const { return connected_.load(); }

private:
  GpsdClientConfig config_;
  mutable std::mutex stats_mutex_;
  GpsdStats stats_;
  std::atomic<GpsdStopReason> reason_{GpsdStopReason::running};
  std::atomic<bool> connected_{false};
  std::jthread thread_;
};

} // namespace ave::devices::rig
