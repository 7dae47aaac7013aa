// aved's systemd integration: ServiceNotifier against a fake NOTIFY_SOCKET, the shipped unit
// through `systemd-analyze verify` and `security`, the sysusers/tmpfiles snippets through
// systemd-sysusers/systemd-tmpfiles --root, the udev rules through `udevadm test` on
// umockdev-emulated devices, and a real `systemd --user` manager (in a private mount namespace)
// that must see the probe become ready and restart it after a watchdog timeout.
#include "ave/base/core/temp_dir.hpp"
#include "ingest/config/config.hpp"
#include "ingest/service/service_notifier.hpp"

#include "test_support.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace {

namespace fs = std::filesystem;
using ave::ingest::service::ServiceNotifier;
using ave::test::run_process;
using ave::test::ScratchDir;

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_file(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) out.push_back(line);
  return out;
}

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size())) s.replace(p, from.size(), to);
  return s;
}

fs::path systemd_dir() { return ave::test::source_dir() / "systemd"; }
const fs::path kProbe = AVE_SERVICE_PROBE;

// Sets (or unsets) environment variables for one test and restores them after.
class EnvGuard {
public:
  void set(const std::string& name, const char* value) {
    if (saved_.find(name) == saved_.end()) {
      const char* old = std::getenv(name.c_str());
      saved_[name] = old ? std::optional<std::string>(old) : std::nullopt;
    }
    if (value) setenv(name.c_str(), value, 1);
    else unsetenv(name.c_str());
  }
  ~EnvGuard() {
    for (const auto& [name, value] : saved_) {
      if (value) setenv(name.c_str(), value->c_str(), 1);
      else unsetenv(name.c_str());
    }
  }

private:
  std::map<std::string, std::optional<std::string>> saved_;
};

// The listening end of $NOTIFY_SOCKET, as systemd has it: a unix datagram socket.
class FakeNotifySocket {
public:
  explicit FakeNotifySocket(const std::string& address) {
    fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0) throw std::runtime_error("socket failed");
    sockaddr_un sa{};
    sa.sun_family = AF_UNIX;
    if (address.size() >= sizeof(sa.sun_path)) throw std::runtime_error("socket path too long: " + address);
    std::memcpy(sa.sun_path, address.data(), address.size());
    socklen_t len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + address.size());
    if (address[0] == '@') sa.sun_path[0] = '\0';  // abstract namespace
    if (bind(fd_, reinterpret_cast<const sockaddr*>(&sa), len) != 0)
      throw std::runtime_error("bind " + address + ": " + std::strerror(errno));
    env_.set("NOTIFY_SOCKET", address.c_str());
  }
  ~FakeNotifySocket() { close(fd_); }
  FakeNotifySocket(const FakeNotifySocket&) = delete;
  FakeNotifySocket& operator=(const FakeNotifySocket&) = delete;

  EnvGuard& env() { return env_; }

  // The next datagram, or nullopt when none arrives within `timeout_ms`.
  std::optional<std::string> receive(int timeout_ms = 2000) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, timeout_ms) != 1) return std::nullopt;
    char buf[4096];
    const ssize_t n = recv(fd_, buf, sizeof(buf), 0);
    if (n < 0) return std::nullopt;
    return std::string(buf, static_cast<std::size_t>(n));
  }

private:
  int fd_ = -1;
  EnvGuard env_;
};

// ---------------------------------------------------------------------------------------------
// ServiceNotifier

TEST(ServiceNotifier, OutsideSystemdEverythingIsANoOp) {
  EnvGuard env;
  env.set("NOTIFY_SOCKET", nullptr);
  env.set("WATCHDOG_USEC", "2000000");
  ServiceNotifier n;
  EXPECT_FALSE(n.under_systemd());
  EXPECT_FALSE(n.watchdog_interval());
  EXPECT_FALSE(n.ping_period());
  EXPECT_FALSE(n.ready());
  EXPECT_FALSE(n.status("x"));
  EXPECT_FALSE(n.stopping());
  EXPECT_FALSE(n.ping());
  EXPECT_FALSE(n.ping_due(0));
  EXPECT_FALSE(n.ping_if_due());
}

TEST(ServiceNotifier, SendsReadyStatusStoppingDatagrams) {
  ScratchDir dir;
  FakeNotifySocket sock((dir / "notify").string());
  sock.env().set("WATCHDOG_USEC", nullptr);
  ServiceNotifier n;
  EXPECT_TRUE(n.under_systemd());
  EXPECT_FALSE(n.watchdog_interval());
  EXPECT_TRUE(n.ready());
  EXPECT_EQ(sock.receive(), "READY=1");
  EXPECT_TRUE(n.status("3 devices, 1 subscriber"));
  EXPECT_EQ(sock.receive(), "STATUS=3 devices, 1 subscriber");
  // A line break must not let status text add assignments of its own.
  EXPECT_TRUE(n.status("evil\nREADY=1\r\nWATCHDOG=trigger"));
  EXPECT_EQ(sock.receive(), "STATUS=evil READY=1  WATCHDOG=trigger");
  EXPECT_TRUE(n.status(std::string(2000, 'x')));
  EXPECT_EQ(sock.receive(), "STATUS=" + std::string(512, 'x'));
  EXPECT_TRUE(n.extend_timeout(std::chrono::seconds(5)));
  EXPECT_EQ(sock.receive(), "EXTEND_TIMEOUT_USEC=5000000");
  EXPECT_FALSE(n.extend_timeout(std::chrono::microseconds(0)));
  EXPECT_TRUE(n.stopping());
  EXPECT_EQ(sock.receive(), "STOPPING=1");
  // No watchdog: no pings, none due.
  EXPECT_FALSE(n.ping());
  EXPECT_FALSE(n.ping_due(1'000'000'000'000));
  EXPECT_EQ(sock.receive(100), std::nullopt);
}

