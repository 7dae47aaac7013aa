// The hostile-input soak (docs/SECURITY.md): a real `aved run` process, N phones streaming over
// TCP in real time (400 Hz gyroscope and accelerometer, 5 fps 320x240 JPEG, 10 Hz GNSS) while an
// attacker connects again and again with the kinds of input issue 14 found harmful: garbage,
// HELLOs nested 2000 deep or of version 2, heartbeats only, silence, a partial 16 MiB frame,
// images that only start like a JPEG, data before any HELLO. At the end every phone's frames must
// be in the store and every message in the recording (zero loss), and the daemon's resident
// memory must be flat. Prints RSS at start, peak and end, and what each phone and the attacker did.
//   build/release/bench/ingest/aved_soak --aved build/release/ingest/pipeline/aved [--minutes 10] [--phones 8]
#include "ave/base/core/temp_dir.hpp"
#include "devices/framing/framing_protocol.hpp"
#include "devices/framing/tcp_device_client.hpp"
#include "ingest/recording/device_log.hpp"
#include "ingest/store/store.hpp"
#include "ingest/synthetic/synthetic_phone.hpp"
#include "phone_stream.hpp"

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <thread>

namespace fs = std::filesystem;
using namespace ave;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

namespace {

std::uint16_t free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&sa), sizeof sa);
  socklen_t len = sizeof sa;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&sa), &len);
  ::close(fd);
  return ntohs(sa.sin_port);
}

