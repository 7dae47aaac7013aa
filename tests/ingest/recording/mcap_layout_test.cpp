// Byte-level checks of what McapWriter writes against the MCAP specification's record tables: a
// minimal file is built here by hand, field by field, and must equal the writer's output exactly.
#include "recording_test_util.hpp"

#include "ingest/recording/mcap_writer.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace ave::ingest::recording {
namespace {

// Bitwise CRC-32 (IEEE, reflected 0xEDB88320) from its definition: an oracle independent of the
// zlib crc32 the library uses.
std::uint32_t bit_crc(const std::vector<std::uint8_t>& v, std::size_t from, std::size_t to) {
  std::uint32_t c = 0xFFFFFFFFU;
  for (std::size_t i = from; i < to; ++i) {
    c ^= v[i];
    for (int k = 0; k < 8; ++k) c = (c & 1U) ? (c >> 1) ^ 0xEDB88320U : c >> 1;
  }
  return ~c;
}

struct Bytes {
  std::vector<std::uint8_t> b;
  void u8(unsigned v) { b.push_back(static_cast<std::uint8_t>(v)); }
  void le(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) b.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void str(const std::string& s) {
    le(s.size(), 4);
    b.insert(b.end(), s.begin(), s.end());
  }
  void append(const Bytes& o) { b.insert(b.end(), o.b.begin(), o.b.end()); }
  void record(unsigned op, const Bytes& content) {
    u8(op);
    le(content.b.size(), 8);
    append(content);
  }
  std::size_t size() const { return b.size(); }
};

TEST(McapLayout, Crc32CheckValue) {
  const std::string s = "123456789";
  const std::vector<std::uint8_t> v(s.begin(), s.end());
  EXPECT_EQ(bit_crc(v, 0, v.size()), 0xCBF43926U);  // the standard CRC-32 check value
}

TEST(McapLayout, MinimalFileMatchesHandBuiltBytes) {
  ave::test::ScratchDir dir;
  McapWriterOptions o;
  o.compression = Compression::none;
  o.library = "ave-test";
  o.fsync_on_close = false;
  {
    McapWriter w(dir / "min.mcap", o);
    const auto s = w.add_schema("S", "jsonschema", "{}");
    ASSERT_EQ(s, 1);
    const auto c = w.add_channel(s, "/t", "json", {{"a", "b"}});
    ASSERT_EQ(c, 0);
    const std::string data = "{}";
    w.write(c, 10, 20, std::span(reinterpret_cast<const std::uint8_t*>(data.data()), data.size()));
    w.close();
  }
  const auto actual = test::read_bytes(dir / "min.mcap");

  Bytes f;
  const std::uint8_t magic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
  f.b.assign(magic, magic + 8);
  Bytes header;
  header.str("");
  header.str("ave-test");
  f.record(0x01, header);

  Bytes schema;
  schema.le(1, 2);
  schema.str("S");
  schema.str("jsonschema");
  schema.le(2, 4);
  schema.b.push_back('{');
  schema.b.push_back('}');
  Bytes channel;
  channel.le(0, 2);
  channel.le(1, 2);
  channel.str("/t");
  channel.str("json");
  Bytes map;
  map.str("a");
  map.str("b");
  channel.le(map.size(), 4);
  channel.append(map);
  Bytes message;
  message.le(0, 2);
  message.le(0, 4);   // sequence
  message.le(10, 8);  // log time
  message.le(20, 8);  // publish time
  message.b.push_back('{');
  message.b.push_back('}');
  Bytes records;
  records.record(0x03, schema);
  records.record(0x04, channel);
  const std::size_t message_offset_in_chunk = records.size();
  records.record(0x05, message);

  Bytes chunk;
  chunk.le(10, 8);
  chunk.le(10, 8);
  chunk.le(records.size(), 8);
  chunk.le(bit_crc(records.b, 0, records.size()), 4);
  chunk.str("");
  chunk.le(records.size(), 8);
  chunk.append(records);
  const std::size_t chunk_offset = f.size();
  f.record(0x06, chunk);
  const std::size_t chunk_length = f.size() - chunk_offset;
  Bytes mi;
  mi.le(0, 2);
  mi.le(16, 4);
  mi.le(10, 8);
  mi.le(message_offset_in_chunk, 8);
  const std::size_t mi_offset = f.size();
  f.record(0x07, mi);
  const std::size_t mi_length = f.size() - mi_offset;
  Bytes data_end;
  data_end.le(bit_crc(f.b, 0, f.size()), 4);
  f.record(0x0f, data_end);

  const std::size_t summary_start = f.size();
  f.record(0x03, schema);
  const std::size_t channel_start = f.size();
  f.record(0x04, channel);
  const std::size_t stats_start = f.size();
  Bytes stats;
  stats.le(1, 8);
  stats.le(1, 2);
  stats.le(1, 4);
  stats.le(0, 4);
  stats.le(0, 4);
  stats.le(1, 4);
  stats.le(10, 8);
  stats.le(10, 8);
  stats.le(10, 4);
  stats.le(0, 2);
  stats.le(1, 8);
  f.record(0x0b, stats);
  const std::size_t ci_start = f.size();
  Bytes ci;
  ci.le(10, 8);
  ci.le(10, 8);
  ci.le(chunk_offset, 8);
  ci.le(chunk_length, 8);
  ci.le(10, 4);
  ci.le(0, 2);
  ci.le(mi_offset, 8);
  ci.le(mi_length, 8);
  ci.str("");
  ci.le(records.size(), 8);
  ci.le(records.size(), 8);
  f.record(0x08, ci);
  const std::size_t summary_offset_start = f.size();
  const auto group = [&](unsigned op, std::size_t start, std::size_t len) {
    Bytes so;
    so.u8(op);
    so.le(start, 8);
    so.le(len, 8);
    f.record(0x0e, so);
  };
  group(0x03, summary_start, channel_start - summary_start);
  group(0x04, channel_start, stats_start - channel_start);
  group(0x0b, stats_start, ci_start - stats_start);
  group(0x08, ci_start, summary_offset_start - ci_start);
  f.u8(0x02);
  f.le(20, 8);
  f.le(summary_start, 8);
  f.le(summary_offset_start, 8);
  f.le(bit_crc(f.b, summary_start, f.size()), 4);
  f.b.insert(f.b.end(), magic, magic + 8);

  ASSERT_EQ(actual.size(), f.size());
  for (std::size_t i = 0; i < f.size(); ++i) ASSERT_EQ(actual[i], f.b[i]) << "first difference at byte " << i;
}

TEST(McapLayout, HeaderNamesAveVersionAndEmptyProfile) {
  ave::test::ScratchDir dir;
  McapWriterOptions o;
  o.fsync_on_close = false;
  { McapWriter w(dir / "h.mcap", o); }
  McapReader r(dir / "h.mcap");
  EXPECT_EQ(r.summary().header.profile, "");
  EXPECT_EQ(r.summary().header.library.rfind("ave ", 0), 0U) << r.summary().header.library;
  EXPECT_TRUE(r.summary().summary_intact);
  EXPECT_EQ(r.summary().statistics.message_count, 0U);
  EXPECT_FALSE(r.next().has_value());
}

} // namespace
} // namespace ave::ingest::recording
