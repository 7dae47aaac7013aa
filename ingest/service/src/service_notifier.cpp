#include "ingest/service/service_notifier.hpp"

#include <spdlog/spdlog.h>
#include <systemd/sd-daemon.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <ctime>

namespace ave::ingest::service {

ServiceNotifier::ServiceNotifier() {
  const char* socket = std::getenv("NOTIFY_SOCKET");
  under_systemd_ = socket != nullptr && socket[0] != '\0';
  if (!under_systemd_) {
    spdlog::debug("service notifier: NOTIFY_SOCKET is not set (not started by systemd); "
                  "READY/STATUS/WATCHDOG notifications are disabled");
    return;
  }
  std::uint64_t usec = 0;
  const int r = sd_watchdog_enabled(0, &usec);
  if (r < 0) {
    spdlog::warn("service notifier: invalid WATCHDOG_USEC/WATCHDOG_PID in the environment ({}); "
                 "not pinging the watchdog", std::strerror(-r));
  } else if (r > 0 && usec > 0) {
    watchdog_ = std::chrono::microseconds(static_cast<std::int64_t>(usec));
    spdlog::info("service notifier: systemd watchdog every {} ms, pinging every {} ms", usec / 1000, usec / 2000);
  } else {
    spdlog::debug("service notifier: no systemd watchdog for this process");
  }
}

std::int64_t ServiceNotifier::monotonic_now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

bool ServiceNotifier::send(const std::string& message, const char* what) {
  if (!under_systemd_) {
    spdlog::debug("service notifier: not under systemd, {} not sent", what);
    return false;
  }
  const int r = sd_notify(0, message.c_str());
  if (r < 0) {
    spdlog::warn("service notifier: sending {} to systemd failed: {}", what, std::strerror(-r));
    return false;
  }
  return r > 0;
}

bool ServiceNotifier::ready() {
  // READY=1 starts systemd's watchdog timer, so it doubles as the first ping.
  std::string message = "READY=1";
  if (watchdog_) message += "\nWATCHDOG=1";
  const bool ok = send(message, "READY=1");
  if (ok && watchdog_) last_ping_ns_.store(monotonic_now_ns());
  return ok;
}

bool ServiceNotifier::status(std::string_view text) {
  std::string line(text.substr(0, 512));
  for (char& c : line)
    if (c == '\n' || c == '\r' || c == '\0') c = ' ';
  return send("STATUS=" + line, "STATUS");
}

bool ServiceNotifier::stopping() { return send("STOPPING=1", "STOPPING=1"); }

bool ServiceNotifier::extend_timeout(std::chrono::microseconds extra) {
  if (extra.count() <= 0) return false;
  return send("EXTEND_TIMEOUT_USEC=" + std::to_string(extra.count()), "EXTEND_TIMEOUT_USEC");
}

std::optional<std::chrono::nanoseconds> ServiceNotifier::ping_period() const {
  if (!watchdog_) return std::nullopt;
  return std::chrono::duration_cast<std::chrono::nanoseconds>(*watchdog_) / 2;
}

bool ServiceNotifier::ping(std::int64_t now_ns) {
  if (!watchdog_) return false;
  const bool ok = send("WATCHDOG=1", "WATCHDOG=1");
  if (ok) last_ping_ns_.store(now_ns);
  return ok;
}

bool ServiceNotifier::ping_due(std::int64_t now_ns) const {
  if (!watchdog_) return false;
  const std::int64_t last = last_ping_ns_.load();
  if (last == kNever) return true;
  return now_ns - last >= ping_period()->count();
}

bool ServiceNotifier::ping_if_due(std::int64_t now_ns) { return ping_due(now_ns) && ping(now_ns); }

} // namespace ave::ingest::service
