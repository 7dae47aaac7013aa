// The published stream: codec (bit-exact round trip, bounds), the server over a unix socket and
// TCP (modes, refusals, tokens, slow subscribers, many frames in order), the client (unknown
// messages, bad servers, reconnects) and the viewer's LiveFrameSource.
#include "ave/base/core/error.hpp"
#include "ingest/publish/protocol.hpp"
#include "ingest/publish/publisher.hpp"
#include "ingest/publish/subscriber.hpp"
#include "ave/app/scene/live_source.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <mutex>
#include <random>
#include <thread>

#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;
namespace pub = ave::ingest::publish;
using namespace std::chrono_literals;

pub::PublishedFrame make_frame(std::int64_t id, const std::string& device = "phone-1") {
  pub::PublishedFrame f;
  f.frame_id = id;
  f.session_id = 7;
  f.device = device;
  f.host_ns = 1'000'000'000 + id * 33'000'000;
  f.device_ns = 5'000'000 + id * 33'000'000;
  f.utc_ns = 1'700'000'000'000'000'000 + id * 33'000'000;
  f.image_path = "/var/lib/aved/ave.db.images/ab/abcdef" + std::to_string(id) + ".jpg";
  f.image_sha256 = std::string(64, 'a');
  f.width_px = 1920;
  f.height_px = 1080;
  f.encoding = "jpeg";
  f.fx_px = 1500.25;
  f.fy_px = 1500.5;
  f.cx_px = 960.125;
  f.cy_px = 540.0625;
  f.k1 = -0.01;
  f.k2 = 0.002;
  f.p_W_m = {1.5 + static_cast<double>(id), -2.25, 1.7};
  const double a = 0.001 * static_cast<double>(id);
  f.q_W_C = {std::cos(a / 2), 0, 0, std::sin(a / 2)};
  std::array<double, 36> cov{};
  for (int i = 0; i < 6; ++i) cov[static_cast<std::size_t>(i * 7)] = 1e-4 * (i + 1);
  f.covariance = cov;
  f.pose_source = "ekf";
  return f;
}

template <class Pred>
bool wait_until(Pred pred, std::chrono::milliseconds timeout = 10s) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (pred()) return true;
    std::this_thread::sleep_for(2ms);
  }
  return pred();
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expect_same(const pub::PublishedFrame& a, const pub::PublishedFrame& b) {
  EXPECT_EQ(a.frame_id, b.frame_id);
  EXPECT_EQ(a.session_id, b.session_id);
  EXPECT_EQ(a.device, b.device);
  EXPECT_EQ(a.host_ns, b.host_ns);
  EXPECT_EQ(a.device_ns, b.device_ns);
  EXPECT_EQ(a.utc_ns, b.utc_ns);
  EXPECT_EQ(a.image_path, b.image_path);
  EXPECT_EQ(a.image_sha256, b.image_sha256);
  EXPECT_EQ(a.width_px, b.width_px);
  EXPECT_EQ(a.height_px, b.height_px);
  EXPECT_EQ(a.encoding, b.encoding);
  for (auto [x, y] : {std::pair{a.fx_px, b.fx_px}, {a.fy_px, b.fy_px}, {a.cx_px, b.cx_px}, {a.cy_px, b.cy_px},
                      {a.k1, b.k1}, {a.k2, b.k2}})
    EXPECT_TRUE(same_bits(x, y)) << x << " vs " << y;
  for (std::size_t i = 0; i < 3; ++i) EXPECT_TRUE(same_bits(a.p_W_m[i], b.p_W_m[i]));
  for (std::size_t i = 0; i < 4; ++i) EXPECT_TRUE(same_bits(a.q_W_C[i], b.q_W_C[i]));
  ASSERT_EQ(a.covariance.has_value(), b.covariance.has_value());
  if (a.covariance) {
    for (std::size_t i = 0; i < 36; ++i) EXPECT_TRUE(same_bits((*a.covariance)[i], (*b.covariance)[i]));
  }
  EXPECT_EQ(a.pose_source, b.pose_source);
  EXPECT_EQ(a.pose_partial, b.pose_partial);
}

// The payload of one encoded message (what follows the 4-byte length).
std::string payload_of(const std::string& wire) {
  EXPECT_GE(wire.size(), pub::header_bytes);
  std::uint32_t n = 0;
  for (int i = 0; i < 4; ++i) n |= static_cast<std::uint32_t>(static_cast<unsigned char>(wire[static_cast<std::size_t>(i)])) << (8 * i);
  EXPECT_EQ(n, wire.size() - pub::header_bytes);
  return wire.substr(pub::header_bytes);
}

pub::Message round_trip(const pub::Message& m) { return pub::decode_message(payload_of(pub::encode(m))); }

std::string length_prefix(std::uint32_t n) {
  std::string s(4, '\0');
  for (int i = 0; i < 4; ++i) s[static_cast<std::size_t>(i)] = static_cast<char>((n >> (8 * i)) & 0xffu);
  return s;
}

// ---- codec ------------------------------------------------------------------------------------

TEST(PublishCodec, FrameRoundTripIsBitExact) {
  std::mt19937_64 rng(42);
  std::uniform_int_distribution<std::uint64_t> bits;
  const auto random_double = [&] {
    for (;;) {
      const std::uint64_t b = bits(rng);
      double d = 0;
      std::memcpy(&d, &b, sizeof d);
      if (std::isfinite(d)) return d;
    }
  };
  for (int trial = 0; trial < 500; ++trial) {
    pub::PublishedFrame f = make_frame(trial + 1);
    // Any finite double, including subnormals, -0 and the extremes, comes back bit for bit.
    f.fx_px = random_double();
    f.cx_px = trial == 0 ? -0.0 : random_double();
    f.cy_px = trial == 1 ? std::numeric_limits<double>::denorm_min() : random_double();
    f.k1 = trial == 2 ? std::numeric_limits<double>::max() : random_double();
    f.k2 = trial == 3 ? std::numeric_limits<double>::lowest() : random_double();
    for (double& v : f.p_W_m) v = random_double();
    for (double& v : f.q_W_C) v = random_double();
    for (double& v : *f.covariance) v = random_double();
    f.host_ns = static_cast<std::int64_t>(bits(rng));
    f.utc_ns = trial % 2 == 0 ? std::optional<std::int64_t>(std::numeric_limits<std::int64_t>::min()) : std::nullopt;
    f.device_ns = trial % 3 == 0 ? std::nullopt : std::optional<std::int64_t>(std::numeric_limits<std::int64_t>::max());
    f.pose_partial = trial % 5 == 0;
    if (trial % 7 == 0) f.covariance.reset();
    const pub::Message back = round_trip(f);
    ASSERT_TRUE(std::holds_alternative<pub::PublishedFrame>(back));
    expect_same(f, std::get<pub::PublishedFrame>(back));
  }
}

