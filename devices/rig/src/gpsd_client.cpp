#include "devices/rig/gpsd_client.hpp"

#include <gps.h>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <condition_variable>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <string_view>
#include <utility>

namespace ave::devices::rig {
namespace {

std::int64_t to_ns(const timespec_t& t) {
  return t.tv_sec <= 0 ? 0 : static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

template <std::size_t N> std::string bounded_text(const char (&s)[N]) { return std::string(s, strnlen(s, N)); }

GpsdTpv tpv_of(const gps_fix_t& f) {
  GpsdTpv t;
  t.mode = f.mode;
  t.time_utc_ns = to_ns(f.time);
  t.lat_deg = f.latitude;
  t.lon_deg = f.longitude;
  t.alt_hae_m = f.altHAE;
  t.alt_msl_m = f.altMSL;
  t.geoid_sep_m = f.geoid_sep;
  t.eph_m = f.eph;
  t.epv_m = f.epv;
  t.epx_m = f.epx;
  t.epy_m = f.epy;
  t.track_deg = f.track;
  t.speed_m_s = f.speed;
  t.climb_m_s = f.climb;
  t.eps_m_s = f.eps;
  return t;
}

// Waits `d` or until stop is requested; false when stopped.
bool sleep_for(std::stop_token stop, std::chrono::milliseconds d) {
  std::mutex m;
  std::condition_variable_any cv;
  std::unique_lock lock(m);
  return !cv.wait_for(lock, stop, d, [] { return false; }) && !stop.stop_requested();
}

bool starts_with_class(std::string_view msg, std::string_view cls) {
  const std::string prefix = fmt::format("{{\"class\":\"{}\"", cls);
  return msg.substr(0, prefix.size()) == prefix;
}

} // namespace

GpsdClient::GpsdClient(GpsdClientConfig config) : config_(std::move(config)) {
  if (config_.host.empty() || config_.port.empty()) throw std::invalid_argument("GpsdClient: empty host or port");
  if (config_.max_reconnect_attempts < 0) throw std::invalid_argument("GpsdClient: negative max_reconnect_attempts");
  if (config_.reconnect_initial.count() <= 0 || config_.reconnect_max < config_.reconnect_initial ||
      config_.poll_interval.count() <= 0 || config_.poll_interval.count() > 60000) {
    throw std::invalid_argument("GpsdClient: reconnect waits must be positive (initial <= max) and the poll "
                                "interval 1..60000 ms");
  }
  if (config_.device.size() >= GPS_PATH_MAX) throw std::invalid_argument("GpsdClient: device path too long");
}

GpsdClient::~GpsdClient() { stop(); }

void GpsdClient::start(MessageSink sink) {
  if (thread_.joinable()) throw std::logic_error("GpsdClient: already started");
  thread_ = std::jthread([this, s = std::move(sink)](std::stop_token st) {
    try {
      run(st, s);
    } catch (const std::exception& e) {  // a throwing sink must not terminate the daemon
      spdlog::error("gpsd {}:{}: client thread ended: {}", config_.host, config_.port, e.what());
      connected_ = false;
      reason_ = GpsdStopReason::gave_up;
    }
  });
}

void GpsdClient::stop() {
  if (thread_.joinable()) {
    thread_.request_stop();
    thread_.join();
  }
}

GpsdStats GpsdClient::stats() const {
  std::lock_guard lock(stats_mutex_);
  return stats_;
}

GpsdStopReason GpsdClient::run(std::stop_token stop, const MessageSink& sink) {
  const std::string where = fmt::format("gpsd {}:{}", config_.host, config_.port);
  reason_ = GpsdStopReason::running;
  int failures = 0;
  auto backoff = config_.reconnect_initial;
  auto give_up_or_wait = [&]() -> bool {  // true: try again
    ++failures;
    if (config_.max_reconnect_attempts > 0 && failures >= config_.max_reconnect_attempts) {
      spdlog::error("{}: {} connection attempts in a row failed; giving up", where, failures);
      reason_ = GpsdStopReason::gave_up;
      return false;
    }
    spdlog::info("{}: reconnecting in {} ms", where, backoff.count());
    if (!sleep_for(stop, backoff)) return false;
    backoff = std::min(backoff * 2, config_.reconnect_max);
    return true;
  };

  while (!stop.stop_requested()) {
    gps_data_t data{};
    if (gps_open(config_.host.c_str(), config_.port.c_str(), &data) != 0) {
      const int err = errno;
      {
        std::lock_guard lock(stats_mutex_);
        ++stats_.connect_failures;
      }
      spdlog::warn("{}: cannot connect: {}", where, gps_errstr(err));
      if (!give_up_or_wait()) break;
      continue;
    }
    unsigned int flags = WATCH_ENABLE | WATCH_JSON;
    if (!config_.device.empty()) flags |= WATCH_DEVICE;
    // libgps takes the device as void*; it only reads it.
    void* dev = config_.device.empty() ? nullptr : const_cast<char*>(config_.device.c_str());
    if (gps_stream(&data, flags, dev) != 0) {
      spdlog::warn("{}: the WATCH request failed: {}", where, gps_errstr(errno));
      gps_close(&data);
      {
        std::lock_guard lock(stats_mutex_);
        ++stats_.connect_failures;
      }
      if (!give_up_or_wait()) break;
      continue;
    }
    {
      std::lock_guard lock(stats_mutex_);
      ++stats_.connects;
    }
    connected_ = true;
    spdlog::info("{}: connected{}", where, config_.device.empty() ? "" : " watching " + config_.device);

    bool delivered = false;
    std::vector<std::string> greeted;  // receivers announced on this connection
    std::optional<GpsdGst> last_gst;
    std::array<char, 4096> msg{};
    const int wait_us = static_cast<int>(std::chrono::microseconds(config_.poll_interval).count());
    while (!stop.stop_requested()) {
      if (!gps_waiting(&data, wait_us)) continue;
      msg[0] = '\0';
      const int n = gps_read(&data, msg.data(), static_cast<int>(msg.size()));
      if (n < 0) {
        spdlog::warn("{}: connection lost", where);
        std::lock_guard lock(stats_mutex_);
        ++stats_.disconnects;
        break;
      }
      if (n == 0) continue;
      const std::int64_t host_ns = host_monotonic_ns();
      const std::string_view line(msg.data(), strnlen(msg.data(), msg.size()));
      const std::string path = bounded_text(data.dev.path);
      if (!config_.device.empty() && !path.empty() && path != config_.device) continue;
      {
        std::lock_guard lock(stats_mutex_);
        ++stats_.reports;
      }
      if (starts_with_class(line, "GST")) {
        // data.gst lives in a union that the next report overwrites: copy it now.
        last_gst = GpsdGst{to_ns(data.gst.utctime), data.gst.lat_err_deviation, data.gst.lon_err_deviation,
                           data.gst.alt_err_deviation};
        continue;
      }
      if (!starts_with_class(line, "TPV")) continue;
      std::optional<base::core::GnssFix> fix;
      {
        std::lock_guard lock(stats_mutex_);
        fix = gpsd_to_fix(tpv_of(data.fix), last_gst, host_ns, config_.convert, stats_.convert);
      }
      if (!fix) continue;
      const std::string id = bounded_device_id(path.empty() ? where : path);
      if (std::find(greeted.begin(), greeted.end(), id) == greeted.end()) {
        greeted.push_back(id);
        base::core::DeviceHello hello;
        hello.t.host_ns = host_ns;
        hello.t.device_ns = fix->t.device_ns;
        hello.kind = "gnss";
        hello.make = "gpsd";
        hello.serial = id;
        hello.platform = "rig";
        sink(base::core::DeviceMessage{id, std::move(hello)});
      }
      delivered = true;
      sink(base::core::DeviceMessage{id, std::move(*fix)});
    }
    gps_close(&data);
    connected_ = false;
    if (stop.stop_requested()) break;
    if (delivered) {  // a connection that worked resets the budget
      failures = 0;
      backoff = config_.reconnect_initial;
    }
    if (!give_up_or_wait()) break;
  }
  if (reason_ != GpsdStopReason::gave_up) reason_ = GpsdStopReason::stopped;
  return reason_;
}

} // namespace ave::devices::rig
