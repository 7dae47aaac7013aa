// The TCP transport over loopback: delivery in order and complete, authentication, hostile
// peers (mid-packet disconnects, garbage, slowloris), several devices, reconnects.
#include "ave/base/core/error.hpp"
#include "devices/framing/tcp_device_client.hpp"
#include "devices/framing/tcp_device_server.hpp"
#include "framing_test_util.hpp"

#include <gtest/gtest.h>

#include <condition_variable>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <thread>

#include <unistd.h>

namespace ave::devices {
namespace {

using namespace framing;
using namespace framing::test;
using namespace std::chrono_literals;

// Collects what the server's callbacks hand over (they run on the server's I/O thread).
struct Sink {
  std::mutex mu;
  std::condition_variable cv;
  std::vector<base::core::DeviceMessage> messages;
  std::vector<framing::ConnectionEvent> events;

  framing::TcpDeviceServer::MessageCallback on_message() {
    return [this](base::core::DeviceMessage&& m) {
      std::lock_guard lock(mu);
      messages.push_back(std::move(m));
      cv.notify_all();
    };
  }
  framing::TcpDeviceServer::EventCallback on_event() {
    return [this](const framing::ConnectionEvent& e) {
      std::lock_guard lock(mu);
      events.push_back(e);
      cv.notify_all();
    };
  }
  bool wait_messages(std::size_t n, std::chrono::milliseconds timeout = 10s) {
    std::unique_lock lock(mu);
    return cv.wait_for(lock, timeout, [&] { return messages.size() >= n; });
  }
  std::optional<framing::ConnectionEvent> wait_disconnect(std::size_t nth = 1, std::chrono::milliseconds timeout = 10s) {
    std::unique_lock lock(mu);
    std::optional<framing::ConnectionEvent> found;
    cv.wait_for(lock, timeout, [&] {
      std::size_t seen = 0;
      for (const auto& e : events) {
        if (e.kind == framing::ConnectionEvent::Kind::disconnected && ++seen == nth) {
          found = e;
          return true;
        }
      }
      return false;
    });
    return found;
  }
  std::size_t message_count() {
    std::lock_guard lock(mu);
    return messages.size();
  }
};

framing::TcpDeviceServerOptions loopback_options() {
  framing::TcpDeviceServerOptions o;
  o.port = 0;
  return o;
}

HelloAck expect_ack(framing::TcpDeviceClient& c, HelloStatus status) {
  auto p = c.receive(5s);
  EXPECT_TRUE(p.has_value());
  if (!p) return {};
  EXPECT_TRUE(std::holds_alternative<HelloAck>(*p));
  const auto ack = std::get<HelloAck>(*p);
  EXPECT_EQ(ack.status, status);
  return ack;
}

TEST(TcpDevice, DeliversTenThousandImuSamplesAndFramesInOrder) {
  Sink sink;
  framing::TcpDeviceServer server(loopback_options(), sink.on_message(), sink.on_event());
  ASSERT_NE(server.port(), 0);
  framing::TcpDeviceClient client("127.0.0.1", server.port());
  client.send(sample_hello("PHONE-1"));
  const auto ack = expect_ack(client, HelloStatus::accepted);
  EXPECT_EQ(ack.device_id, "PHONE-1");
  EXPECT_GT(ack.host_time_ns, 0);

  constexpr int batches = 200, per_batch = 50, frames = 20;
  std::vector<Packet> sent;
  for (int b = 0; b < batches; ++b) {
    sent.push_back(sample_imu(static_cast<std::int64_t>(b) * per_batch * 2'500'000, per_batch, b % 2 == 0));
    if (b % (batches / frames) == 0) sent.push_back(sample_frame(static_cast<std::uint64_t>(b), 100'000, true));
    if (b % 50 == 0) sent.push_back(sample_gnss(true));
    if (b % 25 == 0) sent.push_back(Heartbeat{b});
  }
  for (const auto& p : sent) client.send(p);
  // Expected messages: HELLO, then each packet's device messages.
  std::vector<base::core::DeviceMessage> expected;
  append_device_messages(Packet(sample_hello("PHONE-1")), "PHONE-1", 0, expected);
  for (auto p : sent) append_device_messages(std::move(p), "PHONE-1", 0, expected);
  ASSERT_EQ(expected.size(), 1U + batches * per_batch + frames + 4);
  ASSERT_TRUE(sink.wait_messages(expected.size(), 30s)) << sink.message_count();
  std::lock_guard lock(sink.mu);
  ASSERT_EQ(sink.messages.size(), expected.size());
  std::int64_t last_host = 0;
  std::size_t imu = 0, frame_count = 0;
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const auto& got = sink.messages[i];
    EXPECT_EQ(got.device, "PHONE-1");
    ASSERT_EQ(got.payload.index(), expected[i].payload.index()) << i;
    const std::int64_t host = base::core::host_time_ns(got.payload);
    EXPECT_GE(host, last_host);
    last_host = host;
    std::visit(
        [&](const auto& g) {
          using T = std::decay_t<decltype(g)>;
          const auto& e = std::get<T>(expected[i].payload);
          if constexpr (std::is_same_v<T, base::core::GyroSample>) {
            EXPECT_EQ(g.t.device_ns, e.t.device_ns);
            EXPECT_EQ(g.omega_B_rad_s, e.omega_B_rad_s);
            ++imu;
          } else if constexpr (std::is_same_v<T, base::core::AccelSample>) {
            EXPECT_EQ(g.f_B_m_s2, e.f_B_m_s2);
            ++imu;
          } else if constexpr (std::is_same_v<T, base::core::MagSample>) {
            EXPECT_EQ(g.m_B_uT, e.m_B_uT);
            ++imu;
          } else if constexpr (std::is_same_v<T, base::core::CameraFrame>) {
            EXPECT_EQ(g.timing.frame_id, e.timing.frame_id);
            EXPECT_EQ(g.data, e.data);
            ++frame_count;
          }
        },
        got.payload);
  }
  EXPECT_EQ(imu, 10'000U);
  EXPECT_EQ(frame_count, static_cast<std::size_t>(frames));
  const auto stats = server.connections();
  ASSERT_EQ(stats.size(), 1U);
  EXPECT_EQ(stats[0].decoder.rejected_packets(), 0U);
  EXPECT_EQ(stats[0].decoder.sequence_gaps, 0U);
  EXPECT_TRUE(stats[0].authenticated);
}

TEST(TcpDevice, NonLoopbackBindRequiresAToken) {
  Sink sink;
  framing::TcpDeviceServerOptions o;
  o.bind_address = "0.0.0.0";
  EXPECT_THROW(framing::TcpDeviceServer(o, sink.on_message()), std::invalid_argument);
  o.required_token = "short";
  EXPECT_THROW(framing::TcpDeviceServer(o, sink.on_message()), std::invalid_argument);
  o.required_token = "0123456789abcdef0123";
  framing::TcpDeviceServer server(o, sink.on_message());
  EXPECT_NE(server.port(), 0);
  o.bind_address = "not-an-address";
  EXPECT_THROW(framing::TcpDeviceServer(o, sink.on_message()), std::invalid_argument);
  EXPECT_THROW(framing::TcpDeviceServer(loopback_options(), {}), std::invalid_argument);
}

TEST(TcpDevice, WrongTokenIsRefusedRightTokenAccepted) {
  Sink sink;
  auto o = loopback_options();
  o.required_token = "correct horse battery staple";
  framing::TcpDeviceServer server(o, sink.on_message(), sink.on_event());
  {
    framing::TcpDeviceClient bad("127.0.0.1", server.port());
    Hello h = sample_hello("BAD-1");
    h.auth_token = "correct horse battery stapl3";
    bad.send(h);
    expect_ack(bad, HelloStatus::bad_token);
    try {
      bad.send(sample_imu(0, 10, false));  // may still be buffered by the kernel, or fail
    } catch (const base::core::OutputError&) {
    }
    EXPECT_FALSE(bad.receive(3s).has_value());
    EXPECT_TRUE(bad.host_closed());
    const auto e = sink.wait_disconnect(1);
    ASSERT_TRUE(e);
    EXPECT_EQ(e->reason, framing::DisconnectReason::bad_token);
  }
  {
    framing::TcpDeviceClient early("127.0.0.1", server.port());
    early.send(sample_imu(0, 3, false));  // data before the HELLO
    const auto e = sink.wait_disconnect(2);
    ASSERT_TRUE(e);
    EXPECT_EQ(e->reason, framing::DisconnectReason::not_authenticated);
  }
  EXPECT_EQ(sink.message_count(), 0U);
  framing::TcpDeviceClient good("127.0.0.1", server.port());
  Hello h = sample_hello("GOOD-1");
  h.auth_token = o.required_token;
  good.send(h);
  expect_ack(good, HelloStatus::accepted);
  good.send(sample_imu(0, 3, false));
  ASSERT_TRUE(sink.wait_messages(4));
  EXPECT_EQ(server.counters().auth_failures, 2U);
  std::lock_guard lock(sink.mu);
  EXPECT_EQ(sink.messages[0].device, "GOOD-1");
}

TEST(TcpDevice, SilentConnectionIsClosedAfterTheHelloTimeout) {
  Sink sink;
  auto o = loopback_options();
  o.required_token = "0123456789abcdef";
  o.hello_timeout = 200ms;
  framing::TcpDeviceServer server(o, sink.on_message(), sink.on_event());
  framing::TcpDeviceClient c("127.0.0.1", server.port());
  const auto t0 = std::chrono::steady_clock::now();
  const auto e = sink.wait_disconnect(1, 5s);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->reason, framing::DisconnectReason::hello_timeout);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 2s);
  EXPECT_FALSE(c.receive(2s).has_value());
  EXPECT_TRUE(c.host_closed());
}

TEST(TcpDevice, DisconnectMidPacketKeepsWhatCameBefore) {
  Sink sink;
  framing::TcpDeviceServer server(loopback_options(), sink.on_message(), sink.on_event());
  framing::TcpDeviceClient c("127.0.0.1", server.port());
  c.send(sample_hello("MID-1"));
  // Take the HELLO_ACK: closing with it unread would make the kernel send a reset, not a FIN.
  ASSERT_TRUE(c.receive(5s).has_value());
  c.send(sample_imu(0, 4, false));
  c.send(sample_gnss(false));
  const auto frame = encode_packet(sample_frame(1, 50'000, false), c.next_sequence());
  c.send_raw(std::span<const std::uint8_t>(frame).first(frame.size() / 2));
  c.close();
  const auto e = sink.wait_disconnect();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->reason, framing::DisconnectReason::peer_closed_mid_packet);
  EXPECT_EQ(e->stats.device, "MID-1");
  EXPECT_EQ(e->stats.messages_delivered, 6U);
  EXPECT_EQ(sink.message_count(), 6U);
}

TEST(TcpDevice, TwoDevicesAtOnceAndAStreamWithoutHelloIsClosedUndelivered) {
  Sink sink;
  framing::TcpDeviceServer server(loopback_options(), sink.on_message(), sink.on_event());
  framing::TcpDeviceClient a("127.0.0.1", server.port());
  framing::TcpDeviceClient b("127.0.0.1", server.port());
  framing::TcpDeviceClient anon("127.0.0.1", server.port());
  a.send(sample_hello("DEV-A"));
  b.send(sample_hello("DEV-B"));
  std::thread ta([&] {
    for (int i = 0; i < 100; ++i) a.send(sample_imu(i * 1000, 10, true));
  });
  std::thread tb([&] {
    for (int i = 0; i < 100; ++i) b.send(sample_imu(i * 1000 + 7, 10, false));
  });
  // No HELLO first: closed, and nothing of it is delivered under any id.
  try {
    for (int i = 0; i < 10; ++i) anon.send(Packet(sample_imu(i, 1, true)));
  } catch (const base::core::OutputError&) {  // the host may close before all of it is sent
  }
  ta.join();
  tb.join();
  ASSERT_TRUE(sink.wait_messages(2 + 2000));
  const auto closed = sink.wait_disconnect();
  ASSERT_TRUE(closed);
  EXPECT_EQ(closed->reason, framing::DisconnectReason::not_authenticated);
  EXPECT_EQ(closed->stats.messages_delivered, 0U);
  std::lock_guard lock(sink.mu);
  std::map<std::string, std::vector<std::int64_t>> times;
  for (const auto& m : sink.messages) {
    if (!std::holds_alternative<base::core::DeviceHello>(m.payload)) {
      times[m.device].push_back(std::visit(
          [](const auto& p) -> std::int64_t {
            if constexpr (requires { p.t; }) return p.t.device_ns;
            else return -1;
          },
          m.payload));
    }
  }
  ASSERT_EQ(times.size(), 2U);
  EXPECT_EQ(times["DEV-A"].size(), 1000U);
  EXPECT_EQ(times["DEV-B"].size(), 1000U);
  // Each device's samples arrive in the order that device sent them.
  std::vector<std::int64_t> want_a, want_b;
  for (int i = 0; i < 100; ++i) {
    for (const auto& smp : sample_imu(i * 1000, 10, true).samples) want_a.push_back(smp.device_time_ns);
    for (const auto& smp : sample_imu(i * 1000 + 7, 10, false).samples) want_b.push_back(smp.device_time_ns);
  }
  EXPECT_EQ(times["DEV-A"], want_a);
  EXPECT_EQ(times["DEV-B"], want_b);
}

TEST(TcpDevice, ReconnectOfTheSameDeviceReplacesTheOldConnection) {
  Sink sink;
  framing::TcpDeviceServer server(loopback_options(), sink.on_message(), sink.on_event());
  framing::TcpDeviceClient old_conn("127.0.0.1", server.port());
  old_conn.send(sample_hello("SAME-1"));
  expect_ack(old_conn, HelloStatus::accepted);
  old_conn.send(sample_imu(0, 2, false));
  ASSERT_TRUE(sink.wait_messages(3));
  framing::TcpDeviceClient fresh("127.0.0.1", server.port());  // the old socket is left open (a dead Wi-Fi link)
  fresh.send(sample_hello("SAME-1"));
  expect_ack(fresh, HelloStatus::accepted);
  const auto e = sink.wait_disconnect();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->reason, framing::DisconnectReason::replaced);
  fresh.send(sample_imu(100, 2, false));
  ASSERT_TRUE(sink.wait_messages(6));
  std::lock_guard lock(sink.mu);
  for (const auto& m : sink.messages) EXPECT_EQ(m.device, "SAME-1");
  EXPECT_FALSE(old_conn.receive(2s).has_value());
  EXPECT_TRUE(old_conn.host_closed());
}

TEST(TcpDevice, SlowlorisAndGarbageFloodsAreClosed) {
  Sink sink;
  auto o = loopback_options();
  o.idle_timeout = 300ms;
  o.max_garbage_bytes = 64 * 1024;
  framing::TcpDeviceServer server(o, sink.on_message(), sink.on_event());
  {
    framing::TcpDeviceClient slow("127.0.0.1", server.port());
    slow.send(sample_hello("SLOW-1"));
    const auto p = encode_packet(sample_imu(0, 10, false), 1);
    const auto t0 = std::chrono::steady_clock::now();
    try {
      for (std::size_t i = 0; i < p.size() && !sink.wait_disconnect(1, 50ms); ++i) slow.send_raw(std::span(&p[i], 1));
    } catch (const base::core::OutputError&) {
    }
    const auto e = sink.wait_disconnect(1, 5s);
    ASSERT_TRUE(e);
    EXPECT_EQ(e->reason, framing::DisconnectReason::idle_timeout);
    EXPECT_LT(std::chrono::steady_clock::now() - t0, 3s);
  }
  {
    framing::TcpDeviceClient flood("127.0.0.1", server.port());
    std::mt19937 rng(5);
    std::vector<std::uint8_t> junk(1 << 20);
    for (auto& x : junk) x = static_cast<std::uint8_t>(rng());
    try {
      flood.send_raw(junk);
    } catch (const base::core::OutputError&) {  // the server may close before all of it is sent
    }
    const auto e = sink.wait_disconnect(2, 5s);
    ASSERT_TRUE(e);
    EXPECT_EQ(e->reason, framing::DisconnectReason::garbage);
    EXPECT_LE(e->stats.decoder.bytes_skipped, 64U * 1024U + o.read_buffer_bytes);
  }
  // The server still serves well-behaved devices.
  framing::TcpDeviceClient good("127.0.0.1", server.port());
  good.send(sample_hello("GOOD-2"));
  expect_ack(good, HelloStatus::accepted);
}

TEST(TcpDevice, ServerFullAndSendToAndStop) {
  Sink sink;
  auto o = loopback_options();
  o.max_connections = 1;
  auto server = std::make_unique<framing::TcpDeviceServer>(o, sink.on_message(), sink.on_event());
  framing::TcpDeviceClient first("127.0.0.1", server->port());
  first.send(sample_hello("ONLY-1"));
  expect_ack(first, HelloStatus::accepted);
  framing::TcpDeviceClient second("127.0.0.1", server->port());
  // Told why at once (HELLO_ACK status 3), then closed.
  const auto refused = expect_ack(second, HelloStatus::server_full);
  EXPECT_NE(refused.message.find("server full"), std::string::npos) << refused.message;
  EXPECT_FALSE(second.receive(3s).has_value());
  EXPECT_TRUE(second.host_closed());
  EXPECT_EQ(server->counters().connections_refused, 1U);

  const StreamRequest rq{100, 100, 25, 1, 15, 1280, 720, 80};
  EXPECT_EQ(server->send_to("ONLY-1", rq), 1U);
  EXPECT_EQ(server->send_to("NOBODY", rq), 0U);
  const auto got = first.receive(3s);
  ASSERT_TRUE(got);
  EXPECT_EQ(std::get<StreamRequest>(*got), rq);

  server->stop();
  server->stop();  // idempotent
  EXPECT_FALSE(first.receive(3s).has_value());
  EXPECT_TRUE(first.host_closed());
  std::lock_guard lock(sink.mu);
  ASSERT_FALSE(sink.events.empty());
  EXPECT_EQ(sink.events.back().reason, framing::DisconnectReason::server_stopped);
}

TEST(TcpDevice, BlockingCallbackThrottlesWithoutLoss) {
  std::mutex mu;
  std::size_t n = 0;
  framing::TcpDeviceServer server(loopback_options(), [&](base::core::DeviceMessage&&) {
    std::this_thread::sleep_for(std::chrono::microseconds(200));  // a slow pipeline
    std::lock_guard lock(mu);
    ++n;
  });
  framing::TcpDeviceClient c("127.0.0.1", server.port());
  c.send(sample_hello("SLOWSINK"));
  for (int i = 0; i < 20; ++i) c.send(sample_frame(static_cast<std::uint64_t>(i), 400'000, false));  // 8 MB
  for (int i = 0; i < 20; ++i) c.send(sample_imu(i, 50, false));
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  for (;;) {
    {
      std::lock_guard lock(mu);
      if (n == 1 + 20 + 1000U || std::chrono::steady_clock::now() > deadline) break;
    }
    std::this_thread::sleep_for(10ms);
  }
  std::lock_guard lock(mu);
  EXPECT_EQ(n, 1 + 20 + 1000U);
}

TEST(TcpDevice, ClientReportsConnectFailures) {
  EXPECT_THROW(framing::TcpDeviceClient("no.such.host", 1), base::core::InputError);
  // A port nobody listens on (bind one, close it, connect).
  std::uint16_t port = 0;
  {
    Sink sink;
    framing::TcpDeviceServer s(loopback_options(), sink.on_message());
    port = s.port();
  }
  EXPECT_THROW(framing::TcpDeviceClient("127.0.0.1", port, 1s), base::core::InputError);
}

} // namespace
} // namespace ave::devices

namespace ave::devices {
namespace {

using namespace framing;
using namespace framing::test;
using namespace std::chrono_literals;

// A HELLO packet whose header and payload carry the given protocol versions (1 and 1: valid).
std::vector<std::uint8_t> hello_packet(const Hello& h, std::uint8_t header_version, std::uint16_t payload_version) {
  const auto valid = encode_packet(h, 0);
  std::vector<std::uint8_t> payload(valid.begin() + 20, valid.end() - 4);
  payload[0] = static_cast<std::uint8_t>(payload_version);
  payload[1] = static_cast<std::uint8_t>(payload_version >> 8);
  return frame_raw(0x01, 0, 0, payload, header_version);
}

struct RefusedHelloCase {
  const char* name;
  std::vector<std::uint8_t> bytes;
  HelloStatus status;
  DisconnectReason reason;
};

// Issue 14, cases 1 and 6: a HELLO the host will not take is answered (status 4 or 2), closed,
// and nothing of it reaches the pipeline; the server goes on serving.
TEST(TcpDevice, MalformedOrWrongVersionHellosAreAnsweredAndClosed) {
  Hello deep = sample_hello("DEEP-1");
  deep.config_json = std::string(2000, '[');
  deep.config_json = "{\"a\":" + deep.config_json + std::string(2000, ']') + "}";
  Hello bad_kind = sample_hello("KIND-1");
  bad_kind.kind = "toaster";
  const std::vector<RefusedHelloCase> cases{
      {"config nested 2000 deep", encode_packet(deep, 0), HelloStatus::malformed_hello, DisconnectReason::malformed_hello},
      {"unknown kind", encode_packet(bad_kind, 0), HelloStatus::malformed_hello, DisconnectReason::malformed_hello},
      {"header version 2", hello_packet(sample_hello("V2-1"), 2, 1), HelloStatus::unsupported_version,
       DisconnectReason::unsupported_version},
      {"payload version 2", hello_packet(sample_hello("V2-2"), 1, 2), HelloStatus::unsupported_version,
       DisconnectReason::unsupported_version},
  };
  Sink sink;
  framing::TcpDeviceServer server(loopback_options(), sink.on_message(), sink.on_event());
  std::size_t disconnects = 0;
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    framing::TcpDeviceClient client("127.0.0.1", server.port());
    client.send_raw(c.bytes);
    const auto ack = expect_ack(client, c.status);
    EXPECT_FALSE(ack.message.empty());
    EXPECT_FALSE(client.receive(3s).has_value());
    EXPECT_TRUE(client.host_closed());
    const auto e = sink.wait_disconnect(++disconnects);
    ASSERT_TRUE(e);
    EXPECT_EQ(e->reason, c.reason);
  }
  EXPECT_EQ(sink.message_count(), 0U);
  EXPECT_EQ(server.counters().hellos_rejected, cases.size());
  framing::TcpDeviceClient good("127.0.0.1", server.port());
  good.send(sample_hello("GOOD-3"));
  expect_ack(good, HelloStatus::accepted);
}

// Issue 14, case 11: an IPv6 bind address (the configuration takes one) serves as IPv4 does.
TEST(TcpDevice, ServesOnIpv6Loopback) {
  Sink sink;
  auto o = loopback_options();
  o.bind_address = "::1";
  std::unique_ptr<framing::TcpDeviceServer> server;
  try {
    server = std::make_unique<framing::TcpDeviceServer>(o, sink.on_message(), sink.on_event());
  } catch (const base::core::OutputError& e) {
    GTEST_SKIP() << "no IPv6 loopback here: " << e.what();
  }
  framing::TcpDeviceClient c("::1", server->port());
  c.send(sample_hello("V6-1"));
  expect_ack(c, HelloStatus::accepted);
  c.send(sample_imu(0, 3, false));
  ASSERT_TRUE(sink.wait_messages(4));
  const auto connections = server->connections();
  ASSERT_EQ(connections.size(), 1u);
  EXPECT_EQ(connections[0].peer.rfind("[::1]:", 0), 0u) << connections[0].peer;
  o.bind_address = "::";  // every interface, not loopback: a token is required
  EXPECT_THROW(framing::TcpDeviceServer(o, sink.on_message()), std::invalid_argument);
}

// Resident memory of this process now, in MiB.
double rss_mib() {
  std::ifstream statm("/proc/self/statm");
  std::size_t pages_total = 0, pages_resident = 0;
  statm >> pages_total >> pages_resident;
  return static_cast<double>(pages_resident) * static_cast<double>(::sysconf(_SC_PAGESIZE)) / (1 << 20);
}

// Issue 14: 16 connections each holding most of a 16 MiB frame hold about 16 x 16 MiB (the
// documented bound: one partial packet per connection), and give it back when they go.
TEST(TcpDevice, PartialFramesHoldTheirBoundAndMemoryReturnsAfter) {
  Sink sink;
  auto o = loopback_options();
  o.idle_timeout = 60s;
  framing::TcpDeviceServer server(o, sink.on_message(), sink.on_event());
  const auto frame = encode_packet(sample_frame(1, base::core::max_frame_bytes, false), 1);
  const std::span<const std::uint8_t> most = std::span<const std::uint8_t>(frame).first(frame.size() - 1024);
  const double before = rss_mib();
  double peak = before;
  {
    std::vector<std::unique_ptr<framing::TcpDeviceClient>> clients;
    for (int i = 0; i < 16; ++i) {
      clients.push_back(std::make_unique<framing::TcpDeviceClient>("127.0.0.1", server.port()));
      clients.back()->send(sample_hello("BIG-" + std::to_string(i)));
      clients.back()->send_raw(most);
    }
    // Wait until the server has read (nearly) all of it.
    const auto until = std::chrono::steady_clock::now() + 20s;
    while (std::chrono::steady_clock::now() < until) {
      std::uint64_t held = 0;
      for (const auto& c : server.connections()) held += c.decoder.bytes_received;
      if (held >= 16 * (most.size() - 2 * o.read_buffer_bytes)) break;
      std::this_thread::sleep_for(20ms);
    }
    peak = std::max(peak, rss_mib());
    for (auto& c : clients) c->close();
  }
  ASSERT_TRUE(sink.wait_disconnect(16, 20s));
  std::this_thread::sleep_for(200ms);
  const double after = rss_mib();
  std::printf("RSS: %.0f MiB before, %.0f MiB with 16 partial frames, %.0f MiB after they closed\n", before, peak, after);
#if defined(__SANITIZE_ADDRESS__)
#define AVE_UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define AVE_UNDER_ASAN 1
#endif
#endif
#ifdef AVE_UNDER_ASAN
  // ASan's allocator keeps freed memory in quarantine and pads every block: RSS says nothing here.
  std::printf("(memory bounds checked in the release build only)\n");
#else
  EXPECT_LT(peak - before, 16 * 17 + 64) << "more than one partial packet per connection is held";
  EXPECT_LT(after - before, 48) << "memory did not return after the connections closed";
#endif
  EXPECT_EQ(sink.message_count(), 16u);  // the HELLOs; no partial frame is delivered
}

// Issue 14, case 5: a slot needs a HELLO in time and data after it; heartbeats alone do not keep it.
TEST(TcpDevice, SlotsNeedAHelloInTimeAndDataAfterIt) {
  Sink sink;
  auto o = loopback_options();
  o.hello_timeout = 200ms;  // no token: the deadline holds all the same
  o.data_timeout = 400ms;
  framing::TcpDeviceServer server(o, sink.on_message(), sink.on_event());
  framing::TcpDeviceClient silent("127.0.0.1", server.port());
  const auto first = sink.wait_disconnect(1, 5s);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->reason, framing::DisconnectReason::hello_timeout);