TEST(PublishCodec, EveryMessageRoundTrips) {
  pub::Hello h;
  h.daemon_version = "0.1.0";
  h.store_path = "/var/lib/aved/ave.db";
  h.world = pub::WorldInfo{"monaco", 43.7384123456789, 7.4246987654321, 12.5, 32, true};
  const auto hb = std::get<pub::Hello>(round_trip(h));
  EXPECT_EQ(hb.protocol_version, pub::protocol_version);
  EXPECT_EQ(hb.daemon_version, "0.1.0");
  EXPECT_EQ(hb.store_path, h.store_path);
  ASSERT_TRUE(hb.world);
  EXPECT_EQ(hb.world->name, "monaco");
  EXPECT_TRUE(same_bits(hb.world->anchor_lat_deg, h.world->anchor_lat_deg));
  EXPECT_TRUE(same_bits(hb.world->anchor_lon_deg, h.world->anchor_lon_deg));
  EXPECT_EQ(hb.world->anchor_h_msl_m, 12.5);
  EXPECT_EQ(hb.world->utm_zone, 32);
  h.world.reset();
  EXPECT_FALSE(std::get<pub::Hello>(round_trip(h)).world);

  pub::Stats s;
  s.host_ns = 123456789;
  s.devices = {{"phone-1", 100, 90, 10}, {"rig", 5, 5, 0}};
  s.subscribers = {{1, "unix", 50, 3, 2}, {2, "127.0.0.1:5555", 7, 0, 0}};
  s.frames_published = 95;
  s.dropped_total = 3;
  const auto sb = std::get<pub::Stats>(round_trip(s));
  EXPECT_EQ(sb.host_ns, s.host_ns);
  ASSERT_EQ(sb.devices.size(), 2u);
  EXPECT_EQ(sb.devices[0].device, "phone-1");
  EXPECT_EQ(sb.devices[0].received, 100u);
  EXPECT_EQ(sb.devices[0].accepted, 90u);
  EXPECT_EQ(sb.devices[0].dropped, 10u);
  ASSERT_EQ(sb.subscribers.size(), 2u);
  EXPECT_EQ(sb.subscribers[1].peer, "127.0.0.1:5555");
  EXPECT_EQ(sb.subscribers[0].dropped, 3u);
  EXPECT_EQ(sb.subscribers[0].queued, 2u);
  EXPECT_EQ(sb.frames_published, 95u);
  EXPECT_EQ(sb.dropped_total, 3u);

  EXPECT_EQ(std::get<pub::Auth>(round_trip(pub::Auth{"s3cret"})).token, "s3cret");
  const auto sub = std::get<pub::Subscribe>(round_trip(pub::Subscribe{std::vector<std::string>{"a", "b"}, false, false}));
  ASSERT_TRUE(sub.devices);
  EXPECT_EQ(*sub.devices, (std::vector<std::string>{"a", "b"}));
  EXPECT_FALSE(sub.replay);
  EXPECT_FALSE(sub.stats);
  const auto all = std::get<pub::Subscribe>(pub::decode_message(R"({"type":"subscribe"})"));
  EXPECT_FALSE(all.devices);
  EXPECT_TRUE(all.replay);
  const auto err = std::get<pub::ErrorMessage>(round_trip(pub::ErrorMessage{"auth", "wrong token"}));
  EXPECT_EQ(err.code, "auth");
  EXPECT_EQ(err.reason, "wrong token");
}

TEST(PublishCodec, UnknownTypesAndMembersAreForwardCompatible) {
  // Reserved and future types decode as unknown (ignored by receivers), never as errors.
  for (const char* type : {"detection", "track", "something_new"}) {
    const pub::Message m = pub::decode_message(std::string(R"({"type":")") + type + R"(","x":[1,2,{"y":null}]})");
    ASSERT_TRUE(std::holds_alternative<pub::UnknownMessage>(m));
    EXPECT_EQ(std::get<pub::UnknownMessage>(m).type, type);
  }
  // A newer server's extra members are ignored.
  std::string frame = payload_of(pub::encode(make_frame(3)));
  frame.insert(1, R"("future_member":{"a":1},)");
  EXPECT_EQ(std::get<pub::PublishedFrame>(pub::decode_message(frame)).frame_id, 3);
}

TEST(PublishCodec, BadPayloadsAreProtocolErrors) {
  const std::string good = payload_of(pub::encode(make_frame(1)));
  const auto bad = [](const std::string& text) {
    EXPECT_THROW(pub::decode_message(text), pub::ProtocolError) << text;
  };
  bad("");
  bad("{");
  bad("not json");
  bad("[1,2,3]");
  bad(R"({"no_type":1})");
  bad(R"({"type":5})");
  bad(good.substr(0, good.size() / 2));  // truncated JSON
  bad(R"({"type":"auth"})");             // a member missing
  bad(R"({"type":"auth","token":7})");   // of the wrong type
  bad(R"({"type":"subscribe","devices":"phone"})");
  bad(R"({"type":"hello","protocol_version":1.5,"daemon_version":"x","store_path":"/a"})");
  // A frame id that is a float, out of int64 range, or a string; a short quaternion.
  auto replace = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    const auto at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    s.replace(at, from.size(), to);
    return s;
  };
  bad(replace("\"frame_id\":1,", "\"frame_id\":1.5,"));
  bad(replace("\"frame_id\":1,", "\"frame_id\":99999999999999999999,"));
  bad(replace("\"frame_id\":1,", "\"frame_id\":\"1\","));
  bad(replace("\"width_px\":1920", "\"width_px\":-1e400"));
  // Too large to decode at all, before parsing.
  bad(std::string(pub::max_message_bytes + 1, ' '));
  // Strings and arrays over their bounds.
  bad(std::string(R"({"type":"auth","token":")") + std::string(pub::max_string_bytes + 1, 'x') + "\"}");
  std::string many = R"({"type":"subscribe","devices":[)";
  for (std::size_t i = 0; i <= pub::max_filter_devices; ++i) many += (i ? ",\"d\"" : "\"d\"");
  bad(many + "]}");
}

