// Damage at every byte position of a stream of packets — a flipped byte, a dropped byte, an
// inserted byte — never crashes the decoder and costs exactly the damaged packet: every other
// packet comes out whole, in order.
#include "framing_test_util.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace ave::devices::framing {
namespace {

using namespace test;

struct Stream {
  std::vector<Packet> packets;
  std::vector<std::uint8_t> bytes;
  std::vector<std::size_t> starts;  // byte offset of each packet, plus the end
};

Stream make_stream() {
  Stream s;
  s.packets = {sample_hello(),        sample_imu(0, 4, false), sample_gnss(true), sample_imu(100, 3, true),
               sample_frame(2, 150, true), Heartbeat{77},       sample_gnss(false), sample_imu(200, 2, false),
               HelloAck{},            sample_frame(3, 90, false)};
  Encoder enc;
  for (const auto& p : s.packets) {
    s.starts.push_back(s.bytes.size());
    enc.encode(p, s.bytes);
  }
  s.starts.push_back(s.bytes.size());
  return s;
}

std::size_t packet_at(const Stream& s, std::size_t byte) {
  std::size_t k = 0;
  while (s.starts[k + 1] <= byte) ++k;
  return k;
}

// Decodes `bytes` in chunks of varying size; checks the result is the stream without `lost`.
void expect_all_but(const Stream& s, const std::vector<std::uint8_t>& bytes, std::optional<std::size_t> lost,
                    const std::string& what, std::uint32_t chunk_seed) {
  StreamDecoder d("t:corrupt", 4096);
  std::mt19937 rng(chunk_seed);
  std::vector<DecodedPacket> got;
  for (std::size_t off = 0; off < bytes.size();) {
    const std::size_t n = std::min<std::size_t>(1 + rng() % 97, bytes.size() - off);
    d.push(std::span<const std::uint8_t>(bytes).subspan(off, n), static_cast<std::int64_t>(off));
    off += n;
    while (auto p = d.pop_packet()) got.push_back(std::move(*p));
  }
  std::vector<Packet> expected;
  for (std::size_t k = 0; k < s.packets.size(); ++k) {
    if (!lost || k != *lost) expected.push_back(s.packets[k]);
  }
  ASSERT_EQ(got.size(), expected.size()) << what;
  for (std::size_t i = 0; i < expected.size(); ++i) ASSERT_EQ(got[i].packet, expected[i]) << what << " #" << i;
  EXPECT_LE(d.counters().sequence_gaps, 1U) << what;
  EXPECT_LE(d.buffer_capacity(), d.max_buffer_bytes());
}

TEST(FramingCorruption, FlipAnyByteLosesOnlyThatPacket) {
  const Stream s = make_stream();
  for (std::size_t i = 0; i < s.bytes.size(); ++i) {
    for (const int mask : {0x01, 0x80, 0xFF}) {
      auto b = s.bytes;
      b[i] = static_cast<std::uint8_t>(b[i] ^ mask);
      expect_all_but(s, b, packet_at(s, i), "flip " + std::to_string(mask) + " at " + std::to_string(i),
                     static_cast<std::uint32_t>(i));
    }
  }
}

TEST(FramingCorruption, DropAnyByteLosesOnlyThatPacket) {
  const Stream s = make_stream();
  for (std::size_t i = 0; i < s.bytes.size(); ++i) {
    auto b = s.bytes;
    b.erase(b.begin() + static_cast<std::ptrdiff_t>(i));
    expect_all_but(s, b, packet_at(s, i), "drop at " + std::to_string(i), static_cast<std::uint32_t>(i));
  }
}

TEST(FramingCorruption, InsertAnyByteLosesOnlyThatPacket) {
  const Stream s = make_stream();
  for (std::size_t i = 0; i <= s.bytes.size(); ++i) {
    for (const int v : {0x00, 0x41}) {  // 0x41: the first magic byte, the nastiest
      auto b = s.bytes;
      b.insert(b.begin() + static_cast<std::ptrdiff_t>(i), static_cast<std::uint8_t>(v));
      // Inserted at a packet boundary the byte is garbage between packets and nothing is lost;
      // so is a byte inserted into a run of equal bytes that starts at a boundary ("A" + "AVEP"), or one that ends at a boundary.
      bool boundary = false;
      for (const std::size_t j : s.starts) {
        if (j <= i && std::all_of(s.bytes.begin() + static_cast<std::ptrdiff_t>(j), s.bytes.begin() + static_cast<std::ptrdiff_t>(i),
                                  [&](std::uint8_t x) { return x == v; })) {
          boundary = true;
        }
        if (j >= i && std::all_of(s.bytes.begin() + static_cast<std::ptrdiff_t>(i), s.bytes.begin() + static_cast<std::ptrdiff_t>(j),
                                  [&](std::uint8_t x) { return x == v; })) {
          boundary = true;
        }
      }
      expect_all_but(s, b, boundary ? std::nullopt : std::optional<std::size_t>(packet_at(s, i)),
                     "insert " + std::to_string(v) + " at " + std::to_string(i), static_cast<std::uint32_t>(i));
    }
  }
}

TEST(FramingCorruption, GarbageBetweenPacketsNeverCostsAPacket) {
  const Stream s = make_stream();
  std::mt19937 rng(1234);
  std::vector<std::uint8_t> bytes;
  std::size_t garbage = 0;
  for (int round = 0; round < 50; ++round) {
    const std::size_t n = rng() % 3000;
    for (std::size_t i = 0; i < n; ++i) {
      // Mostly random, with runs of magic prefixes and whole fake headers mixed in.
      const auto r = rng() % 10;
      if (r == 0) bytes.insert(bytes.end(), packet_magic.begin(), packet_magic.end());
      else if (r == 1) bytes.insert(bytes.end(), packet_magic.begin(), packet_magic.begin() + 3);
      else bytes.push_back(static_cast<std::uint8_t>(rng()));
    }
    garbage += n;
    bytes.insert(bytes.end(), s.bytes.begin(), s.bytes.end());
  }
  StreamDecoder d("t:garbage", 4096);
  std::vector<DecodedPacket> got;
  for (std::size_t off = 0; off < bytes.size(); off += 1000) {
    d.push(std::span<const std::uint8_t>(bytes).subspan(off, std::min<std::size_t>(1000, bytes.size() - off)), 0);
    while (auto p = d.pop_packet()) got.push_back(std::move(*p));
  }
  ASSERT_EQ(got.size(), 50 * s.packets.size());
  for (std::size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i].packet, s.packets[i % s.packets.size()]) << i;
  EXPECT_GT(d.counters().bytes_skipped, garbage);  // the fake magics were skipped too
  EXPECT_LE(d.buffer_capacity(), d.max_buffer_bytes());
}

TEST(FramingCorruption, AcceptedPacketsSurviveLaterDamage) {
  const Stream s = make_stream();
  StreamDecoder d("t:later", 4096);
  d.push(std::span<const std::uint8_t>(s.bytes).first(s.starts[5]), 0);
  // The rest arrives mangled beyond repair, then the connection ends mid-packet.
  std::vector<std::uint8_t> junk(s.bytes.begin() + static_cast<std::ptrdiff_t>(s.starts[5]), s.bytes.end());
  for (std::size_t i = 0; i < junk.size(); i += 3) junk[i] ^= 0x5A;
  d.push(junk, 1);
  d.push(std::span<const std::uint8_t>(s.bytes).first(30), 2);
  std::vector<DecodedPacket> got;
  while (auto p = d.pop_packet()) got.push_back(std::move(*p));
  ASSERT_EQ(got.size(), 5U);
  for (std::size_t i = 0; i < 5; ++i) EXPECT_EQ(got[i].packet, s.packets[i]);
  EXPECT_GT(d.buffered_bytes(), 0U);  // the cut-off HELLO waits, harmlessly
}

} // namespace
} // namespace ave::devices::framing