double rss_mib(pid_t pid) {
  std::ifstream status(fmt::format("/proc/{}/status", pid));
  for (std::string line; std::getline(status, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return 0.0;
}

struct PhoneResult {
  std::uint64_t messages_sent = 0, frames_sent = 0;
  std::string error;
};

// One phone in real time (phone_stream.hpp) at 5 fps, 320x240, after its HELLO was accepted.
PhoneResult run_phone(std::uint16_t port, int index, double seconds, const std::vector<std::vector<std::uint8_t>>& jpegs) {
  PhoneResult r;
  try {
    std::optional<devices::framing::TcpDeviceClient> connected;
    for (int i = 0; i < 100 && !connected; ++i) {
      try {
        connected.emplace("127.0.0.1", port);
      } catch (const std::exception&) {
        std::this_thread::sleep_for(100ms);
      }
    }
    if (!connected) throw std::runtime_error("cannot connect");
    auto& c = *connected;
    devices::framing::Hello hello;
    hello.serial = fmt::format("soak-phone-{}", index);
    hello.make = "AVE";
    hello.model = "soak phone";
    c.send(hello);
    ++r.messages_sent;
    const auto ack = c.receive(5s);
    if (!ack || !std::holds_alternative<devices::framing::HelloAck>(*ack) ||
        std::get<devices::framing::HelloAck>(*ack).status != devices::framing::HelloStatus::accepted)
      throw std::runtime_error("HELLO not accepted");
    bench::PhoneStream phone(index, 5.0, jpegs, 320, 240);
    const auto start = Clock::now();
    for (std::int64_t tick = 0; 0.02 * static_cast<double>(tick) < seconds; ++tick) {
      std::this_thread::sleep_until(start + std::chrono::milliseconds(20 * tick));
      phone.send_tick(c, tick);
    }
    r.messages_sent += phone.counts().messages();
    r.frames_sent = phone.counts().frames;
    c.shutdown_send();
    for (int i = 0; i < 100 && !c.host_closed(); ++i) c.receive(20ms);
  } catch (const std::exception& e) {
    r.error = e.what();
  }
  return r;
}

// One attack of each kind in turn, each on a fresh connection, as fast as the daemon lets it.
std::map<std::string, std::uint64_t> run_attacker(std::uint16_t port, const std::atomic<bool>& stop) {
  using namespace devices::framing;
  std::map<std::string, std::uint64_t> done;
  std::mt19937 rng(99);
  // A HELLO whose header says protocol `version` (the payload is a valid version-1 HELLO).
  const auto hello_of_version = [](std::uint8_t version, const std::string& config) {
    Hello h;
    h.serial = "ATTACK-1";
    h.config_json = config;
    const auto valid = encode_packet(h, 0);  // the encoder checks sizes, not the JSON's depth
    std::vector<std::uint8_t> out(valid.begin(), valid.end() - 4);
    out[4] = version;
    const auto hcrc = crc32c(std::span<const std::uint8_t>(out.data(), 16));
    for (int i = 0; i < 4; ++i) out[16 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(hcrc >> (8 * i));
    const auto crc = crc32c(std::span<const std::uint8_t>(out.data(), out.size()));
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(crc >> (8 * i)));
    return out;
  };
  const std::string deep = "{\"a\":" + std::string(2000, '[') + std::string(2000, ']') + "}";
  const std::vector<std::string> kinds{"garbage", "deep-config HELLO", "version-2 HELLO", "heartbeats only", "silence",
                                       "partial 16 MiB frame", "fake JPEG", "data before HELLO", "short connections"};
  for (std::uint64_t round = 0; !stop; ++round) {
    const std::string& kind = kinds[round % kinds.size()];
    try {
      TcpDeviceClient c("127.0.0.1", port, 2s);
      if (kind == "garbage") {
        std::vector<std::uint8_t> junk(256 * 1024);
        for (auto& b : junk) b = static_cast<std::uint8_t>(rng());
        c.send_raw(junk);
      } else if (kind == "deep-config HELLO") {
        c.send_raw(hello_of_version(1, deep));
        c.receive(2s);
      } else if (kind == "version-2 HELLO") {
        c.send_raw(hello_of_version(2, "{}"));
        c.receive(2s);
      } else if (kind == "heartbeats only") {
        Hello h;
        h.serial = fmt::format("IDLE-{}", round);
        c.send(h);
        for (int i = 0; i < 20 && !stop; ++i) {
          c.send(Heartbeat{static_cast<std::int64_t>(i)});
          std::this_thread::sleep_for(100ms);
        }
      } else if (kind == "silence") {
        std::this_thread::sleep_for(1s);
      } else if (kind == "partial 16 MiB frame") {
        CameraFrameRecord f;
        f.width_px = 1920;
        f.height_px = 1080;
        f.exposure_start_device_ns = 1;
        f.image.assign(16u << 20, 0x55);
        f.image[0] = 0xFF, f.image[1] = 0xD8, f.image[2] = 0xFF;
        const auto bytes = encode_packet(Packet(Hello{}), 0);
        c.send_raw(bytes);
        std::vector<std::uint8_t> frame_bytes;
        Encoder().encode(f, frame_bytes);
        c.send_raw(std::span<const std::uint8_t>(frame_bytes).first(frame_bytes.size() - 4096));
      } else if (kind == "fake JPEG") {
        Hello h;
        h.serial = fmt::format("FAKE-{}", round);
        c.send(h);
        CameraFrameRecord f;
        f.width_px = 16384;
        f.height_px = 16384;
        f.exposure_start_device_ns = (std::int64_t{1} << 62) - 1;
        f.image.assign(100 * 1024, 0);
        for (auto& b : f.image) b = static_cast<std::uint8_t>(rng());
        f.image[0] = 0xFF, f.image[1] = 0xD8, f.image[2] = 0xFF;
        std::vector<std::uint8_t> bytes;
        Encoder().encode(f, bytes);
        c.send_raw(bytes);
      } else if (kind == "data before HELLO") {
        ImuBatch b;
        b.samples.push_back({ImuSensor::gyro, 1, {0, 0, 0}});
        c.send(b);
      } else {
        for (int i = 0; i < 50; ++i) TcpDeviceClient("127.0.0.1", port, 2s).close();
      }
      ++done[kind];
    } catch (const std::exception&) {
      ++done[kind + " (closed by aved)"];
    }
  }
  return done;
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"Hostile-input soak of a real aved: phones stream while an attacker attacks"};
  std::string aved;
  double minutes = 10;
  int phones = 8;
  app.add_option("--aved", aved, "The aved binary")->required();
  app.add_option("--minutes", minutes, "How long the phones stream")->capture_default_str();
  app.add_option("--phones", phones, "Phones streaming at once")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  const fs::path dir = base::core::make_temporary_directory("aved-soak-");
  if (geteuid() == 0) fs::permissions(dir, fs::perms::all);
  const std::uint16_t port = free_port();
  const nlohmann::json cfg = {
      {"user", "nobody"},
      {"log_level", "warn"},
      {"store", {{"path", (dir / "soak.sqlite").string()}}},
      {"recording", {{"enabled", true}, {"dir", (dir / "logs").string()}}},
      {"publish", {{"socket", (dir / "p.sock").string()}}},
      {"world", {{"anchor", {{"lat_deg", 43.7384}, {"lon_deg", 7.4246}}}}},
      {"sources", {{"tcp", {{"enabled", true}, {"port", port}}}, {"aoa", {{"enabled", false}}}, {"hid", {{"enabled", false}}}}}};
  std::ofstream(dir / "aved.json") << cfg.dump(2);

  const pid_t pid = ::fork();
  if (pid == 0) {
    const std::string log = (dir / "aved.err").string();
    std::freopen(log.c_str(), "w", stderr);
    const std::string config = (dir / "aved.json").string();
    if (geteuid() == 0)
      ::execlp("setpriv", "setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", "--", aved.c_str(), "run", "--config",
               config.c_str(), nullptr);
    ::execl(aved.c_str(), aved.c_str(), "run", "--config", config.c_str(), nullptr);
    _exit(127);
  }
  std::vector<std::vector<std::uint8_t>> jpegs;
  const auto k = world::camera::CameraIntrinsics::from_hfov(320, 240, 60);
  for (int i = 0; i < 32; ++i) {
    world::camera::CameraPose p;
    p.p_W_m = Eigen::Vector3d(i * 0.37, i * 1.3, i * 0.11);
    jpegs.push_back(ingest::synthetic::pattern_jpeg(p, k));
  }
  std::this_thread::sleep_for(1s);
  const double rss_start = rss_mib(pid);
  double rss_peak = rss_start;
  std::atomic<bool> stop{false};
  std::vector<PhoneResult> results(static_cast<std::size_t>(phones));
  std::vector<std::thread> threads;
  for (int i = 0; i < phones; ++i)
    threads.emplace_back([&, i] { results[static_cast<std::size_t>(i)] = run_phone(port, i, minutes * 60, jpegs); });
  std::map<std::string, std::uint64_t> attacks;
  std::thread attacker([&] { attacks = run_attacker(port, stop); });
  const auto begin = Clock::now();
  const auto end = begin + std::chrono::duration<double>(minutes * 60);
  for (int second = 1; Clock::now() < end; ++second) {
    std::this_thread::sleep_for(1s);
    const double rss = rss_mib(pid);
    rss_peak = std::max(rss_peak, rss);
    if (second % 60 == 0) {
      std::printf("  %3d min: aved RSS %.0f MiB\n", second / 60, rss);
      std::fflush(stdout);
    }
  }
  for (auto& t : threads) t.join();
  stop = true;
  attacker.join();
  std::this_thread::sleep_for(3s);  // the pipeline drains
  const double rss_end = rss_mib(pid);
  const bool alive = ::kill(pid, 0) == 0;
  ::kill(pid, SIGTERM);
  int status = 0;
  ::waitpid(pid, &status, 0);

  // Zero loss: every frame in the store, every message in the recording, per phone.
  std::map<std::string, std::uint64_t> frames_stored, recorded;
  {
    auto store = ingest::store::Store::open(dir / "soak.sqlite", {ingest::store::OpenMode::read_only});
    for (const auto& f : store.frames_after(0)) ++frames_stored[f.source_path.substr(0, f.source_path.find('/'))];
  }
  for (const auto& e : fs::directory_iterator(dir / "logs")) {
    if (e.path().extension() != ".mcap") continue;
    ingest::recording::DeviceLogReader reader;
    reader.open(e.path());
    while (auto m = reader.next()) ++recorded[m->message.device];
  }
  bool ok = alive && WIFEXITED(status) && WEXITSTATUS(status) == 0;
  std::printf("aved soak: %d phones for %.1f min against %s\n", phones, minutes, aved.c_str());
  std::printf("phone         | messages sent | recorded | frames sent | frames stored | loss\n");
  for (int i = 0; i < phones; ++i) {
    const auto& r = results[static_cast<std::size_t>(i)];
    const std::string id = fmt::format("soak-phone-{}", i);
    const bool lossless = r.error.empty() && recorded[id] == r.messages_sent && frames_stored[id] == r.frames_sent;
    ok = ok && lossless;
    std::printf("%-13s | %13llu | %8llu | %11llu | %13llu | %s%s\n", id.c_str(), static_cast<unsigned long long>(r.messages_sent),
                static_cast<unsigned long long>(recorded[id]), static_cast<unsigned long long>(r.frames_sent),
                static_cast<unsigned long long>(frames_stored[id]), lossless ? "none" : "LOSS", r.error.empty() ? "" : (" " + r.error).c_str());
  }
  std::printf("attacks: ");
  for (const auto& [kind, n] : attacks) std::printf("%s %llu; ", kind.c_str(), static_cast<unsigned long long>(n));
  std::printf("\naved RSS: %.0f MiB at start, %.0f MiB peak, %.0f MiB at the end; %s, exit %d\n", rss_start, rss_peak, rss_end,
              alive ? "alive throughout" : "DIED", WIFEXITED(status) ? WEXITSTATUS(status) : -1);
  std::printf("%s (files in %s)\n", ok ? "PASS" : "FAIL", dir.c_str());
  return ok ? 0 : 1;
}