TEST(PublishCodec, EncodingRefusesWhatCannotBeReadBack) {
  pub::PublishedFrame f = make_frame(1);
  f.p_W_m[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(pub::encode(f), pub::ProtocolError);
  f = make_frame(1);
  (*f.covariance)[5] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(pub::encode(f), pub::ProtocolError);
  f = make_frame(1);
  f.device = std::string(pub::max_string_bytes + 1, 'd');
  EXPECT_THROW(pub::encode(f), pub::ProtocolError);
  // Invalid UTF-8 in a device id does not break the JSON: it is replaced.
  f = make_frame(1);
  f.device = "cam\xff";
  const auto back = std::get<pub::PublishedFrame>(pub::decode_message(payload_of(pub::encode(f))));
  EXPECT_EQ(back.device, "cam\xEF\xBF\xBD");
}

TEST(PublishCodec, ReaderChecksLengthsBeforeBuffering) {
  // Two messages fed one byte at a time come out whole and in order.
  const std::string a = pub::encode(pub::Auth{"one"}), b = pub::encode(pub::Auth{"two"});
  pub::MessageReader r;
  std::vector<std::string> out;
  for (const char c : a + b) {
    r.feed(&c, 1);
    while (auto p = r.next()) out.push_back(*p);
  }
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(std::get<pub::Auth>(pub::decode_message(out[1])).token, "two");
  EXPECT_EQ(r.buffered(), 0u);
  // Truncated: nothing comes out, the partial message is held and reported.
  pub::MessageReader t;
  t.feed(a.data(), a.size() - 3);
  EXPECT_FALSE(t.next());
  EXPECT_EQ(t.buffered(), a.size() - 3);
  // A length over the limit (or 0) is refused as soon as its four bytes are in.
  pub::MessageReader big(1000);
  const std::string over = length_prefix(1001);
  big.feed(over.data(), 3);
  EXPECT_THROW(big.feed(over.data() + 3, 1), pub::ProtocolError);
  pub::MessageReader huge;
  const std::string max32 = length_prefix(0xffffffffu) + "xx";
  EXPECT_THROW(huge.feed(max32.data(), max32.size()), pub::ProtocolError);
  pub::MessageReader zero;
  const std::string z = length_prefix(0);
  EXPECT_THROW(zero.feed(z.data(), z.size()), pub::ProtocolError);
  // A bad length behind a good message in the same chunk is caught too.
  pub::MessageReader behind;
  const std::string chunk = a + length_prefix(0xfffffff0u);
  EXPECT_THROW(behind.feed(chunk.data(), chunk.size()), pub::ProtocolError);
}

TEST(PublishCodec, FrameProblemsAndConstantTimeCompare) {
  EXPECT_FALSE(pub::frame_problem(make_frame(1)));
  const auto problem = [](auto mutate) {
    pub::PublishedFrame f = make_frame(1);
    mutate(f);
    return pub::frame_problem(f).has_value();
  };
  EXPECT_TRUE(problem([](pub::PublishedFrame& f) { f.frame_id = 0; }));
  EXPECT_TRUE(problem([](pub::PublishedFrame& f) { f.device.clear(); }));
  EXPECT_TRUE(problem([](pub::PublishedFrame& f) { f.image_path = "relative/x.jpg"; }));
  EXPECT_TRUE(problem([](pub::PublishedFrame& f) { f.width_px = 0; }));
  EXPECT_TRUE(problem([](pub::PublishedFrame& f) { f.height_px = 20000; }));
  EXPECT_TRUE(problem([](pub::PublishedFrame& f) { f.fx_px = -1; }));
  EXPECT_TRUE(problem([](pub::PublishedFrame& f) { f.q_W_C = {1, 0.1, 0, 0}; }));
  EXPECT_TRUE(problem([](pub::PublishedFrame& f) { f.p_W_m[2] = std::numeric_limits<double>::infinity(); }));
  EXPECT_TRUE(pub::constant_time_equal("token", "token"));
  EXPECT_FALSE(pub::constant_time_equal("tokeN", "token"));
  EXPECT_FALSE(pub::constant_time_equal("tok", "token"));
  EXPECT_FALSE(pub::constant_time_equal("token+", "token"));
  EXPECT_FALSE(pub::constant_time_equal("", "token"));
}

// ---- server and client ------------------------------------------------------------------------

pub::Hello test_hello() {
  pub::Hello h;
  h.daemon_version = "test";
  h.store_path = "/var/lib/aved/ave.db";
  h.world = pub::WorldInfo{"town", 43.7384, 7.4246, 0, 32, true};
  return h;
}

pub::PublisherOptions unix_options(const fs::path& socket) {
  pub::PublisherOptions o;
  o.unix_socket = socket;
  o.hello = test_hello();
  return o;
}

// Collects what a Subscriber delivers.
struct Collector {
  mutable std::mutex mutex;
  std::vector<pub::PublishedFrame> frames;
  std::vector<pub::Hello> hellos;
  std::vector<pub::Stats> stats;

  pub::SubscriberOptions options(const std::string& endpoint) {
    pub::SubscriberOptions o;
    o.endpoint = pub::parse_endpoint(endpoint);
    o.reconnect_initial = 20ms;
    o.reconnect_max = 200ms;
    o.on_frame = [this](const pub::PublishedFrame& f) {
      std::lock_guard lock(mutex);
      frames.push_back(f);
    };
    o.on_hello = [this](const pub::Hello& h) {
      std::lock_guard lock(mutex);
      hellos.push_back(h);
    };
    o.on_stats = [this](const pub::Stats& s) {
      std::lock_guard lock(mutex);
      stats.push_back(s);
    };
    return o;
  }
  std::size_t frame_count() const {
    std::lock_guard lock(mutex);
    return frames.size();
  }
  std::size_t hello_count() const {
    std::lock_guard lock(mutex);
    return hellos.size();
  }
};

// A raw client socket, for what a well-behaved Subscriber never does.
class RawClient {
public:
  explicit RawClient(const fs::path& path) : fd_(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0)) {
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
    sockaddr_storage st{};
    std::memcpy(&st, &a, sizeof a);
    connected_ = ::connect(fd_, reinterpret_cast<const sockaddr*>(&st), sizeof a) == 0;
  }
  explicit RawClient(std::uint16_t tcp_port) : fd_(::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0)) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(tcp_port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    sockaddr_storage st{};
    std::memcpy(&st, &a, sizeof a);
    connected_ = ::connect(fd_, reinterpret_cast<const sockaddr*>(&st), sizeof a) == 0;
  }
  ~RawClient() { ::close(fd_); }
  RawClient(const RawClient&) = delete;
  RawClient& operator=(const RawClient&) = delete;
  bool connected() const { return connected_; }
  void send(const std::string& bytes) const {
    [[maybe_unused]] const auto n = ::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL);
  }
  // Reads until the server closes (true) or `timeout` passes (false); what came is in `got`.
  bool read_until_closed(std::string& got, std::chrono::milliseconds timeout = 5s) const {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    char buf[4096];
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) return true;
      got.append(buf, static_cast<std::size_t>(n));
    }
    return false;
  }
  void shutdown_write() const { ::shutdown(fd_, SHUT_WR); }

private:
  int fd_;
  bool connected_ = false;
};

// Decodes every whole message in `bytes`.
std::vector<pub::Message> messages_in(const std::string& bytes) {
  pub::MessageReader r;
  r.feed(bytes.data(), bytes.size());
  std::vector<pub::Message> out;
  while (auto p = r.next()) out.push_back(pub::decode_message(*p));
  return out;
}

TEST(PublishServer, ThousandFramesInOrderOverAUnixSocket) {
  const ave::test::ScratchDir dir;
  const fs::path sock = dir / "aved.sock";
  pub::PublisherOptions o = unix_options(sock);
  // Room for the whole burst: this test is about order and integrity (drops: ASlowSubscriber...).
  o.subscriber_queue_messages = 2000;
  pub::Publisher server(o);
  Collector got;
  const std::string endpoint = sock.string();
  pub::Subscriber client(got.options(endpoint));
  ASSERT_TRUE(wait_until([&] { return server.stats().subscribed == 1; }));
  for (int i = 1; i <= 1000; ++i) ASSERT_TRUE(server.publish(make_frame(i)));
  ASSERT_TRUE(wait_until([&] { return got.frame_count() == 1000; })) << got.frame_count();
  std::lock_guard lock(got.mutex);
  ASSERT_EQ(got.hellos.size(), 1u);
  EXPECT_EQ(got.hellos[0].daemon_version, "test");
  EXPECT_EQ(got.hellos[0].protocol_version, pub::protocol_version);
  ASSERT_TRUE(got.hellos[0].world);
  EXPECT_EQ(got.hellos[0].world->name, "town");
  for (int i = 0; i < 1000; ++i) {
    ASSERT_EQ(got.frames[static_cast<std::size_t>(i)].frame_id, i + 1);
    if (i % 97 == 0) expect_same(got.frames[static_cast<std::size_t>(i)], make_frame(i + 1));
  }
  const pub::PublisherStats s = server.stats();
  EXPECT_EQ(s.frames_published, 1000u);
  EXPECT_EQ(s.dropped_total, 0u);
  ASSERT_EQ(s.subscribers.size(), 1u);
  EXPECT_EQ(s.subscribers[0].peer, "unix");
  EXPECT_EQ(client.state(), pub::LinkState::connected);
  EXPECT_EQ(client.counters().frames, 1000u);
}

