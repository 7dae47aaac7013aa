#pragma once
// aved's side of the systemd service protocol (sd_notify(3)): READY=1 once the daemon serves,
// STATUS= lines for `systemctl status`, STOPPING=1 on shutdown, and watchdog keep-alives
// (WATCHDOG=1) at half the interval systemd asks for (WatchdogSec= -> $WATCHDOG_USEC).
//
// Outside systemd ($NOTIFY_SOCKET unset) every call is a no-op that returns false; the
// constructor says so once at debug level. Failures to send are logged as warnings and return
// false: a lost notification must never stop the daemon (systemd then reports the missing
// READY or watchdog ping itself).
//
// Thread safety: all members may be called from any thread (sd_notify opens a socket per call;
// the last-ping time is atomic). The environment is read once, in the constructor.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace ave::ingest::service {

class ServiceNotifier {
public:
  // Reads $NOTIFY_SOCKET and, through sd_watchdog_enabled(3), $WATCHDOG_USEC/$WATCHDOG_PID
  // (the watchdog applies only when WATCHDOG_PID is unset or this process).
  ServiceNotifier();

  // True when $NOTIFY_SOCKET was set, i.e. a service manager listens.
  bool under_systemd() const { return under_systemd_; }

  // The service is up (sources open, sockets listening). Also counts as a watchdog ping.
  bool ready();
  // A one-line status for `systemctl status`; line breaks become spaces (so the text cannot
  // smuggle in other assignments such as READY=1), and it is cut at 512 bytes.
  bool status(std::string_view text);
  // The daemon begins an orderly shutdown.
  bool stopping();
  // Startup or shutdown needs `extra` more than TimeoutStartSec=/TimeoutStopSec= allow
  // (e.g. a long store migration); `extra` > 0.
  bool extend_timeout(std::chrono::microseconds extra);

  // The watchdog interval systemd enforces, or nullopt when no watchdog applies.
  std::optional<std::chrono::microseconds> watchdog_interval() const { return watchdog_; }
  // How often to ping: half the interval (sd_watchdog_enabled(3) recommends it); nullopt
  // without a watchdog.
  std::optional<std::chrono::nanoseconds> ping_period() const;

  // Sends WATCHDOG=1 now and records `now_ns` (host CLOCK_MONOTONIC, ns). False when no
  // watchdog applies or sending failed.
  bool ping(std::int64_t now_ns);
  bool ping() { return ping(monotonic_now_ns()); }
  // True when a watchdog applies and no ping (or ready()) was sent in the last ping_period()
  // before `now_ns` (or none at all).
  bool ping_due(std::int64_t now_ns) const;
  // ping(now_ns) when ping_due(now_ns); returns whether a ping was sent.
  bool ping_if_due(std::int64_t now_ns);
  bool ping_if_due() { return ping_if_due(monotonic_now_ns()); }

  // CLOCK_MONOTONIC in ns, the clock the ping times are kept in.
  static std::int64_t monotonic_now_ns();

private:
  bool send(const std::string& message, const char* what);

  bool under_systemd_ = false;
  std::optional<std::chrono::microseconds> watchdog_;
  static constexpr std::int64_t kNever = INT64_MIN;
  std::atomic<std::int64_t> last_ping_ns_{kNever};
};

} // namespace ave::ingest::service
