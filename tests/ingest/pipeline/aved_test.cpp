// The daemon as a program: `aved run` with phones over TCP, its recording replayed by
// `aved replay`, configuration errors, signals, kill -9.
#include "ave/base/core/temp_dir.hpp"
#include "devices/framing/framing_protocol.hpp"
#include "devices/framing/tcp_device_client.hpp"
#include "ingest/synthetic/synthetic_phone.hpp"
#include "ingest/pipeline/store_digest.hpp"
#include "ingest/publish/subscriber.hpp"
#include "ingest/store/store.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <csignal>
#include <fcntl.h>
#include <fstream>
#include <netinet/in.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

extern char** environ;

namespace ave::ingest::pipeline {
namespace {

namespace fs = std::filesystem;

fs::path aved_binary() { return test::binary_dir() / "ingest/pipeline/aved"; }

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// A child process with its output in files; killed (SIGKILL) if still running at destruction.
class Child {
public:
  Child(std::vector<std::string> argv, const fs::path& out, const fs::path& err) {
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&fa, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    std::vector<char*> args;
    for (auto& a : argv) args.push_back(a.data());
    args.push_back(nullptr);
    const int rc = posix_spawnp(&pid_, args[0], &fa, nullptr, args.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) pid_ = -1;
  }
  ~Child() {
    if (pid_ > 0 && !waited_) {
      ::kill(pid_, SIGKILL);
      wait();
    }
  }
  bool running() const { return pid_ > 0; }
  void signal(int sig) const { ::kill(pid_, sig); }
  // The exit status, or 128 + signal.
  int wait() {
    int status = 0;
    waitpid(pid_, &status, 0);
    waited_ = true;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }

private:
  pid_t pid_ = -1;
  bool waited_ = false;
};

std::uint16_t free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

// aved refuses to run as root; as root, the tests run it as nobody (in a directory nobody may write).
std::vector<std::string> as_daemon_user(std::vector<std::string> argv) {
  if (geteuid() != 0) return argv;
  std::vector<std::string> out{"setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", "--"};
  out.insert(out.end(), argv.begin(), argv.end());
  return out;
}

const ingest::synthetic::SyntheticPhoneLog& phone_log() {
  static const ingest::synthetic::SyntheticPhoneLog log = [] {
    ingest::synthetic::SyntheticPhoneOptions o;
    o.duration_s = 20;
    o.seed = 11;
    o.start_W_m = Eigen::Vector3d(0, 0, 10);
    o.photo_width_px = 64;
    o.photo_height_px = 48;
    o.photo_interval_s = 2;
    o.device = "phone-11";
    return ingest::synthetic::simulate_phone(o, ingest::synthetic::pattern_jpeg);
  }();
  return log;
}

// A short directory for the publish socket (a socket path has at most 107 bytes).
struct SocketDir {
  fs::path path;
  SocketDir() {
    path = base::core::make_temporary_directory("aved-");
    if (geteuid() == 0) fs::permissions(path, fs::perms::all);
  }
  ~SocketDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

struct Daemon {
  test::ScratchDir dir;
  SocketDir socket_dir;
  std::uint16_t port = free_port();
  fs::path config = dir / "aved.json";
  fs::path socket = socket_dir.path / "aved.sock";

  Daemon() {
    if (geteuid() == 0) fs::permissions(dir.path(), fs::perms::all);
    const nlohmann::json cfg = {
        {"user", "nobody"},
        {"log_level", "info"},
        {"store", {{"path", (dir / "ave.sqlite").string()}}},
        {"recording", {{"enabled", true}, {"dir", (dir / "logs").string()}, {"compression", "zstd"}, {"chunk_bytes", 65536}}},
        {"publish", {{"socket", socket.string()}, {"socket_mode", "0660"}}},
        {"world", {{"anchor", {{"lat_deg", 43.7384}, {"lon_deg", 7.4246}, {"h_msl_m", 0.0}}}}},
        {"sources", {{"tcp", {{"enabled", true}, {"bind", "127.0.0.1"}, {"port", port}}}, {"aoa", {{"enabled", false}}}, {"hid", {{"enabled", false}}}}},
    };
    std::ofstream(config) << cfg.dump(2);
  }