TEST(PublishServer, SocketFileHasTheConfiguredMode) {
  const ave::test::ScratchDir dir;
  for (const unsigned mode : {0660u, 0600u, 0666u}) {
    const fs::path sock = dir / ("m" + std::to_string(mode) + ".sock");
    pub::PublisherOptions o = unix_options(sock);
    o.unix_socket_mode = mode;
    {
      pub::Publisher server(o);
      struct stat st {};
      ASSERT_EQ(::lstat(sock.c_str(), &st), 0);
      EXPECT_TRUE(S_ISSOCK(st.st_mode));
      EXPECT_EQ(st.st_mode & 07777, mode) << std::oct << (st.st_mode & 07777);
    }
    EXPECT_FALSE(fs::exists(fs::symlink_status(sock))) << "stop() removes its socket file";
  }
  pub::PublisherOptions o = unix_options(dir / "bad.sock");
  o.unix_socket_mode = 01777;
  EXPECT_THROW(pub::Publisher{o}, ave::base::core::InputError);
}

TEST(PublishServer, RefusesPathsThatAreNotStaleSockets) {
  const ave::test::ScratchDir dir;
  // A regular file is never replaced.
  const fs::path file = dir / "data.sock";
  std::ofstream(file) << "precious";
  try {
    pub::Publisher server(unix_options(file));
    ADD_FAILURE() << "a regular file was accepted as the socket path";
  } catch (const ave::base::core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not a socket"), std::string::npos) << e.what();
    EXPECT_NE(e.input().find(file.string()), std::string::npos);
  }
  std::ifstream in(file);
  std::string content;
  in >> content;
  EXPECT_EQ(content, "precious");
  // A directory neither.
  fs::create_directory(dir / "d.sock");
  EXPECT_THROW(pub::Publisher{unix_options(dir / "d.sock")}, ave::base::core::InputError);
  // A socket left behind by a crashed run (nothing listening) is replaced.
  const fs::path stale = dir / "stale.sock";
  {
    const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, stale.c_str(), sizeof a.sun_path - 1);
    sockaddr_storage st{};
    std::memcpy(&st, &a, sizeof a);
    ASSERT_EQ(::bind(fd, reinterpret_cast<const sockaddr*>(&st), sizeof a), 0);
    ::close(fd);  // the file stays, as after a crash
  }
  ASSERT_TRUE(fs::is_socket(stale));
  pub::Publisher replaced(unix_options(stale));
  RawClient probe(stale);
  EXPECT_TRUE(probe.connected());
  // A socket a live server listens on is not taken over.
  EXPECT_THROW(pub::Publisher{unix_options(stale)}, ave::base::core::InputError);
  // A path longer than sockaddr_un holds, or no listener at all: configuration errors.
  EXPECT_THROW(pub::Publisher{unix_options(dir / std::string(120, 'x'))}, ave::base::core::InputError);
  pub::PublisherOptions none;
  EXPECT_THROW(pub::Publisher{none}, ave::base::core::InputError);
  // A directory that does not exist: the socket cannot be made.
  EXPECT_THROW(pub::Publisher{unix_options(dir / "missing" / "a.sock")}, ave::base::core::OutputError);
}

TEST(PublishServer, TcpOnLoopbackWithAndWithoutToken) {
  {
    pub::PublisherOptions o;
    o.tcp = pub::TcpListenOptions{};
    o.hello = test_hello();
    pub::Publisher server(o);
    ASSERT_TRUE(server.tcp_port());
    Collector got;
    pub::Subscriber client(got.options("127.0.0.1:" + std::to_string(*server.tcp_port())));
    ASSERT_TRUE(wait_until([&] { return server.stats().subscribed == 1; }));
    for (int i = 1; i <= 50; ++i) server.publish(make_frame(i));
    ASSERT_TRUE(wait_until([&] { return got.frame_count() == 50; }));
    EXPECT_NE(server.stats().subscribers.at(0).peer.find("127.0.0.1:"), std::string::npos);
  }
  pub::PublisherOptions o;
  o.tcp = pub::TcpListenOptions{};
  o.token = "correct horse battery staple";
  o.hello = test_hello();
  pub::Publisher server(o);
  const std::string endpoint = "localhost:" + std::to_string(*server.tcp_port());
  // The right token: hello and frames.
  Collector good;
  pub::SubscriberOptions go = good.options(endpoint);
  go.token = o.token;
  pub::Subscriber client(go);
  ASSERT_TRUE(wait_until([&] { return server.stats().subscribed == 1; }));
  server.publish(make_frame(1));
  ASSERT_TRUE(wait_until([&] { return good.frame_count() == 1; }));
  // A wrong token, and none: no hello, no frames, refused and counted.
  Collector bad;
  pub::SubscriberOptions bo = bad.options(endpoint);
  bo.token = "correct horse battery stapler";
  pub::Subscriber wrong(bo);
  ASSERT_TRUE(wait_until([&] { return wrong.counters().auth_failures >= 1; }));
  ASSERT_TRUE(wait_until([&] { return server.stats().auth_failures >= 1; }));
  wrong.stop();
  const std::uint64_t failures = server.stats().auth_failures;
  Collector anon;
  pub::Subscriber no_token(anon.options(endpoint));
  ASSERT_TRUE(wait_until([&] { return server.stats().auth_failures > failures && no_token.counters().auth_failures >= 1; }));
  no_token.stop();
  EXPECT_NE(no_token.last_error().find("authenticate first"), std::string::npos) << no_token.last_error();
  server.publish(make_frame(2));
  ASSERT_TRUE(wait_until([&] { return good.frame_count() == 2; }));
  EXPECT_EQ(bad.hello_count(), 0u);
  EXPECT_EQ(bad.frame_count(), 0u);
  EXPECT_EQ(anon.hello_count(), 0u);
  EXPECT_EQ(anon.frame_count(), 0u);
  EXPECT_NE(wrong.last_error().find("wrong token"), std::string::npos) << wrong.last_error();
  EXPECT_EQ(server.stats().subscribed, 1u);
}