TEST(ServiceNotifier, WatchdogPingsAtHalfTheInterval) {
  ScratchDir dir;
  FakeNotifySocket sock((dir / "notify").string());
  sock.env().set("WATCHDOG_USEC", "2000000");
  sock.env().set("WATCHDOG_PID", std::to_string(getpid()).c_str());
  ServiceNotifier n;
  ASSERT_TRUE(n.watchdog_interval());
  EXPECT_EQ(*n.watchdog_interval(), std::chrono::seconds(2));
  EXPECT_EQ(*n.ping_period(), std::chrono::seconds(1));
  EXPECT_TRUE(n.ping_due(0)) << "never pinged";

  const std::int64_t t0 = 5'000'000'000;
  EXPECT_TRUE(n.ping(t0));
  EXPECT_EQ(sock.receive(), "WATCHDOG=1");
  EXPECT_FALSE(n.ping_due(t0 + 999'999'999));
  EXPECT_TRUE(n.ping_due(t0 + 1'000'000'000));
  EXPECT_FALSE(n.ping_if_due(t0 + 500'000'000));
  EXPECT_EQ(sock.receive(100), std::nullopt) << "a ping that was not due was sent";
  EXPECT_TRUE(n.ping_if_due(t0 + 1'200'000'000));
  EXPECT_EQ(sock.receive(), "WATCHDOG=1");
  EXPECT_FALSE(n.ping_due(t0 + 2'100'000'000));

  // READY=1 carries the first ping with it.
  EXPECT_TRUE(n.ready());
  EXPECT_EQ(sock.receive(), "READY=1\nWATCHDOG=1");
  EXPECT_FALSE(n.ping_due(ServiceNotifier::monotonic_now_ns()));
}

TEST(ServiceNotifier, WatchdogForAnotherProcessOrGarbageIsIgnored) {
  ScratchDir dir;
  FakeNotifySocket sock("@ave-test-notify-" + std::to_string(getpid()));
  sock.env().set("WATCHDOG_USEC", "2000000");
  sock.env().set("WATCHDOG_PID", "1");
  {
    ServiceNotifier n;
    EXPECT_TRUE(n.under_systemd());
    EXPECT_FALSE(n.watchdog_interval()) << "WATCHDOG_PID names another process";
    EXPECT_TRUE(n.ready());
    EXPECT_EQ(sock.receive(), "READY=1") << "abstract socket address";
  }
  sock.env().set("WATCHDOG_PID", nullptr);
  sock.env().set("WATCHDOG_USEC", "soon");
  ServiceNotifier n;
  EXPECT_FALSE(n.watchdog_interval());
  EXPECT_FALSE(n.ping());
}

// ---------------------------------------------------------------------------------------------
// The unit, sysusers.d and tmpfiles.d snippets

// Lines of `systemd-analyze verify` output that are not empty: every one is a warning or error.
std::vector<std::string> complaints(const ave::test::ProcessResult& r) {
  std::vector<std::string> out;
  for (const auto& l : lines_of(r.out + r.err))
    if (!l.empty()) out.push_back(l);
  return out;
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& l : v) s += "  " + l + "\n";
  return s;
}

TEST(SystemdUnit, VerifiesWithoutWarningsAgainstTheProbe) {
  if (!ave::test::program_available("systemd-analyze")) GTEST_SKIP() << "systemd-analyze is not installed (package systemd)";
  ScratchDir dir;
  const std::string unit = read_file(systemd_dir() / "aved.service");
  ASSERT_NE(unit.find("ExecStart=/usr/bin/aved run --config /etc/aved/aved.json"), std::string::npos);
  write_file(dir / "aved.service", replace_all(unit, "ExecStart=/usr/bin/aved ", "ExecStart=" + kProbe.string() + " "));
  const auto r = run_process({"systemd-analyze", "verify", "--man=no", (dir / "aved.service").string()});
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_TRUE(complaints(r).empty()) << "systemd-analyze verify complained:\n" << joined(complaints(r));

  // The check can fail: a misspelt option and a missing executable are reported.
  write_file(dir / "bad.service", replace_all(replace_all(unit, "ProtectHome=", "ProtectHomes="), "ExecStart=/usr/bin/aved ",
                                              "ExecStart=" + (dir / "missing").string() + " "));
  const auto bad = run_process({"systemd-analyze", "verify", "--man=no", (dir / "bad.service").string()});
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE((bad.out + bad.err).find("Unknown key 'ProtectHomes'"), std::string::npos) << bad.out << bad.err;
  EXPECT_NE((bad.out + bad.err).find("is not executable"), std::string::npos) << bad.out << bad.err;
}

TEST(SystemdUnit, ShippedUnitVerifiesUnchangedInAScratchRoot) {
  if (!ave::test::program_available("systemd-analyze")) GTEST_SKIP() << "systemd-analyze is not installed (package systemd)";
  const fs::path system_units = "/usr/lib/systemd/system";
  if (!fs::exists(system_units / "sysinit.target")) GTEST_SKIP() << system_units << "/sysinit.target is absent";
  // --root: the unit is read byte for byte as shipped, /usr/bin/aved is the probe, and the
  // distribution's units it depends on are copies of the host's.
  ScratchDir root;
  fs::create_directories(root / "usr/bin");
  fs::create_directories(root / "usr/lib/systemd");
  fs::create_directories(root / "etc/systemd/system");
  fs::copy(system_units, root / "usr/lib/systemd/system", fs::copy_options::recursive | fs::copy_options::copy_symlinks);
  fs::copy_file(systemd_dir() / "aved.service", root / "usr/lib/systemd/system/aved.service",
                fs::copy_options::overwrite_existing);
  const auto r0 = run_process({"systemd-analyze", "verify", "--man=no", "--root=" + root.path().string(), "aved.service"});
  EXPECT_NE(r0.exit_code, 0) << "verify did not notice /usr/bin/aved is missing";
  EXPECT_NE((r0.out + r0.err).find("/usr/bin/aved is not executable"), std::string::npos) << r0.out << r0.err;

  fs::copy_file(kProbe, root / "usr/bin/aved");
  const auto r = run_process({"systemd-analyze", "verify", "--man=no", "--root=" + root.path().string(), "aved.service"});
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_TRUE(complaints(r).empty()) << "systemd-analyze verify complained:\n" << joined(complaints(r));
}

TEST(SystemdUnit, HardeningAndServiceContract) {
  const std::string unit = read_file(systemd_dir() / "aved.service");
  // What the daemon and the tests rely on; each line is an option the unit must keep.
  for (const char* line :
       {"Type=notify", "NotifyAccess=main", "WatchdogSec=10s", "Restart=on-failure", "User=aved", "Group=aved",
        "StateDirectory=aved", "LogsDirectory=aved", "RuntimeDirectory=aved", "NoNewPrivileges=yes",
        "CapabilityBoundingSet=\n", "ProtectSystem=strict", "ProtectHome=yes", "PrivateTmp=yes",
        "ProtectKernelTunables=yes", "ProtectKernelModules=yes", "ProtectKernelLogs=yes", "ProtectControlGroups=yes",
        "DevicePolicy=closed", "DeviceAllow=char-hidraw rw", "DeviceAllow=char-usb_device rw",
        "DeviceAllow=char-video4linux rw", "RestrictAddressFamilies=AF_UNIX AF_INET AF_INET6 AF_NETLINK",
        "SystemCallFilter=@system-service"})
    EXPECT_NE(unit.find(line), std::string::npos) << "aved.service lacks " << line;
  // The socket path the config defaults to lives in RuntimeDirectory=aved.
  EXPECT_EQ(ave::ingest::config::DaemonConfig{}.publish.socket.parent_path(), "/run/aved");
  EXPECT_EQ(ave::ingest::config::DaemonConfig{}.store.path.parent_path(), "/var/lib/aved");
  EXPECT_EQ(ave::ingest::config::DaemonConfig{}.recording.dir.parent_path(), "/var/log/aved");

  if (!ave::test::program_available("systemd-analyze")) GTEST_SKIP() << "systemd-analyze is not installed";
  ScratchDir dir;
  write_file(dir / "aved.service", replace_all(unit, "ExecStart=/usr/bin/aved ", "ExecStart=" + kProbe.string() + " "));
  const auto r = run_process({"systemd-analyze", "security", "--offline=yes", "--no-pager", (dir / "aved.service").string()});
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const auto at = r.out.find("Overall exposure level for aved.service: ");
  ASSERT_NE(at, std::string::npos) << r.out;
  const double exposure = std::strtod(r.out.c_str() + at + std::strlen("Overall exposure level for aved.service: "), nullptr);
  std::printf("systemd-analyze security: exposure %.1f (0 = locked down, 10 = unprotected)\n", exposure);
  EXPECT_LE(exposure, 2.0) << r.out;
}

TEST(SystemdUnit, SysusersCreatesAnUnprivilegedAccountAndTmpfilesItsDirectories) {
  if (!ave::test::program_available("systemd-sysusers") || !ave::test::program_available("systemd-tmpfiles"))
    GTEST_SKIP() << "systemd-sysusers/systemd-tmpfiles are not installed (package systemd)";
  ScratchDir root;
  fs::create_directories(root / "etc");
  fs::create_directories(root / "usr/lib/sysusers.d");
  fs::create_directories(root / "usr/lib/tmpfiles.d");
  fs::copy_file(systemd_dir() / "aved.sysusers.conf", root / "usr/lib/sysusers.d/aved.conf");
  fs::copy_file(systemd_dir() / "aved.tmpfiles.conf", root / "usr/lib/tmpfiles.d/aved.conf");
  const auto r = run_process({"systemd-sysusers", "--root=" + root.path().string()});
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  std::map<std::string, std::vector<std::string>> users;
  for (const auto& l : lines_of(read_file(root / "etc/passwd"))) {
    std::vector<std::string> f;
    std::istringstream in(l);
    for (std::string x; std::getline(in, x, ':');) f.push_back(x);
    if (!f.empty()) users[f[0]] = f;
  }
  ASSERT_TRUE(users.count("aved")) << read_file(root / "etc/passwd");
  const auto& aved = users["aved"];
  ASSERT_EQ(aved.size(), 7u);
  const long uid = std::stol(aved[2]);
  EXPECT_GT(uid, 0) << "aved must never be root";
  EXPECT_LT(uid, 1000) << "a system account";
  EXPECT_EQ(aved[5], "/var/lib/aved");
  EXPECT_EQ(aved[6], "/usr/sbin/nologin");
  const std::string group = read_file(root / "etc/group");
  EXPECT_NE(group.find("video:x:"), std::string::npos);
  for (const auto& l : lines_of(group)) {
    if (l.rfind("video:", 0) == 0 || l.rfind("dialout:", 0) == 0) {
      EXPECT_NE(l.find("aved"), std::string::npos) << l;
    }
  }

  const auto t = run_process({"systemd-tmpfiles", "--root=" + root.path().string(), "--create"});
  ASSERT_EQ(t.exit_code, 0) << t.out << t.err;
  struct stat st{};
  ASSERT_EQ(stat((root / "etc/aved").c_str(), &st), 0);
  EXPECT_EQ(st.st_uid, 0u) << "/etc/aved is root's: the daemon cannot rewrite its own configuration";
  EXPECT_EQ(static_cast<long>(st.st_gid), uid) << "group aved (gid = uid from sysusers)";
  EXPECT_EQ(st.st_mode & 07777, 0750u);
  ASSERT_EQ(stat((root / "var/log/aved/recordings").c_str(), &st), 0);
  EXPECT_EQ(static_cast<long>(st.st_uid), uid);
}

// ---------------------------------------------------------------------------------------------
// udev rules

// What `udevadm test` decided for one device: the rules lines it applied and the properties.
struct UdevResult {
  std::string output;
  std::map<std::string, std::string> properties;
  bool applied(const std::string& what) const {  // e.g. "GROUP 64999", "MODE 0660"
    for (const auto& l : lines_of(output))
      if (l.find("70-aved.rules:") != std::string::npos && l.find(what) != std::string::npos) return true;
    return false;
  }
};

// One umockdev testbed with every case: a HID sensor hub and a keyboard on an unknown-vendor
// USB device, a phone in accessory mode, a Samsung phone, a Google-vendor hub, two V4L2 nodes.
constexpr const char* kDevices = R"(P: /devices/pci0000:00/0000:00:14.0/usb1/1-1/1-1:1.0/0003:1234:5678.0001/hidraw/hidraw0
N: hidraw0
E: DEVNAME=/dev/hidraw0
E: MAJOR=243
E: MINOR=0
E: SUBSYSTEM=hidraw
A: dev=243:0

P: /devices/pci0000:00/0000:00:14.0/usb1/1-1/1-1:1.0/0003:1234:5678.0001
E: DRIVER=hid-generic
E: HID_ID=0003:00001234:00005678
E: HID_NAME=Test Sensor Hub
E: MODALIAS=hid:b0003g0104v00001234p00005678
E: SUBSYSTEM=hid
A: modalias=hid:b0003g0104v00001234p00005678

P: /devices/pci0000:00/0000:00:14.0/usb1/1-1/1-1:1.0
E: DEVTYPE=usb_interface
E: SUBSYSTEM=usb
A: bInterfaceClass=03

P: /devices/pci0000:00/0000:00:14.0/usb1/1-1
N: bus/usb/001/002
E: DEVNAME=/dev/bus/usb/001/002
E: DEVTYPE=usb_device
E: SUBSYSTEM=usb
E: MAJOR=189
E: MINOR=1
A: idVendor=1234
A: idProduct=5678
A: bDeviceClass=00
A: dev=189:1

P: /devices/pci0000:00/0000:00:14.0/usb1/1-1/1-1:1.1/0003:1234:5678.0002/hidraw/hidraw1
N: hidraw1
E: DEVNAME=/dev/hidraw1
E: MAJOR=243
E: MINOR=1
E: SUBSYSTEM=hidraw
A: dev=243:1

P: /devices/pci0000:00/0000:00:14.0/usb1/1-1/1-1:1.1/0003:1234:5678.0002
E: DRIVER=hid-generic
E: MODALIAS=hid:b0003g0001v00001234p00005678
E: SUBSYSTEM=hid
A: modalias=hid:b0003g0001v00001234p00005678

P: /devices/pci0000:00/0000:00:14.0/usb1/1-1/1-1:1.1
E: DEVTYPE=usb_interface
E: SUBSYSTEM=usb
A: bInterfaceClass=03

P: /devices/pci0000:00/0000:00:14.0/usb1/1-2
N: bus/usb/001/003
E: DEVNAME=/dev/bus/usb/001/003
E: DEVTYPE=usb_device
E: SUBSYSTEM=usb
E: MAJOR=189
E: MINOR=2
A: idVendor=18d1
A: idProduct=2d01
A: bDeviceClass=00
A: dev=189:2

P: /devices/pci0000:00/0000:00:14.0/usb1/1-3
N: bus/usb/001/004
E: DEVNAME=/dev/bus/usb/001/004
E: DEVTYPE=usb_device
E: SUBSYSTEM=usb
E: MAJOR=189
E: MINOR=3
A: idVendor=04e8
A: idProduct=6860
A: bDeviceClass=00
A: dev=189:3

P: /devices/pci0000:00/0000:00:14.0/usb1/1-4
N: bus/usb/001/005
E: DEVNAME=/dev/bus/usb/001/005
E: DEVTYPE=usb_device
E: SUBSYSTEM=usb
E: MAJOR=189
E: MINOR=4
A: idVendor=18d1
A: idProduct=5000
A: bDeviceClass=09
A: dev=189:4

P: /devices/pci0000:00/0000:00:14.0/usb1/1-5/1-5:1.0/video4linux/video0
N: video0
E: DEVNAME=/dev/video0
E: MAJOR=81
E: MINOR=0
E: SUBSYSTEM=video4linux
E: ID_V4L_CAPABILITIES=:capture:
A: dev=81:0
A: index=0

P: /devices/pci0000:00/0000:00:14.0/usb1/1-5/1-5:1.0/video4linux/video1
N: video1
E: DEVNAME=/dev/video1
E: MAJOR=81
E: MINOR=1
E: SUBSYSTEM=video4linux
A: dev=81:1
A: index=1

P: /devices/pci0000:00/0000:00:14.0/usb1/1-5/1-5:1.0
E: DEVTYPE=usb_interface
E: SUBSYSTEM=usb
A: bInterfaceClass=0e
)";

const std::vector<std::pair<std::string, std::string>> kUdevCases = {
    {"sensor_hub", "/sys/devices/pci0000:00/0000:00:14.0/usb1/1-1/1-1:1.0/0003:1234:5678.0001/hidraw/hidraw0"},
    {"keyboard", "/sys/devices/pci0000:00/0000:00:14.0/usb1/1-1/1-1:1.1/0003:1234:5678.0002/hidraw/hidraw1"},
    {"unknown_usb", "/sys/devices/pci0000:00/0000:00:14.0/usb1/1-1"},
    {"accessory", "/sys/devices/pci0000:00/0000:00:14.0/usb1/1-2"},
    {"samsung", "/sys/devices/pci0000:00/0000:00:14.0/usb1/1-3"},
    {"google_hub", "/sys/devices/pci0000:00/0000:00:14.0/usb1/1-4"},
    {"camera", "/sys/devices/pci0000:00/0000:00:14.0/usb1/1-5/1-5:1.0/video4linux/video0"},
    {"video_meta", "/sys/devices/pci0000:00/0000:00:14.0/usb1/1-5/1-5:1.0/video4linux/video1"},
};

class UdevRules : public ::testing::Test {
protected:
  // Runs `udevadm test` on every case, in a private mount namespace where: /etc/group has an
  // "aved" group (so GROUP="aved" resolves), /run is empty (rules go to /run/udev/rules.d and
  // udev's database writes stay there), /etc/udev/rules.d is empty (no local overrides), and
  // /dev/char is a tmpfs (udevadm test creates /dev/char links).
  void run_rules(const fs::path& rules) {
    for (const char* p : {"udevadm", "umockdev-run", "unshare"})
      if (!ave::test::program_available(p))
        GTEST_SKIP() << p << " is not installed (packages udev, umockdev, util-linux)";
    write_file(dir_ / "devices.umockdev", kDevices);
    fs::copy_file(rules, dir_ / "70-aved.rules");
    std::string group = read_file("/etc/group");
    gid_ = 64999;
    bool have = false;
    for (const auto& l : lines_of(group))
      if (l.rfind("aved:", 0) == 0) {
        gid_ = std::stol(l.substr(l.find(':', 5) + 1));
        have = true;
      }
    if (!have) group += "aved:x:64999:\n";
    write_file(dir_ / "group", group);
    const bool dev_char_existed = fs::exists("/dev/char");
    std::string script =
        "set -e; S=\"$1\"; shift\n"
        "mount --bind \"$S/group\" /etc/group\n"
        "mount -t tmpfs -o mode=0755 tmpfs /run\n"
        "mkdir -p /run/udev/rules.d; cp \"$S/70-aved.rules\" /run/udev/rules.d/\n"
        "if [ -d /etc/udev/rules.d ]; then mount -t tmpfs tmpfs /etc/udev/rules.d; fi\n"
        "mkdir -p /dev/char; mount -t tmpfs tmpfs /dev/char\n"
        "while [ $# -gt 1 ]; do\n"
        "  umockdev-run --device \"$S/devices.umockdev\" -- udevadm test --action=add \"$2\" >\"$S/$1.out\" 2>&1 || "
        "echo \"udevadm exit $?\" >>\"$S/$1.out\"\n"
        "  shift 2\n"
        "done\n";
    std::vector<std::string> argv = {"unshare", "-m", "--propagation", "private", "/bin/sh", "-c", script, "sh",
                                     dir_.path().string()};
    for (const auto& [name, syspath] : kUdevCases) {
      argv.push_back(name);
      argv.push_back(syspath);
    }
    const auto r = run_process(argv);
    if (!dev_char_existed) {
      std::error_code ec;
      fs::remove("/dev/char", ec);  // the empty mount point the namespace needed
    }
    if (r.exit_code != 0 && r.err.find("unshare failed") != std::string::npos)
      GTEST_SKIP() << "cannot create a mount namespace here: " << r.err;
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    for (const auto& [name, syspath] : kUdevCases) {
      UdevResult u;
      u.output = read_file(dir_ / (name + ".out"));
      const auto banner = u.output.find("specified by a RUN key.");
      if (banner != std::string::npos)
        for (const auto& l : lines_of(u.output.substr(banner)))
          if (const auto eq = l.find('='); eq != std::string::npos && eq > 0 && l.find(' ') > eq)
            u.properties[l.substr(0, eq)] = l.substr(eq + 1);
      results_[name] = u;
    }
  }

  // Lines where udev complains about our file: syntax errors, unknown keys or groups.
  std::vector<std::string> rule_complaints(const std::string& name) const {
    std::vector<std::string> out;
    for (const auto& l : lines_of(results_.at(name).output))
      if (l.find("70-aved.rules") != std::string::npos &&
          (l.find("nvalid") != std::string::npos || l.find("nknown") != std::string::npos ||
           l.find("gnoring") != std::string::npos || l.find("rror") != std::string::npos))
        out.push_back(l);
    return out;
  }

  ScratchDir dir_;
  long gid_ = 0;
  std::map<std::string, UdevResult> results_;
};

TEST_F(UdevRules, GrantAndTagExactlyTheDaemonsDevices) {
  run_rules(systemd_dir() / "70-aved.rules");
  if (HasFatalFailure() || IsSkipped()) return;
  const std::string group = "GROUP " + std::to_string(gid_);
  for (const auto& [name, syspath] : kUdevCases) {
    const UdevResult& u = results_.at(name);
    ASSERT_TRUE(u.properties.count("DEVPATH")) << name << ": udevadm test gave no device:\n" << u.output;
    EXPECT_TRUE(rule_complaints(name).empty()) << joined(rule_complaints(name));
  }
  auto expect_granted = [&](const std::string& name, const std::string& kind) {
    const UdevResult& u = results_.at(name);
    EXPECT_EQ(u.properties.count("AVE_DEVICE") ? u.properties.at("AVE_DEVICE") : "", kind) << name << "\n" << u.output;
    EXPECT_TRUE(u.applied(group)) << name << " not given to group aved\n" << u.output;
    EXPECT_TRUE(u.applied("MODE 0660")) << name << "\n" << u.output;
    EXPECT_NE(u.properties.count("TAGS") ? u.properties.at("TAGS").find(":aved:") : std::string::npos, std::string::npos)
        << name << " not tagged aved";
  };
  auto expect_untouched = [&](const std::string& name) {
    const UdevResult& u = results_.at(name);
    EXPECT_FALSE(u.properties.count("AVE_DEVICE")) << name << "\n" << u.output;
    EXPECT_FALSE(u.applied("GROUP")) << name << "\n" << u.output;
    EXPECT_EQ(u.properties.count("TAGS") ? u.properties.at("TAGS").find(":aved:") : std::string::npos, std::string::npos) << name;
  };
  expect_granted("sensor_hub", "hid-sensor-hub");
  expect_granted("accessory", "android-accessory");
  expect_granted("samsung", "android-usb");
  expect_untouched("keyboard");
  expect_untouched("unknown_usb");
  expect_untouched("google_hub");
  expect_untouched("video_meta");
  // Cameras keep their distribution group; they are only tagged.
  const UdevResult& cam = results_.at("camera");
  EXPECT_EQ(cam.properties.count("AVE_DEVICE") ? cam.properties.at("AVE_DEVICE") : "", "camera") << cam.output;
  EXPECT_NE(cam.properties.count("TAGS") ? cam.properties.at("TAGS").find(":aved:") : std::string::npos, std::string::npos)
      << cam.output;
  EXPECT_FALSE(cam.applied("GROUP")) << cam.output;
}

TEST_F(UdevRules, ABrokenRuleIsNoticed) {
  // The checks above can fail: a misspelt key is reported and the grant disappears.
  ScratchDir src;
  write_file(src / "70-aved.rules", replace_all(read_file(systemd_dir() / "70-aved.rules"), "ATTRS{modalias}", "ATTRS{modalais}"));
  std::string text = read_file(src / "70-aved.rules");
  text = replace_all(text, "GROUP=\"aved\", MODE=\"0660\", TAG+=\"aved\", ENV{AVE_DEVICE}=\"android-usb\"",
                     "GRUOP=\"aved\", MODE=\"0660\", TAG+=\"aved\", ENV{AVE_DEVICE}=\"android-usb\"");
  write_file(src / "70-aved.rules", text);
  run_rules(src / "70-aved.rules");
  if (HasFatalFailure() || IsSkipped()) return;
  EXPECT_FALSE(results_.at("sensor_hub").properties.count("AVE_DEVICE"));
  EXPECT_FALSE(rule_complaints("samsung").empty()) << results_.at("samsung").output;
}

TEST(UdevRulesText, VendorListMatchesTheConfigDefault) {
  // The daemon only tries the handshake with vendors it can open: rules and config agree.
  std::set<std::uint16_t> in_rules;
  for (const auto& l : lines_of(read_file(systemd_dir() / "70-aved.rules"))) {
    const std::string key = "ATTR{idVendor}==\"";
    const auto p = l.find(key);
    if (p == std::string::npos || l.find("GOTO=\"aved_android\"") == std::string::npos) continue;
    in_rules.insert(static_cast<std::uint16_t>(std::stoul(l.substr(p + key.size(), 4), nullptr, 16)));
  }
  const auto defaults = ave::ingest::config::AoaSource::default_vendor_ids();
  EXPECT_EQ(in_rules, std::set<std::uint16_t>(defaults.begin(), defaults.end()));
}

// ---------------------------------------------------------------------------------------------
// A real systemd user manager

// A child process with its output in a file; killed (and reaped) when the object goes.
class Background {
public:
  Background(const std::vector<std::string>& argv, const fs::path& log) {
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    std::vector<char*> cargv;
    for (const auto& a : argv) cargv.push_back(const_cast<char*>(a.c_str()));
    cargv.push_back(nullptr);
    if (posix_spawnp(&pid_, cargv[0], &actions, nullptr, cargv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&actions);
  }
  ~Background() { stop(std::chrono::seconds(10)); }
  Background(const Background&) = delete;
  Background& operator=(const Background&) = delete;

  pid_t pid() const { return pid_; }
  // How it ended, as waitpid() reported it ("" while running or never started).
  std::string how_it_ended() const {
    if (exit_status_ < 0) return "";
    if (WIFEXITED(exit_status_)) return "exited with status " + std::to_string(WEXITSTATUS(exit_status_));
    if (WIFSIGNALED(exit_status_)) return "killed by signal " + std::to_string(WTERMSIG(exit_status_));
    return "ended";
  }
  bool running() {
    if (pid_ <= 0) return false;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      exit_status_ = status;
      pid_ = -1;
      return false;
    }
    return true;
  }
  // SIGTERM, then SIGKILL after `grace`.
  void stop(std::chrono::milliseconds grace) {
    if (!running()) return;
    kill(pid_, SIGTERM);
    const auto until = std::chrono::steady_clock::now() + grace;
    while (running() && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (running()) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
      pid_ = -1;
    }
  }

private:
  pid_t pid_ = -1;
  int exit_status_ = -1;
};

// Removes the cgroups the manager was started in (after killing what is left in them).
void remove_cgroups(const fs::path& list) {
  for (const auto& top : lines_of(read_file(list))) {
    if (top.empty() || top.find("/ave-test-") == std::string::npos) continue;
    std::vector<fs::path> dirs;
    std::error_code ec;
    for (auto it = fs::recursive_directory_iterator(top, ec); !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
      if (it->is_directory(ec)) dirs.push_back(it->path());
    dirs.push_back(top);
    std::sort(dirs.begin(), dirs.end(), [](const fs::path& a, const fs::path& b) { return a.string().size() > b.string().size(); });
    for (const auto& d : dirs) {
      for (const auto& pid : lines_of(read_file(d / "cgroup.procs")))
        if (!pid.empty()) kill(static_cast<pid_t>(std::stol(pid)), SIGKILL);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    for (const auto& d : dirs) rmdir(d.c_str());
  }
}

// A fresh 0700 directory with a short path ($TMPDIR/aved-XXXXXX), removed with its contents.
class ShortDir {
public:
  ShortDir() {
    path_ = ave::base::core::make_temporary_directory("aved-");
  }
  ~ShortDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  ShortDir(const ShortDir&) = delete;
  ShortDir& operator=(const ShortDir&) = delete;
  const fs::path& path() const { return path_; }

private:
  fs::path path_;
};

struct ProbeLog {
  struct Run {
    long pid = 0;
    std::int64_t ready_ns = 0, silent_ns = 0;
    int pings = 0;
    std::string result;  // $SERVICE_RESULT of ExecStopPost
    std::int64_t stopped_ns = 0;
  };
  std::vector<Run> runs;
  static ProbeLog read(const fs::path& p) {
    ProbeLog log;
    for (const auto& l : lines_of(read_file(p))) {
      std::istringstream in(l);
      std::string what;
      in >> what;
      if (what == "ready") {
        Run r;
        in >> r.pid >> r.ready_ns;
        log.runs.push_back(r);
      } else if (what == "silent" && !log.runs.empty()) {
        long pid = 0;
        in >> pid >> log.runs.back().silent_ns >> log.runs.back().pings;
      } else if (what == "result" && !log.runs.empty()) {
        std::string code, status;
        in >> log.runs.back().result >> code >> status >> log.runs.back().stopped_ns;
      }
    }
    return log;
  }
};

TEST(SystemdUserManager, StartsTheProbeAndRestartsItAfterAWatchdogTimeout) {
  const fs::path manager = "/usr/lib/systemd/systemd";
  if (!fs::exists(manager)) GTEST_SKIP() << manager << " is absent (package systemd)";
  for (const char* p : {"systemctl", "unshare"})
    if (!ave::test::program_available(p)) GTEST_SKIP() << p << " is not installed";
  if (geteuid() != 0) GTEST_SKIP() << "needs root: the manager runs in a private mount namespace (unshare -m)";
  const auto probe_ns = run_process({"unshare", "-m", "--propagation", "private", "true"});
  if (probe_ns.exit_code != 0) GTEST_SKIP() << "cannot create a mount namespace here: " << probe_ns.err;

  ScratchDir s;
  // The manager's sockets live in XDG_RUNTIME_DIR; a unix socket path has at most 107 bytes, so
  // the runtime directory gets a short name of its own.
  ShortDir runtime_dir;
  const fs::path runtime = runtime_dir.path();
  const fs::path config = s / "config";
  fs::create_directories(config / "systemd/user");
  fs::create_directories(s / "home");
  write_file(s / "console.log", "");
  write_file(s / "cgroups", "");
  const fs::path probe_log = s / "probe.log";
  write_file(config / "systemd/user/ave-test.target", "[Unit]\nDescription=AVE test: nothing else starts\n");
  write_file(config / "systemd/user/ave-probe.service",
             "[Unit]\nDescription=AVE service probe\nStartLimitIntervalSec=0\n"
             "[Service]\nType=notify\nNotifyAccess=main\n"
             "ExecStart=" + kProbe.string() + " run --ping-for-ms 3000 --log " + probe_log.string() + "\n"
             "ExecStopPost=" + kProbe.string() + " record-result --log " + probe_log.string() + "\n"
             "WatchdogSec=2s\nRestart=on-failure\nRestartSec=1s\nTimeoutStartSec=30s\nLimitCORE=0\n");

  // In the namespace: /run/systemd/system exists (what the manager takes as "booted with
  // systemd"), /dev/console is a file (where it logs), and it runs in cgroups of its own.
  const std::string script =
      "S=\"$1\"\n"
      "if [ -d /run/systemd ]; then mount -t tmpfs -o mode=0755 tmpfs /run/systemd || exit 1; "
      "else mount -t tmpfs -o mode=0755 tmpfs /run || exit 1; fi\n"
      "mkdir -p /run/systemd/system\n"
      "if [ -e /dev/console ]; then mount --bind \"$S/console.log\" /dev/console; fi\n"
      "for h in /sys/fs/cgroup/unified /sys/fs/cgroup/systemd /sys/fs/cgroup; do\n"
      "  if [ -w \"$h/cgroup.procs\" ] && mkdir \"$h/ave-test-$$\" 2>/dev/null; then\n"
      "    echo \"$h/ave-test-$$\" >>\"$S/cgroups\"; echo $$ >\"$h/ave-test-$$/cgroup.procs\" || true\n"
      "  fi\n"
      "done\n"
      "exec /usr/lib/systemd/systemd --user --unit=ave-test.target --log-level=debug --log-target=console\n";
  EnvGuard env;
  env.set("XDG_RUNTIME_DIR", runtime.c_str());
  env.set("XDG_CONFIG_HOME", config.c_str());
  env.set("HOME", (s / "home").c_str());
  env.set("DBUS_SESSION_BUS_ADDRESS", nullptr);
  env.set("NOTIFY_SOCKET", nullptr);
  env.set("SYSTEMD_PAGER", "");
  auto systemctl = [&](std::vector<std::string> args) {
    std::vector<std::string> argv = {"systemctl", "--user", "--no-pager"};
    argv.insert(argv.end(), args.begin(), args.end());
    return run_process(argv);
  };
  auto show = [&](const std::string& property) {
    const auto r = systemctl({"show", "--value", "-p", property, "ave-probe.service"});
    std::string v = r.out;
    while (!v.empty() && (v.back() == '\n' || v.back() == '\r')) v.pop_back();
    return v;
  };
  auto log_tail = [&]() {
    const std::string c = read_file(s / "console.log") + read_file(s / "manager.out");
    return c.size() > 4000 ? c.substr(c.size() - 4000) : c;
  };

  {
    Background mgr({"unshare", "-m", "--propagation", "private", "/bin/sh", "-c", script, "sh", s.path().string()},
                   s / "manager.out");
    ASSERT_GT(mgr.pid(), 0);
    bool up = false;
    for (int i = 0; i < 300 && mgr.running() && !up; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      up = fs::exists(runtime / "systemd/private") && systemctl({"show-environment"}).exit_code == 0;
    }
    if (!up) {
      const std::string ended = mgr.running() ? "did not answer within 30 s" : mgr.how_it_ended();
      mgr.stop(std::chrono::seconds(5));
      remove_cgroups(s / "cgroups");
      GTEST_SKIP() << "the systemd user manager (" << manager << " --user in a private mount namespace) did not "
                   << "come up in this environment: " << ended << "; its log ends:\n" << log_tail();
    }

    const auto t_start = std::chrono::steady_clock::now();
    const auto start = systemctl({"start", "ave-probe.service"});  // returns once READY=1 arrived
    const double start_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    EXPECT_EQ(start.exit_code, 0) << start.out << start.err << log_tail();
    EXPECT_EQ(show("ActiveState"), "active");
    EXPECT_EQ(show("SubState"), "running");
    EXPECT_EQ(show("StatusText"), "pinging the watchdog");
    EXPECT_EQ(show("WatchdogUSec"), "2s");

    // The probe pings for 3 s, then stops; the watchdog fires 2 s after its last ping, the
    // manager kills it and, after RestartSec=1s, starts it again.
    bool restarted = false;
    for (int i = 0; i < 250 && !restarted; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      const std::string n = show("NRestarts");
      restarted = !n.empty() && std::stol(n) >= 1 && show("ActiveState") == "active";
    }
    EXPECT_TRUE(restarted) << "NRestarts=" << show("NRestarts") << " ActiveState=" << show("ActiveState") << "\n"
                           << read_file(probe_log) << log_tail();
    const std::string nrestarts = show("NRestarts");
    systemctl({"stop", "ave-probe.service"});
    mgr.stop(std::chrono::seconds(10));
    remove_cgroups(s / "cgroups");

    const ProbeLog log = ProbeLog::read(probe_log);
    ASSERT_GE(log.runs.size(), 2u) << read_file(probe_log);
    const ProbeLog::Run& first = log.runs[0];
    EXPECT_EQ(first.result, "watchdog") << read_file(probe_log);
    EXPECT_GE(first.pings, 2) << "the probe pinged through ServiceNotifier";
    EXPECT_NE(log.runs[1].pid, first.pid);
    ASSERT_GT(first.stopped_ns, 0) << read_file(probe_log);
    const double alive_s = static_cast<double>(first.stopped_ns - first.ready_ns) * 1e-9;
    const double silent_s = static_cast<double>(first.stopped_ns - first.silent_ns) * 1e-9;
    const double restart_s = static_cast<double>(log.runs[1].ready_ns - first.stopped_ns) * 1e-9;
    std::printf("systemd --user: start %.2f s, first run alive %.2f s (pinging 3 s, %d pings), killed %.2f s after "
                "its last ping window, restarted %.2f s later, NRestarts=%s\n",
                start_s, alive_s, first.pings, silent_s, restart_s, nrestarts.c_str());
    // Pings kept it alive past WatchdogSec; silence killed it within about WatchdogSec.
    EXPECT_GE(alive_s, 3.0);
    EXPECT_GE(silent_s, 0.9);
    EXPECT_LE(silent_s, 4.0);
    EXPECT_GE(restart_s, 0.9);
  }
  // Anything the manager left behind (it should have stopped its units) is killed.
  for (const auto& run : ProbeLog::read(probe_log).runs)
    if (run.pid > 0 && kill(static_cast<pid_t>(run.pid), 0) == 0) {
      const std::string cmdline = read_file("/proc/" + std::to_string(run.pid) + "/cmdline");
      if (cmdline.find("ave_service_probe") != std::string::npos) kill(static_cast<pid_t>(run.pid), SIGKILL);
    }
}

} // namespace
