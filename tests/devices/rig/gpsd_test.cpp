// GpsdClient against a real gpsd fed NMEA through a pseudo-terminal, and the bounded reconnect.
#include "devices/rig/gpsd_client.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <fmt/format.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <mutex>
#include <thread>

extern char** environ;

namespace ave::devices {
namespace {

using namespace std::chrono_literals;

std::optional<std::string> find_gpsd() {
  for (const char* p : {"/usr/sbin/gpsd", "/sbin/gpsd", "/usr/local/sbin/gpsd"}) {
    if (access(p, X_OK) == 0) return std::string(p);
  }
  if (test::program_available("gpsd")) return std::string("gpsd");
  return std::nullopt;
}

int free_tcp_port() {
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  getsockname(s, reinterpret_cast<sockaddr*>(&a), &len);
  close(s);
  return ntohs(a.sin_port);
}

std::string nmea(const std::string& body) {
  unsigned sum = 0;
  for (const char c : body) sum ^= static_cast<unsigned char>(c);
  return fmt::format("${}*{:02X}\r\n", body, sum);
}

// A pseudo-terminal standing in for a serial receiver.
class Pty {
public:
  Pty() {
    master_ = posix_openpt(O_RDWR | O_NOCTTY);
    if (master_ < 0 || grantpt(master_) != 0 || unlockpt(master_) != 0) throw std::runtime_error("no pty");
    slave_path_ = ptsname(master_);
    slave_ = open(slave_path_.c_str(), O_RDWR | O_NOCTTY);
    termios t{};
    tcgetattr(slave_, &t);
    cfmakeraw(&t);
    tcsetattr(slave_, TCSANOW, &t);
  }
  ~Pty() {
    close(slave_);
    close(master_);
  }
  const std::string& path() const { return slave_path_; }
  void write_text(const std::string& s) const {
    if (::write(master_, s.data(), s.size()) < 0) throw std::runtime_error("pty write failed");
  }

private:
  int master_ = -1, slave_ = -1;
  std::string slave_path_;
};

class Gpsd {
public:
  Gpsd(const std::string& exe, int port, const std::filesystem::path& dir, const std::string& device) {
    const std::string port_s = std::to_string(port);
    const std::string sock = (dir / "gpsd.sock").string();
    const std::string log = (dir / "gpsd.log").string();
    std::vector<std::string> args{exe, "-N", "-n", "-b", "-S", port_s, "-F", sock, device};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_addopen(&fa, 2, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    const int err = posix_spawnp(&pid_, argv[0], &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    if (err != 0) throw std::runtime_error("cannot start gpsd");
  }
  ~Gpsd() { kill(); }
  void kill() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      int status = 0;
      waitpid(pid_, &status, 0);
      pid_ = -1;
    }
  }

private:
  pid_t pid_ = -1;
};

struct Fixes {
  std::mutex m;
  std::vector<base::core::DeviceMessage> all;
  rig::MessageSink sink() {
    return [this](base::core::DeviceMessage&& msg) {
      std::lock_guard lock(m);
      all.push_back(std::move(msg));
    };
  }
  std::size_t count_fixes() {
    std::lock_guard lock(m);
    return static_cast<std::size_t>(std::count_if(all.begin(), all.end(), [](const base::core::DeviceMessage& d) {
      return std::holds_alternative<base::core::GnssFix>(d.payload);
    }));
  }
};

template <typename P> bool wait_for(P pred, std::chrono::milliseconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(20ms);
  }
  return true;
}

// One NMEA epoch a second apart in receiver time: 2024-03-23 12:03:(s), 3D fix, 10 kn due east.
std::string epoch(int s) {
  const std::string t = fmt::format("1203{:02d}.00", s);
  return nmea(fmt::format("GPRMC,{},A,4807.0380,N,01131.0000,E,010.0,090.0,230324,003.1,W", t)) +
         nmea(fmt::format("GPGGA,{},4807.0380,N,01131.0000,E,1,08,0.9,545.4,M,46.9,M,,", t)) +
         nmea("GPGSA,A,3,04,05,,09,12,,,24,,,,,2.5,1.3,2.1") +
         nmea(fmt::format("GPGST,{},1.0,2.0,1.5,30.0,1.2,1.4,2.6", t));
}

std::int64_t epoch_utc_ns(int s) {
  std::tm tm{};
  tm.tm_year = 2024 - 1900;
  tm.tm_mon = 2;
  tm.tm_mday = 23;
  tm.tm_hour = 12;
  tm.tm_min = 3;
  tm.tm_sec = s;
  return static_cast<std::int64_t>(timegm(&tm)) * 1'000'000'000;
}

TEST(Gpsd, RealGpsdFedNmeaGivesFixesAndReconnects) {
  const auto exe = find_gpsd();
  if (!exe) GTEST_SKIP() << "gpsd is not installed (Debian package gpsd)";
  test::ScratchDir dir;
  Pty pty;
  const int port = free_tcp_port();
  auto daemon = std::make_unique<Gpsd>(*exe, port, dir.path(), pty.path());

  rig::GpsdClientConfig cfg;
  cfg.host = "127.0.0.1";
  cfg.port = std::to_string(port);
  cfg.poll_interval = 50ms;
  cfg.reconnect_initial = 50ms;
  cfg.reconnect_max = 200ms;
  cfg.max_reconnect_attempts = 100;
  cfg.convert.fallback_speed_sigma_m_s = 0.5;
  rig::GpsdClient client(cfg);
  Fixes out;
  client.start(out.sink());

  std::atomic<bool> feeding{true};
  std::atomic<int> second{10};
  std::thread feeder([&] {
    while (feeding) {
      const int s = second.load();
      if (s < 59) {
        pty.write_text(epoch(s));
        second = s + 1;
      }
      std::this_thread::sleep_for(150ms);
    }
  });

  const bool got = wait_for([&] { return out.count_fixes() >= 4; }, 15s);
  if (!got) {
    feeding = false;
    feeder.join();
    FAIL() << "no fixes from gpsd within 15 s; gpsd log in " << dir.path();
  }
  {
    std::lock_guard lock(out.m);
    ASSERT_TRUE(std::holds_alternative<base::core::DeviceHello>(out.all.front().payload));
    EXPECT_EQ(std::get<base::core::DeviceHello>(out.all.front().payload).kind, "gnss");
    const base::core::GnssFix& fix = std::get<base::core::GnssFix>(out.all.back().payload);
    EXPECT_EQ(out.all.back().device, pty.path());
    EXPECT_NEAR(fix.lat_deg, 48.0 + 7.038 / 60.0, 1e-7);
    EXPECT_NEAR(fix.lon_deg, 11.0 + 31.0 / 60.0, 1e-7);
    EXPECT_NEAR(fix.h_ellipsoid_m, 545.4 + 46.9, 1e-3);  // altMSL + geoidSep from GGA
    // The GST's 1-sigma lat/lon/alt errors, not gpsd's DOP-based 95% figures.
    EXPECT_NEAR(fix.horizontal_accuracy_m, std::sqrt((1.2 * 1.2 + 1.4 * 1.4) / 2.0), 1e-3);
    EXPECT_NEAR(fix.vertical_accuracy_m, 2.6, 1e-3);
    // device_ns is the fix's UTC time, exactly one of the epochs sent.
    const std::int64_t d = fix.t.device_ns;
    EXPECT_EQ((d - epoch_utc_ns(0)) % 1'000'000'000, 0) << d;
    EXPECT_GE(d, epoch_utc_ns(10));
    EXPECT_LE(d, epoch_utc_ns(59));
    EXPECT_GT(fix.t.host_ns, 0);
    ASSERT_TRUE(fix.velocity_enu_m_s);
    EXPECT_NEAR(fix.velocity_enu_m_s->x(), 10.0 * 1852.0 / 3600.0, 1e-2);  // 10 kn, track 090
    EXPECT_NEAR(fix.velocity_enu_m_s->y(), 0.0, 1e-6);
    EXPECT_NEAR(fix.velocity_enu_m_s->z(), 0.0, 1e-6);
  }
  EXPECT_GE(client.stats().convert.gst_used, 1u);

  // gpsd goes away and comes back on the same port: the client reconnects by itself.
  daemon->kill();
  EXPECT_TRUE(wait_for([&] { return !client.connected(); }, 5s));
  const std::size_t before = out.count_fixes();
  daemon = std::make_unique<Gpsd>(*exe, port, dir.path(), pty.path());
  const bool again = wait_for([&] { return out.count_fixes() >= before + 2; }, 15s);
  feeding = false;
  feeder.join();
  EXPECT_TRUE(again) << "no fixes after gpsd restarted";
  const auto st = client.stats();
  EXPECT_GE(st.connects, 2u);
  EXPECT_GE(st.disconnects, 1u);
  client.stop();
  EXPECT_EQ(client.stop_reason(), rig::GpsdStopReason::stopped);
}

TEST(Gpsd, GivesUpAfterTheBoundedAttempts) {
  rig::GpsdClientConfig cfg;
  cfg.host = "127.0.0.1";
  cfg.port = std::to_string(free_tcp_port());  // nothing listens there
  cfg.max_reconnect_attempts = 3;
  cfg.reconnect_initial = 10ms;
  cfg.reconnect_max = 20ms;
  rig::GpsdClient client(cfg);
  Fixes out;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(client.run(std::stop_token{}, out.sink()), rig::GpsdStopReason::gave_up);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 5s);
  EXPECT_EQ(client.stats().connect_failures, 3u);
  EXPECT_EQ(out.count_fixes(), 0u);
}

TEST(Gpsd, ConfigIsChecked) {
  rig::GpsdClientConfig cfg;
  cfg.host = "";
  EXPECT_THROW(rig::GpsdClient{cfg}, std::invalid_argument);
  cfg = {};
  cfg.reconnect_initial = 0ms;
  EXPECT_THROW(rig::GpsdClient{cfg}, std::invalid_argument);
}

} // namespace
} // namespace ave::devices