TEST(PublishServer, TcpHandshakeTimesOut) {
  pub::PublisherOptions o;
  o.tcp = pub::TcpListenOptions{};
  o.token = "t";
  o.handshake_timeout_ms = 150;
  o.hello = test_hello();
  pub::Publisher server(o);
  RawClient silent(*server.tcp_port());
  ASSERT_TRUE(silent.connected());
  std::string got;
  EXPECT_TRUE(silent.read_until_closed(got));
  const auto msgs = messages_in(got);
  ASSERT_EQ(msgs.size(), 1u);  // no hello, only why
  EXPECT_EQ(std::get<pub::ErrorMessage>(msgs[0]).code, "auth");
  EXPECT_EQ(server.stats().auth_failures, 1u);
}

TEST(PublishServer, NonLoopbackTcpNeedsAToken) {
  pub::PublisherOptions o;
  o.tcp = pub::TcpListenOptions{"0.0.0.0", 0};
  o.hello = test_hello();
  try {
    pub::Publisher server(o);
    ADD_FAILURE() << "a TCP listener on all interfaces without a token was accepted";
  } catch (const ave::base::core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("token"), std::string::npos) << e.what();
  }
  o.tcp = pub::TcpListenOptions{"::", 0};
  EXPECT_THROW(pub::Publisher{o}, ave::base::core::InputError);
  o.tcp = pub::TcpListenOptions{"not-an-address", 0};
  EXPECT_THROW(pub::Publisher{o}, ave::base::core::InputError);
  // With a token it listens.
  o.tcp = pub::TcpListenOptions{"0.0.0.0", 0};
  o.token = "secret";
  pub::Publisher server(o);
  EXPECT_TRUE(server.tcp_port());
  // The socket file of a refused configuration is not left behind.
  const ave::test::ScratchDir dir;
  pub::PublisherOptions both = unix_options(dir / "a.sock");
  both.tcp = pub::TcpListenOptions{"0.0.0.0", 0};
  EXPECT_THROW(pub::Publisher{both}, ave::base::core::InputError);
  EXPECT_FALSE(fs::exists(fs::symlink_status(dir / "a.sock")));
}

TEST(PublishServer, ASlowSubscriberNeverBlocksPublish) {
  const ave::test::ScratchDir dir;
  const fs::path sock = dir / "aved.sock";
  pub::PublisherOptions o = unix_options(sock);
  o.subscriber_queue_messages = 512;
  pub::Publisher server(o);
  // One subscriber subscribes and then never reads a byte.
  RawClient stuck(sock);
  ASSERT_TRUE(stuck.connected());
  stuck.send(pub::encode(pub::Subscribe{}));
  // Another reads everything.
  Collector got;
  pub::Subscriber reader(got.options(sock.string()));
  ASSERT_TRUE(wait_until([&] { return server.stats().subscribed == 2; }));
  constexpr int total = 10000;
  constexpr int burst = 250;  // below the queue, so the reading client never loses one
  for (int i = 1; i <= total; ++i) {
    ASSERT_TRUE(server.publish(make_frame(i)));
    if (i % burst == 0) {
      ASSERT_TRUE(wait_until([&] { return got.frame_count() == static_cast<std::size_t>(i); }, 20s)) << i;
    }
  }
  // publish() returned 10000 times with a subscriber that never reads: it does not block.
  ASSERT_TRUE(wait_until([&] { return got.frame_count() == total; }));
  {
    std::lock_guard lock(got.mutex);
    for (int i = 0; i < total; ++i) ASSERT_EQ(got.frames[static_cast<std::size_t>(i)].frame_id, i + 1);
  }
  const pub::PublisherStats s = server.stats();
  ASSERT_EQ(s.subscribers.size(), 2u);
  const auto& slow = s.subscribers[0].id < s.subscribers[1].id ? s.subscribers[0] : s.subscribers[1];
  const auto& fast = s.subscribers[0].id < s.subscribers[1].id ? s.subscribers[1] : s.subscribers[0];
  EXPECT_GT(slow.dropped, 0u);
  EXPECT_LE(slow.queued, o.subscriber_queue_messages);
  // Every frame is accounted for: written whole, dropped, queued, or the one half-written.
  const std::uint64_t accounted = slow.sent + slow.dropped + slow.queued;
  EXPECT_GE(accounted, static_cast<std::uint64_t>(total));  // + the hello, - at most one in flight
  EXPECT_LE(accounted, static_cast<std::uint64_t>(total) + 1);
  EXPECT_EQ(fast.dropped, 0u);
  EXPECT_EQ(s.dropped_total, slow.dropped);
  // The drops are visible to subscribers in the stats.
  server.publish_stats({{"phone-1", 10000, 10000, 0}});
  ASSERT_TRUE(wait_until([&] {
    std::lock_guard lock(got.mutex);
    return !got.stats.empty();
  }));
  std::lock_guard lock(got.mutex);
  const pub::Stats& st = got.stats.back();
  EXPECT_EQ(st.devices.at(0).device, "phone-1");
  EXPECT_EQ(st.frames_published, static_cast<std::uint64_t>(total));
  EXPECT_GT(st.dropped_total, 0u);
  ASSERT_EQ(st.subscribers.size(), 2u);
  std::printf("slow subscriber: %llu sent, %llu dropped, %llu queued of %d frames\n",
              static_cast<unsigned long long>(slow.sent), static_cast<unsigned long long>(slow.dropped),
              static_cast<unsigned long long>(slow.queued), total);
}

