// ave_service_probe: stands in for aved under a real systemd manager in the service tests.
//   ave_service_probe run --ping-for-ms N --log FILE
//     sends READY=1 through ave::ingest::service::ServiceNotifier, pings the watchdog whenever one is due
//     for N ms, then goes silent (and waits to be killed), appending "ready <pid> <mono_ns>",
//     "silent <pid> <mono_ns> <pings>" to FILE.
//   ave_service_probe record-result --log FILE
//     for ExecStopPost=: appends "result <$SERVICE_RESULT> <$EXIT_CODE> <$EXIT_STATUS> <mono_ns>".
#include "ingest/service/service_notifier.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>

namespace {

int usage() {
  std::fprintf(stderr, "usage: ave_service_probe run --ping-for-ms N --log FILE | record-result --log FILE\n");
  return 2;
}

void append(const std::string& file, const std::string& line) {
  std::ofstream out(file, std::ios::app);
  out << line << '\n';
}

const char* env_or(const char* name, const char* fallback) {
  const char* v = std::getenv(name);
  return v && *v ? v : fallback;
}

} // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage();
  const std::string mode = argv[1];
  std::string log;
  long ping_for_ms = 0;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string key = argv[i];
    if (key == "--log") log = argv[i + 1];
    else if (key == "--ping-for-ms") ping_for_ms = std::strtol(argv[i + 1], nullptr, 10);
    else return usage();
  }
  if (log.empty()) return usage();
  using ave::ingest::service::ServiceNotifier;

  if (mode == "record-result") {
    append(log, "result " + std::string(env_or("SERVICE_RESULT", "-")) + " " + env_or("EXIT_CODE", "-") + " " +
                    env_or("EXIT_STATUS", "-") + " " + std::to_string(ServiceNotifier::monotonic_now_ns()));
    return 0;
  }
  if (mode != "run") return usage();

  ServiceNotifier notifier;
  const long pid = static_cast<long>(getpid());
  if (!notifier.under_systemd() || !notifier.watchdog_interval()) {
    append(log, "error " + std::to_string(pid) + " no NOTIFY_SOCKET or no watchdog");
    return 1;
  }
  if (!notifier.ready()) return 1;
  const std::int64_t start = ServiceNotifier::monotonic_now_ns();
  append(log, "ready " + std::to_string(pid) + " " + std::to_string(start));
  notifier.status("pinging the watchdog");
  int pings = 0;
  while (ServiceNotifier::monotonic_now_ns() - start < ping_for_ms * 1'000'000) {
    if (notifier.ping_if_due()) ++pings;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  notifier.status("silent: the watchdog should fire");
  append(log, "silent " + std::to_string(pid) + " " + std::to_string(ServiceNotifier::monotonic_now_ns()) + " " +
                  std::to_string(pings));
  for (;;) pause();
}