  // Connects, retrying while the daemon starts.
  std::optional<devices::framing::TcpDeviceClient> connect() const {
    for (int i = 0; i < 100; ++i) {
      try {
        return devices::framing::TcpDeviceClient("127.0.0.1", port);
      } catch (const std::exception&) {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    }
    return std::nullopt;
  }

  fs::path recording() const {
    for (const auto& e : fs::directory_iterator(dir / "logs"))
      if (e.path().extension() == ".mcap") return e.path();
    return {};
  }
};

// An orderly close: FIN, then read until the daemon closes too. (close() with the daemon's HELLO
// ack unread would send a reset, and a reset may discard what the daemon has not read yet.)
void finish(devices::framing::TcpDeviceClient& c) {
  c.shutdown_send();
  for (int i = 0; i < 100 && !c.host_closed(); ++i) c.receive(std::chrono::milliseconds(50));
  c.close();
}

void send_phone(devices::framing::TcpDeviceClient& c, std::size_t from = 0, std::size_t to = SIZE_MAX) {
  const auto& m = phone_log().messages;
  to = std::min(to, m.size());
  for (std::size_t i = from; i < to; ++i) {
    auto packet = devices::framing::to_packet(m[i].payload);
    if (auto* hello = std::get_if<devices::framing::Hello>(&packet)) hello->serial = phone_log().device;
    c.send(packet);
  }
}

TEST(Aved, LivePhoneOverTcpIsStoredPublishedRecordedAndItsReplayGivesTheSamePoses) {
  if (!fs::exists(aved_binary())) GTEST_SKIP() << "aved is not built";
  if (geteuid() == 0 && !test::program_available("setpriv")) GTEST_SKIP() << "running as root without setpriv";
  Daemon d;
  Child aved(as_daemon_user({aved_binary().string(), "run", "--config", d.config.string()}), d.dir / "out.txt", d.dir / "err.txt");
  ASSERT_TRUE(aved.running());
  auto client = d.connect();
  ASSERT_TRUE(client) << slurp(d.dir / "err.txt");

  std::atomic<std::uint64_t> published{0};
  ingest::publish::SubscriberOptions so;
  so.endpoint = ingest::publish::parse_endpoint(d.socket.string());
  so.on_frame = [&](const ingest::publish::PublishedFrame&) { ++published; };
  ingest::publish::Subscriber subscriber(so);

  send_phone(*client);
  finish(*client);
  // The pipeline poses a frame once the IMU has passed it; wait for all of them to be published.
  for (int i = 0; i < 200 && published < phone_log().truth.size() - 1; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  aved.signal(SIGTERM);
  ASSERT_EQ(aved.wait(), 0) << slurp(d.dir / "err.txt");
  subscriber.stop();

  auto store = ingest::store::Store::open(d.dir / "ave.sqlite", {ingest::store::OpenMode::read_only});
  const auto frames = store.frames_after(0);
  EXPECT_EQ(frames.size(), phone_log().truth.size());
  EXPECT_EQ(store.poses_after(0).size(), phone_log().truth.size());
  EXPECT_GE(published.load(), phone_log().truth.size() - 1);

  const fs::path log = d.recording();
  ASSERT_FALSE(log.empty());
  const auto r = test::run_process({aved_binary().string(), "replay", log.string(), "--db", (d.dir / "replay.db").string(), "--fast",
                                    "--digest", (d.dir / "digest.json").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto live = digest_store(d.dir / "ave.sqlite");
  const auto replayed = digest_store(d.dir / "replay.db");
  EXPECT_EQ(live.rows.at("poses"), replayed.rows.at("poses"));
  EXPECT_EQ(live.tables.at("poses"), replayed.tables.at("poses"));  // bit-identical poses
  EXPECT_EQ(live.tables.at("devices"), replayed.tables.at("devices"));
  const auto digest = nlohmann::json::parse(slurp(d.dir / "digest.json"));
  EXPECT_EQ(digest.at("messages").get<std::size_t>(), phone_log().messages.size());
}

TEST(Aved, APhoneThatDropsMidPacketAndReconnectsLosesNothingAccepted) {
  if (!fs::exists(aved_binary())) GTEST_SKIP() << "aved is not built";
  if (geteuid() == 0 && !test::program_available("setpriv")) GTEST_SKIP() << "running as root without setpriv";
  Daemon d;
  Child aved(as_daemon_user({aved_binary().string(), "run", "--config", d.config.string()}), d.dir / "out.txt", d.dir / "err.txt");
  const auto& m = phone_log().messages;
  const std::size_t half = m.size() / 2;
  {
    auto c = d.connect();
    ASSERT_TRUE(c);
    send_phone(*c, 0, half);
    // Half a packet, then the cable is pulled.
    auto bytes = devices::framing::encode_packet(devices::framing::to_packet(m[half].payload), c->next_sequence());
    c->send_raw(std::span(bytes.data(), bytes.size() / 2));
    c->close();
  }
  {
    auto c = d.connect();
    ASSERT_TRUE(c);
    send_phone(*c, 0, 1);  // HELLO again: the same device
    send_phone(*c, half, m.size());
    finish(*c);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  aved.signal(SIGTERM);
  ASSERT_EQ(aved.wait(), 0) << slurp(d.dir / "err.txt");
  auto store = ingest::store::Store::open(d.dir / "ave.sqlite", {ingest::store::OpenMode::read_only});
  EXPECT_EQ(store.frames_after(0).size(), phone_log().truth.size());  // every frame of both connections
  EXPECT_EQ(store.poses_after(0).size(), phone_log().truth.size());
  EXPECT_NE(slurp(d.dir / "err.txt").find("disconnected"), std::string::npos);
}

TEST(Aved, KillNineLeavesARecordingThatReplaysToItsLastChunk) {
  if (!fs::exists(aved_binary())) GTEST_SKIP() << "aved is not built";
  if (geteuid() == 0 && !test::program_available("setpriv")) GTEST_SKIP() << "running as root without setpriv";
  Daemon d;
  Child aved(as_daemon_user({aved_binary().string(), "run", "--config", d.config.string()}), d.dir / "out.txt", d.dir / "err.txt");
  auto c = d.connect();
  ASSERT_TRUE(c);
  send_phone(*c);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // chunks close after at most 1 s of log time
  aved.signal(SIGKILL);
  EXPECT_EQ(aved.wait(), 128 + SIGKILL);
  const fs::path log = d.recording();
  ASSERT_FALSE(log.empty());
  const auto r = test::run_process({aved_binary().string(), "replay", log.string(), "--db", (d.dir / "replay.db").string(), "--fast",
                                    "--digest", (d.dir / "digest.json").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto digest = nlohmann::json::parse(slurp(d.dir / "digest.json"));
  EXPECT_GT(digest.at("messages").get<std::size_t>(), 0u);
  EXPECT_FALSE(digest.at("log_complete").get<bool>());
  // The store the daemon wrote is intact too: SQLite's journal made every committed batch durable.
  {
    auto store = ingest::store::Store::open(d.dir / "ave.sqlite", {ingest::store::OpenMode::read_only});
    const auto info = store.info();
    EXPECT_TRUE(info.ok());
    ASSERT_EQ(info.sessions.size(), 1u);
    EXPECT_FALSE(info.sessions[0].ended_utc_ns);  // the killed daemon could not end it
  }
  // Issue 14: the next daemon ends the session the killed one left open, at its last frame.
  Child next(as_daemon_user({aved_binary().string(), "run", "--config", d.config.string()}), d.dir / "out2.txt", d.dir / "err2.txt");
  ASSERT_TRUE(d.connect()) << slurp(d.dir / "err2.txt");
  next.signal(SIGTERM);
  EXPECT_EQ(next.wait(), 0) << slurp(d.dir / "err2.txt");
  auto store = ingest::store::Store::open(d.dir / "ave.sqlite", {ingest::store::OpenMode::read_only});
  const auto info = store.info();
  ASSERT_EQ(info.sessions.size(), 2u);
  ASSERT_TRUE(info.sessions[0].ended_utc_ns);
  ASSERT_TRUE(info.sessions[0].last_frame_utc_ns);
  EXPECT_GE(*info.sessions[0].ended_utc_ns, *info.sessions[0].last_frame_utc_ns);
  EXPECT_NE(slurp(d.dir / "err2.txt").find("left open"), std::string::npos);
  EXPECT_TRUE(info.sessions[1].ended_utc_ns);
}

TEST(Aved, ConfigurationErrorsNameTheKeyAndExitWithBadInput) {
  if (!fs::exists(aved_binary())) GTEST_SKIP() << "aved is not built";
  test::ScratchDir dir;
  std::ofstream(dir / "bad.json") << R"({"store": {"path": "x.db"}, "queues": {"samples_capacity": -5}})";
  const auto r = test::run_process({aved_binary().string(), "run", "--config", (dir / "bad.json").string(), "--check"});
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("queues.samples_capacity"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("bad.json"), std::string::npos) << r.err;
  const auto missing = test::run_process({aved_binary().string(), "run", "--config", (dir / "absent.json").string()});
  EXPECT_EQ(missing.exit_code, 3);
  EXPECT_NE(missing.err.find("absent.json"), std::string::npos) << missing.err;
  const auto example = test::run_process({aved_binary().string(), "run", "--check", "--config",
                                          (test::source_dir() / "systemd/aved.example.json").string()});
  EXPECT_EQ(example.exit_code, 0) << example.err;
}

// Issue 14, case 12: a replay does not write into a store that `ave db check` would call damaged.
TEST(Aved, ReplayRefusesADamagedStoreAndLeavesItAsItWas) {
  if (!fs::exists(aved_binary())) GTEST_SKIP() << "aved is not built";
  test::ScratchDir dir;
  const fs::path log = test::source_dir() / "replay_logs/town-pan.mcap";
  const fs::path db = dir / "replay.db";
  const auto first = test::run_process({aved_binary().string(), "replay", log.string(), "--db", db.string(), "--fast"});
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const auto size = fs::file_size(db);
  ASSERT_GT(size, 8u * 4096u);
  {
    std::fstream f(db, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(size / 2 / 4096 * 4096 + 8));  // inside a page in the middle, past its header
    const std::string junk(1500, '\xA5');
    f.write(junk.data(), static_cast<std::streamsize>(junk.size()));
  }
  const std::string before = slurp(db);
  const auto again = test::run_process({aved_binary().string(), "replay", log.string(), "--db", db.string(), "--fast"});
  EXPECT_EQ(again.exit_code, 3) << again.err;
  EXPECT_NE(again.err.find("damaged"), std::string::npos) << again.err;
  EXPECT_NE(again.err.find(db.string()), std::string::npos) << again.err;
  EXPECT_EQ(slurp(db), before);
}

// Issue 14, cases 7 and 10: inputs that are not what they should be are bad input (exit 3) naming
// them, never a hang or an internal error.
TEST(Aved, OddInputsAreBadInputNamingThem) {
  if (!fs::exists(aved_binary())) GTEST_SKIP() << "aved is not built";
  test::ScratchDir dir;
  const fs::path fifo = dir / "log.fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const auto replay = test::run_process({"timeout", "20", aved_binary().string(), "replay", fifo.string(), "--db",
                                         (dir / "r.db").string(), "--fast"});
  EXPECT_EQ(replay.exit_code, 3) << replay.err;
  EXPECT_NE(replay.err.find("log.fifo"), std::string::npos) << replay.err;
  std::ofstream(dir / "huge.json") << R"({"queues": {"samples_capacity": 1e400}})";
  const auto huge = test::run_process({aved_binary().string(), "run", "--check", "--config", (dir / "huge.json").string()});
  EXPECT_EQ(huge.exit_code, 3) << huge.err;
  EXPECT_NE(huge.err.find("huge.json"), std::string::npos) << huge.err;
  if (geteuid() == 0 && !test::program_available("setpriv")) GTEST_SKIP() << "running as root without setpriv";
  Daemon d;
  fs::create_symlink(d.dir / "loop", d.dir / "loop");
  for (const std::string& recording_dir : {std::string("/dev/zero"), (d.dir / "loop").string()}) {
    nlohmann::json cfg = nlohmann::json::parse(slurp(d.config));
    cfg["recording"]["dir"] = recording_dir;
    std::ofstream(d.config) << cfg.dump(2);
    std::vector<std::string> argv{"timeout", "20"};
    for (auto& a : as_daemon_user({aved_binary().string(), "run", "--config", d.config.string()})) argv.push_back(a);
    const auto r = test::run_process(argv);
    EXPECT_TRUE(r.exit_code == 3 || r.exit_code == 4) << recording_dir << ": " << r.exit_code << " " << r.err;
    EXPECT_NE(r.err.find("recording.dir"), std::string::npos) << r.err;
  }
}

TEST(Aved, RefusesToRunAsRoot) {
  if (!fs::exists(aved_binary())) GTEST_SKIP() << "aved is not built";
  if (geteuid() != 0) GTEST_SKIP() << "not running as root";
  Daemon d;
  const auto r = test::run_process({aved_binary().string(), "run", "--config", d.config.string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("must not run as root"), std::string::npos) << r.err;
}

} // namespace
} // namespace ave::ingest::pipeline