TEST(PublishServer, BadClientsAreClosedAndCounted) {
  const ave::test::ScratchDir dir;
  const fs::path sock = dir / "aved.sock";
  pub::Publisher server(unix_options(sock));
  const auto expect_closed = [&](const std::string& bytes, std::uint64_t errors_after, bool half_close) {
    RawClient c(sock);
    ASSERT_TRUE(c.connected());
    c.send(bytes);
    if (half_close) c.shutdown_write();
    std::string got;
    EXPECT_TRUE(c.read_until_closed(got)) << "the server kept a bad connection open";
    EXPECT_TRUE(wait_until([&] { return server.stats().protocol_errors == errors_after; }))
        << server.stats().protocol_errors << " protocol errors, expected " << errors_after;
  };
  // A length over the client limit (64 KiB), never followed by the payload.
  expect_closed(length_prefix(static_cast<std::uint32_t>(pub::max_client_message_bytes + 1)), 1, false);
  expect_closed(length_prefix(0xffffffffu), 2, false);
  // Not JSON.
  const std::string junk = "this is not json";
  expect_closed(length_prefix(static_cast<std::uint32_t>(junk.size())) + junk, 3, false);
  // A known type with a bad member.
  const std::string bad_sub = R"({"type":"subscribe","devices":42})";
  expect_closed(length_prefix(static_cast<std::uint32_t>(bad_sub.size())) + bad_sub, 4, false);
  // Truncated: half a message, then the client closes its side.
  const std::string sub = pub::encode(pub::Subscribe{});
  expect_closed(sub.substr(0, sub.size() - 5), 5, true);
  // Unknown types and a needless auth on the unix socket are ignored, not errors.
  RawClient fine(sock);
  const std::string future = R"({"type":"future_thing","x":1})";
  fine.send(length_prefix(static_cast<std::uint32_t>(future.size())) + future + pub::encode(pub::Auth{"x"}) + sub);
  ASSERT_TRUE(wait_until([&] { return server.stats().subscribed == 1; }));
  server.publish(make_frame(9));
  std::string got;
  fine.read_until_closed(got, 1s);
  const auto msgs = messages_in(got);
  ASSERT_GE(msgs.size(), 2u);
  EXPECT_TRUE(std::holds_alternative<pub::Hello>(msgs[0]));
  EXPECT_EQ(std::get<pub::PublishedFrame>(msgs[1]).frame_id, 9);
  EXPECT_EQ(server.stats().protocol_errors, 5u);
  // Invalid frames are refused by publish(), counted, never sent.
  pub::PublishedFrame nan = make_frame(10);
  nan.p_W_m[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(server.publish(nan));
  pub::PublishedFrame rel = make_frame(11);
  rel.image_path = "x.jpg";
  EXPECT_FALSE(server.publish(rel));
  EXPECT_EQ(server.stats().frames_rejected, 2u);
}

TEST(PublishServer, FiltersReplayAndSubscriberLimit) {
  const ave::test::ScratchDir dir;
  const fs::path sock = dir / "aved.sock";
  pub::PublisherOptions o = unix_options(sock);
  o.replay_frames = 5;
  o.max_subscribers = 2;
  pub::Publisher server(o);
  for (int i = 1; i <= 8; ++i) server.publish(make_frame(i, i % 2 == 0 ? "even" : "odd"));
  // A late subscriber gets the hello, the last 5 frames (those of its devices), then new ones.
  Collector late;
  pub::SubscriberOptions lo = late.options(sock.string());
  lo.devices = std::vector<std::string>{"even"};
  pub::Subscriber even(lo);
  ASSERT_TRUE(wait_until([&] { return late.frame_count() == 3; }));  // 4, 6 and 8 of 4..8
  Collector nr;
  pub::SubscriberOptions no = nr.options(sock.string());
  no.replay = false;
  pub::Subscriber no_replay(no);
  ASSERT_TRUE(wait_until([&] { return server.stats().subscribed == 2; }));
  server.publish(make_frame(9, "odd"));
  server.publish(make_frame(10, "even"));
  ASSERT_TRUE(wait_until([&] { return late.frame_count() == 4 && nr.frame_count() == 2; }));
  {
    std::lock_guard lock(late.mutex);
    EXPECT_EQ(late.frames[0].frame_id, 4);
    EXPECT_EQ(late.frames[1].frame_id, 6);
    EXPECT_EQ(late.frames[2].frame_id, 8);
    EXPECT_EQ(late.frames[3].frame_id, 10);
  }
  {
    std::lock_guard lock(nr.mutex);
    EXPECT_EQ(nr.frames[0].frame_id, 9);
    EXPECT_EQ(nr.frames[1].frame_id, 10);
  }
  // A third connection is over the limit: told so and closed.
  RawClient third(sock);
  std::string got;
  EXPECT_TRUE(third.read_until_closed(got));
  const auto msgs = messages_in(got);
  ASSERT_EQ(msgs.size(), 1u);
  EXPECT_EQ(std::get<pub::ErrorMessage>(msgs[0]).code, "full");
  EXPECT_EQ(server.stats().connections_refused_full, 1u);
}

// Issue 14, case 3: strangers on the network who never authenticate hold only the places kept
// for that; local viewers still get in.
TEST(PublishServer, UnauthenticatedTcpConnectionsDoNotLockOutLocalViewers) {
  const ave::test::ScratchDir dir;
  const fs::path sock = dir / "aved.sock";
  pub::PublisherOptions o = unix_options(sock);
  o.tcp = pub::TcpListenOptions{};
  o.token = "correct horse battery staple";
  o.max_subscribers = 2;
  o.max_unauthenticated = 3;
  pub::Publisher server(o);
  std::vector<std::unique_ptr<RawClient>> strangers;
  for (int i = 0; i < 3; ++i) strangers.push_back(std::make_unique<RawClient>(*server.tcp_port()));
  ASSERT_TRUE(wait_until([&] { return server.stats().connections_accepted == 3; }));
  RawClient fourth(*server.tcp_port());
  std::string got;
  EXPECT_TRUE(fourth.read_until_closed(got));
  const auto msgs = messages_in(got);
  ASSERT_EQ(msgs.size(), 1u);
  EXPECT_EQ(std::get<pub::ErrorMessage>(msgs[0]).code, "full");
  // Both local places are still free.
  Collector a, b;
  pub::Subscriber first(a.options(sock.string()));
  pub::Subscriber second(b.options(sock.string()));
  ASSERT_TRUE(wait_until([&] { return server.stats().subscribed == 2; }));
  server.publish(make_frame(1));
  ASSERT_TRUE(wait_until([&] { return a.frame_count() == 1 && b.frame_count() == 1; }));
  // An authenticated TCP subscriber beyond max_subscribers is refused after its auth, not before.
  Collector c;
  pub::SubscriberOptions co = c.options("127.0.0.1:" + std::to_string(*server.tcp_port()));
  co.token = o.token;
  strangers.clear();  // their places are given back
  pub::Subscriber third(co);
  ASSERT_TRUE(wait_until([&] { return server.stats().connections_refused_full >= 2; }));
  third.stop();
  EXPECT_EQ(c.frame_count(), 0u);
  EXPECT_EQ(server.stats().subscribed, 2u);
}

TEST(PublishClient, ReconnectsAfterTheServerRestarts) {
  const ave::test::ScratchDir dir;
  const fs::path sock = dir / "aved.sock";
  Collector got;
  std::vector<pub::LinkState> states;
  std::mutex states_mutex;
  pub::SubscriberOptions so = got.options(sock.string());
  so.on_state = [&](pub::LinkState s, const std::string&) {
    std::lock_guard lock(states_mutex);
    states.push_back(s);
  };
  // The client starts first: the daemon is not up yet.
  pub::Subscriber client(so);
  ASSERT_TRUE(wait_until([&] { return client.counters().connect_failures >= 1; }));
  EXPECT_NE(client.state(), pub::LinkState::connected);
  auto server = std::make_unique<pub::Publisher>(unix_options(sock));
  ASSERT_TRUE(wait_until([&] { return server->stats().subscribed == 1; }));
  server->publish(make_frame(1));
  ASSERT_TRUE(wait_until([&] { return got.frame_count() == 1; }));
  // The daemon stops (its socket goes) and comes back on the same path.
  server.reset();
  ASSERT_TRUE(wait_until([&] { return client.counters().disconnects == 1; }));
  server = std::make_unique<pub::Publisher>(unix_options(sock));
  ASSERT_TRUE(wait_until([&] { return server->stats().subscribed == 1; }));
  server->publish(make_frame(2));
  ASSERT_TRUE(wait_until([&] { return got.frame_count() == 2; }));
  EXPECT_EQ(client.counters().connects, 2u);
  EXPECT_EQ(got.hello_count(), 2u);
  EXPECT_EQ(client.state(), pub::LinkState::connected);
  client.stop();
  EXPECT_EQ(client.state(), pub::LinkState::stopped);
  std::lock_guard lock(states_mutex);
  EXPECT_EQ(std::count(states.begin(), states.end(), pub::LinkState::connected), 2);
}

// A hand-made server that sends exactly what the test says, to one client.
class ScriptedServer {
public:
  explicit ScriptedServer(const fs::path& path) : fd_(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0)) {
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
    sockaddr_storage st{};
    std::memcpy(&st, &a, sizeof a);
    ok_ = ::bind(fd_, reinterpret_cast<const sockaddr*>(&st), sizeof a) == 0 && ::listen(fd_, 4) == 0;
  }
  ~ScriptedServer() { ::close(fd_); }
  ScriptedServer(const ScriptedServer&) = delete;
  ScriptedServer& operator=(const ScriptedServer&) = delete;
  bool ok() const { return ok_; }
  // Accepts one connection, sends `bytes`, and closes it after `linger`.
  bool serve(const std::string& bytes, std::chrono::milliseconds linger = 200ms) const {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, 5000) <= 0) return false;
    const int c = ::accept(fd_, nullptr, nullptr);
    if (c < 0) return false;
    [[maybe_unused]] const auto n = ::send(c, bytes.data(), bytes.size(), MSG_NOSIGNAL);
    std::this_thread::sleep_for(linger);
    // Read what the client sent (its subscribe) so close() ends with FIN, not a reset.
    char buf[4096];
    while (::recv(c, buf, sizeof buf, MSG_DONTWAIT) > 0) {
    }
    ::close(c);
    return true;
  }