  framing::TcpDeviceClient idler("127.0.0.1", server.port());
  idler.send(sample_hello("IDLE-1"));
  expect_ack(idler, HelloStatus::accepted);
  const auto t0 = std::chrono::steady_clock::now();
  std::optional<framing::ConnectionEvent> second;
  try {
    while (!(second = sink.wait_disconnect(2, 100ms)) && std::chrono::steady_clock::now() - t0 < 5s)
      idler.send(Heartbeat{1});
  } catch (const base::core::OutputError&) {  // closed while sending
  }
  second = sink.wait_disconnect(2, 5s);
  ASSERT_TRUE(second);
  EXPECT_EQ(second->reason, framing::DisconnectReason::no_data);
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 400ms);
}

// Issue 14, case 2: the host tells a device it has no slot for (status 3) instead of taking its
// data into nowhere.
TEST(TcpDevice, ADeviceTheAdmitCallbackRefusesIsToldAndClosed) {
  Sink sink;
  std::vector<std::string> asked;
  framing::TcpDeviceServer server(loopback_options(), sink.on_message(), sink.on_event(), [&](const std::string& device) {
    asked.push_back(device);
    return device != "FULL-1";
  });
  framing::TcpDeviceClient refused("127.0.0.1", server.port());
  refused.send(sample_hello("FULL-1"));
  expect_ack(refused, HelloStatus::server_full);
  const auto e = sink.wait_disconnect();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->reason, framing::DisconnectReason::refused_device);
  framing::TcpDeviceClient taken("127.0.0.1", server.port());
  taken.send(sample_hello("ROOM-1"));
  expect_ack(taken, HelloStatus::accepted);
  taken.send(sample_imu(0, 2, false));
  ASSERT_TRUE(sink.wait_messages(3));
  std::lock_guard lock(sink.mu);
  for (const auto& m : sink.messages) EXPECT_EQ(m.device, "ROOM-1");
  EXPECT_EQ(asked, (std::vector<std::string>{"FULL-1", "ROOM-1"}));
}

} // namespace
} // namespace ave::devices