private:
  int fd_;
  bool ok_ = false;
};

TEST(PublishClient, IgnoresUnknownMessagesAndSurvivesBadServers) {
  const ave::test::ScratchDir dir;
  const fs::path sock = dir / "fake.sock";
  ScriptedServer fake(sock);
  ASSERT_TRUE(fake.ok());
  Collector got;
  pub::SubscriberOptions so = got.options(sock.string());
  // A callback that throws is counted and does not end the stream.
  so.on_stats = [](const pub::Stats&) { throw std::runtime_error("callback failure"); };
  pub::Subscriber client(so);
  const auto raw = [](const std::string& json) { return length_prefix(static_cast<std::uint32_t>(json.size())) + json; };
  // 1: hello, a reserved "detection", a future type, stats, a frame: the frame arrives.
  ASSERT_TRUE(fake.serve(pub::encode(test_hello()) + raw(R"({"type":"detection","id":1})") +
                         raw(R"({"type":"v2_thing"})") + pub::encode(pub::Stats{}) + pub::encode(make_frame(5))));
  ASSERT_TRUE(wait_until([&] { return got.frame_count() == 1; }));
  EXPECT_EQ(client.counters().unknown_messages, 2u);
  EXPECT_EQ(client.counters().callback_errors, 1u);
  // 2: a length over 1 MiB: the client drops the connection and reconnects.
  ASSERT_TRUE(fake.serve(pub::encode(test_hello()) + length_prefix(static_cast<std::uint32_t>(pub::max_message_bytes + 1))));
  ASSERT_TRUE(wait_until([&] { return client.counters().protocol_errors == 1; }));
  // 3: a frame before any hello, 4: bad JSON, 5: another protocol version.
  ASSERT_TRUE(fake.serve(pub::encode(make_frame(6))));
  ASSERT_TRUE(wait_until([&] { return client.counters().protocol_errors == 2; }));
  ASSERT_TRUE(fake.serve(pub::encode(test_hello()) + raw("{{{")));
  ASSERT_TRUE(wait_until([&] { return client.counters().protocol_errors == 3; }));
  pub::Hello v2 = test_hello();
  v2.protocol_version = 2;
  ASSERT_TRUE(fake.serve(pub::encode(v2)));
  ASSERT_TRUE(wait_until([&] { return client.counters().protocol_errors == 4; }));
  EXPECT_NE(client.last_error().find("version"), std::string::npos) << client.last_error();
  // 6: truncated inside a message: the connection ends, and the client comes back for more.
  const std::string f7 = pub::encode(make_frame(7));
  ASSERT_TRUE(fake.serve(pub::encode(test_hello()) + f7.substr(0, f7.size() / 2)));
  ASSERT_TRUE(wait_until([&] { return client.last_error().find("inside a message") != std::string::npos; })) << client.last_error();
  ASSERT_TRUE(fake.serve(pub::encode(test_hello()) + pub::encode(make_frame(8))));
  ASSERT_TRUE(wait_until([&] { return got.frame_count() == 2; }));
  std::lock_guard lock(got.mutex);
  EXPECT_EQ(got.frames[1].frame_id, 8);
}

TEST(PublishClient, ParsesEndpoints) {
  auto e = pub::parse_endpoint("/run/aved/aved.sock");
  EXPECT_EQ(e.kind, pub::Endpoint::Kind::unix_socket);
  EXPECT_EQ(e.path, "/run/aved/aved.sock");
  e = pub::parse_endpoint("unix:aved.sock");
  EXPECT_EQ(e.kind, pub::Endpoint::Kind::unix_socket);
  EXPECT_EQ(e.path, "aved.sock");
  e = pub::parse_endpoint("wall-pc.local:7400");
  EXPECT_EQ(e.kind, pub::Endpoint::Kind::tcp);
  EXPECT_EQ(e.host, "wall-pc.local");
  EXPECT_EQ(e.port, 7400);
  EXPECT_EQ(e.to_string(), "wall-pc.local:7400");
  e = pub::parse_endpoint("[::1]:7400");
  EXPECT_EQ(e.host, "::1");
  EXPECT_EQ(e.to_string(), "[::1]:7400");
  for (const char* bad : {"", "host", "host:", ":80", "host:0", "host:65536", "host:80x", "::1:80", "unix:", "[::1:80"})
    EXPECT_THROW(pub::parse_endpoint(bad), ave::base::core::InputError) << bad;
}

// ---- the viewer's live source -----------------------------------------------------------------

TEST(LiveFrameSource, ConvertsPublishedFrames) {
  pub::PublishedFrame f = make_frame(42, "pixel-7");
  const double h = std::sqrt(0.5);
  f.q_W_C = {h, 0, h, 0};  // 90 degrees about y
  f.pose_source = "manual";
  const ave::app::scene::PosedFrame p = ave::app::scene::to_posed_frame(f);
  EXPECT_EQ(p.frame_id, 42);
  EXPECT_EQ(p.time_ns, *f.utc_ns);
  EXPECT_EQ(p.image_path, fs::path(f.image_path));
  EXPECT_EQ(p.intrinsics.width_px, 1920);
  EXPECT_EQ(p.intrinsics.height_px, 1080);
  EXPECT_EQ(p.intrinsics.fx_px, f.fx_px);
  EXPECT_EQ(p.intrinsics.fy_px, f.fy_px);
  EXPECT_EQ(p.intrinsics.cx_px, f.cx_px);
  EXPECT_EQ(p.intrinsics.cy_px, f.cy_px);
  EXPECT_EQ(p.intrinsics.k1, f.k1);
  EXPECT_EQ(p.intrinsics.k2, f.k2);
  EXPECT_EQ(p.pose.p_W_m, Eigen::Vector3d(f.p_W_m[0], f.p_W_m[1], f.p_W_m[2]));
  EXPECT_NEAR(p.pose.q_W_C.w(), h, 1e-15);
  EXPECT_EQ(p.pose.q_W_C.x(), 0.0);
  EXPECT_NEAR(p.pose.q_W_C.y(), h, 1e-15);
  EXPECT_EQ(p.pose.q_W_C.z(), 0.0);
  // (w, x, y, z) order kept: this q_W_C turns the camera's z (forward) into W's +x (east).
  const Eigen::Vector3d axis = p.pose.optical_axis_W();
  EXPECT_NEAR(axis.x(), 1.0, 1e-12);
  EXPECT_EQ(p.pose_kind, ave::app::scene::PoseKind::manual);
  ASSERT_TRUE(p.covariance);
  EXPECT_EQ((*p.covariance)[7], (*f.covariance)[7]);
  EXPECT_FALSE(p.pose_partial);
  EXPECT_EQ(p.label, "pixel-7 abcdef42.jpg");
  // Without UTC the host clock; pose sources map to kinds, unknown ones to ekf.
  f.utc_ns.reset();
  f.pose_source = "exif";
  f.pose_partial = true;
  const auto q = ave::app::scene::to_posed_frame(f);
  EXPECT_EQ(q.time_ns, f.host_ns);
  EXPECT_EQ(q.pose_kind, ave::app::scene::PoseKind::exif);
  EXPECT_TRUE(q.pose_partial);
  f.pose_source = "visual_odometry_v9";
  EXPECT_EQ(ave::app::scene::to_posed_frame(f).pose_kind, ave::app::scene::PoseKind::ekf);
  f.pose_source = "synthetic";
  EXPECT_EQ(ave::app::scene::to_posed_frame(f).pose_kind, ave::app::scene::PoseKind::synthetic);
  f.width_px = 0;
  EXPECT_THROW(ave::app::scene::to_posed_frame(f), ave::base::core::InputError);
}

ave::world::model::WorldAnchor town_anchor() {
  ave::world::model::WorldAnchor a;
  a.lat_deg = 43.7384;
  a.lon_deg = 7.4246;
  a.utm_zone = 32;
  a.northern_hemisphere = true;
  return a;
}

TEST(LiveFrameSource, PollsWhatArrivedFromTheDaemon) {
  const ave::test::ScratchDir dir;
  const fs::path sock = dir / "aved.sock";
  pub::PublisherOptions po = unix_options(sock);
  po.replay_frames = 3;
  pub::Publisher server(po);
  for (int i = 1; i <= 3; ++i) server.publish(make_frame(i));
  ave::app::scene::LiveSourceOptions lo;
  lo.endpoint = sock.string();
  lo.world = town_anchor();
  lo.capacity = 64;
  ave::app::scene::LiveFrameSource live(lo);
  EXPECT_EQ(live.describe(), "live " + sock.string());
  // The replayed frames, then new ones, in time order; nothing twice.
  std::vector<ave::app::scene::PosedFrame> seen;
  ASSERT_TRUE(wait_until([&] {
    for (auto& f : live.poll()) seen.push_back(std::move(f));
    return seen.size() == 3;
  }));
  ASSERT_TRUE(live.hello());
  EXPECT_EQ(live.hello()->world->name, "town");
  for (int i = 4; i <= 6; ++i) server.publish(make_frame(i));
  ASSERT_TRUE(wait_until([&] {
    for (auto& f : live.poll()) seen.push_back(std::move(f));
    return seen.size() == 6;
  }));
  for (std::size_t i = 0; i < seen.size(); ++i) EXPECT_EQ(seen[i].frame_id, static_cast<std::int64_t>(i) + 1);
  EXPECT_TRUE(live.poll().empty());
  // A newer pose of a frame still queued supersedes it.
  pub::PublishedFrame again = make_frame(7);
  server.publish(again);
  again.p_W_m[0] = 99;
  server.publish(again);
  ASSERT_TRUE(wait_until([&] { return live.counters().accepted == 8; }));
  const auto latest = live.poll();
  ASSERT_EQ(latest.size(), 1u);
  EXPECT_EQ(latest[0].pose.p_W_m.x(), 99);
  EXPECT_EQ(live.counters().received, 8u);
  EXPECT_EQ(live.state(), pub::LinkState::connected);
}

TEST(LiveFrameSource, RefusesFramesOfAnotherWorldAndBoundsItsQueue) {
  const ave::test::ScratchDir dir;
  const fs::path sock = dir / "aved.sock";
  pub::PublisherOptions po = unix_options(sock);
  po.hello.world = pub::WorldInfo{"elsewhere", 48.85, 2.35, 35, 31, true};
  pub::Publisher server(po);
  ave::app::scene::LiveSourceOptions lo;
  lo.endpoint = sock.string();
  lo.world = town_anchor();
  ave::app::scene::LiveFrameSource other(lo);
  ASSERT_TRUE(wait_until([&] { return server.stats().subscribed == 1; }));
  server.publish(make_frame(1));
  ASSERT_TRUE(wait_until([&] { return other.counters().other_world == 1; }));
  EXPECT_TRUE(other.poll().empty());
  // Without a world to check against they are taken; the queue keeps the newest `capacity`.
  lo.world.reset();
  lo.capacity = 10;
  ave::app::scene::LiveFrameSource any(lo);
  ASSERT_TRUE(wait_until([&] { return server.stats().subscribed == 2; }));
  for (int i = 2; i <= 31; ++i) server.publish(make_frame(i));
  ASSERT_TRUE(wait_until([&] { return any.counters().accepted == 30; }));
  const auto frames = any.poll();
  ASSERT_EQ(frames.size(), 10u);
  EXPECT_EQ(frames.front().frame_id, 22);
  EXPECT_EQ(frames.back().frame_id, 31);
  EXPECT_EQ(any.counters().queue_dropped, 20u);
  ave::app::scene::LiveSourceOptions bad;
  bad.endpoint = "nowhere";
  EXPECT_THROW(ave::app::scene::LiveFrameSource{bad}, ave::base::core::InputError);
}

TEST(LiveFrameSource, ChainedSourcesMergeInTimeOrder) {
  auto a = std::make_unique<ave::app::scene::QueueFrameSource>("store x");
  auto b = std::make_unique<ave::app::scene::QueueFrameSource>("live y");
  ave::app::scene::QueueFrameSource* pa = a.get();
  ave::app::scene::QueueFrameSource* pb = b.get();
  std::vector<std::unique_ptr<ave::app::scene::FrameSource>> v;
  v.push_back(std::move(a));
  v.push_back(std::move(b));
  ave::app::scene::ChainedFrameSource chain(std::move(v));
  EXPECT_EQ(chain.describe(), "store x + live y");
  for (const auto& [id, t, q] : {std::tuple{1, 30, pa}, {2, 10, pb}, {3, 20, pa}}) {
    ave::app::scene::PosedFrame f;
    f.frame_id = id;
    f.time_ns = t;
    q->push(f);
  }
  const auto out = chain.poll();
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].frame_id, 2);
  EXPECT_EQ(out[1].frame_id, 3);
  EXPECT_EQ(out[2].frame_id, 1);
  EXPECT_TRUE(chain.poll().empty());
}

} // namespace
