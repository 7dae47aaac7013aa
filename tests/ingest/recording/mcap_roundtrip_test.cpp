// Writer -> reader round trips (indexed and linear paths, file and log-time order), determinism,
// and the reference TypeScript reader (@mcap/core) accepting what AVE writes.
#include "recording_test_util.hpp"

#include "test_support.hpp"

#include "ave/base/core/error.hpp"

#include <gtest/gtest.h>

#include <algorithm>

namespace ave::ingest::recording {
namespace {

using test::read_all;
using test::write_sample;

void expect_same(const std::vector<Message>& a, const std::vector<Message>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].channel_id, b[i].channel_id) << i;
    ASSERT_EQ(a[i].sequence, b[i].sequence) << i;
    ASSERT_EQ(a[i].log_time, b[i].log_time) << i;
    ASSERT_EQ(a[i].publish_time, b[i].publish_time) << i;
    ASSERT_EQ(a[i].data, b[i].data) << i;
  }
}

McapWriterOptions small_chunks(Compression c) {
  McapWriterOptions o;
  o.compression = c;
  o.chunk_size_bytes = 2048;
  o.fsync_on_close = false;
  return o;
}

class McapRoundTrip : public ::testing::TestWithParam<Compression> {};

TEST_P(McapRoundTrip, IndexedAndLinearGiveWhatWasWrittenInFileOrder) {
  ave::test::ScratchDir dir;
  const auto file = dir / "log.mcap";
  const auto w = write_sample(file, small_chunks(GetParam()), 600);
  McapReader r(file);
  EXPECT_TRUE(r.indexed());
  EXPECT_TRUE(r.summary().summary_intact);
  EXPECT_GT(r.summary().chunks.size(), 5U);
  EXPECT_EQ(r.summary().statistics.message_count, 600U);
  EXPECT_EQ(r.summary().channels.size(), 3U);
  for (const auto& c : r.summary().chunks) EXPECT_EQ(c.compression, compression_name(GetParam()));
  expect_same(read_all(file), w.messages);
  McapReaderOptions lin;
  lin.path = ReadPath::linear;
  expect_same(read_all(file, lin), w.messages);
  McapReaderOptions idx;
  idx.path = ReadPath::indexed;
  expect_same(read_all(file, idx), w.messages);

  // A full linear scan agrees with the summary.
  const McapSummary s = r.scan();
  EXPECT_EQ(s.statistics.message_count, 600U);
  EXPECT_EQ(s.chunks.size(), r.summary().chunks.size());
  EXPECT_FALSE(s.truncation.has_value());
}

TEST_P(McapRoundTrip, LogTimeOrderIsAStableSort) {
  ave::test::ScratchDir dir;
  const auto file = dir / "log.mcap";
  auto w = write_sample(file, small_chunks(GetParam()), 400);
  std::stable_sort(w.messages.begin(), w.messages.end(),
                   [](const Message& a, const Message& b) { return a.log_time < b.log_time; });
  for (const ReadPath path : {ReadPath::indexed, ReadPath::linear}) {
    McapReaderOptions o;
    o.order = ReadOrder::log_time;
    o.path = path;
    expect_same(read_all(file, o), w.messages);
  }
}

TEST_P(McapRoundTrip, SameMessagesGiveIdenticalBytes) {
  ave::test::ScratchDir dir;
  write_sample(dir / "a.mcap", small_chunks(GetParam()), 300);
  write_sample(dir / "b.mcap", small_chunks(GetParam()), 300);
  const auto a = test::read_bytes(dir / "a.mcap");
  EXPECT_GT(a.size(), 1000U);
  EXPECT_EQ(a, test::read_bytes(dir / "b.mcap"));
}

TEST_P(McapRoundTrip, ReferenceReaderAcceptsTheFile) {
  ave::test::ScratchDir dir;
  const auto file = dir / "log.mcap";
  const auto w = write_sample(file, small_chunks(GetParam()), 500);
  std::string skip;
  const auto v = test::validate_with_mcap_core(file, skip);
  if (!v) GTEST_SKIP() << skip;
  ASSERT_EQ(v->exit_code, 0) << v->raw;
  const auto& j = v->result;
  ASSERT_TRUE(j.value("ok", false)) << v->raw;
  McapReader r(file);
  EXPECT_EQ(j["messageCount"].get<std::uint64_t>(), 500U);
  EXPECT_EQ(j["stream"]["messageCount"].get<std::uint64_t>(), 500U);
  EXPECT_EQ(j["chunkCount"].get<std::size_t>(), r.summary().chunks.size());
  EXPECT_EQ(j["startTime"].get<std::string>(), std::to_string(r.summary().statistics.message_start_time));
  EXPECT_EQ(j["endTime"].get<std::string>(), std::to_string(r.summary().statistics.message_end_time));
  EXPECT_TRUE(j["dataSectionCrcChecked"].get<bool>());
  EXPECT_EQ(j["compression"], nlohmann::json::array({std::string(compression_name(GetParam()))}));
  for (const auto& [id, ch] : r.summary().channels)
    EXPECT_EQ(j["messageCounts"][ch.topic].get<std::uint64_t>(), r.summary().statistics.channel_message_counts.at(id))
        << ch.topic;
  EXPECT_EQ(j["header"]["library"], r.summary().header.library);
}

INSTANTIATE_TEST_SUITE_P(Compressions, McapRoundTrip,
                         ::testing::Values(Compression::none, Compression::zstd, Compression::lz4),
                         test::compression_test_name);

TEST(McapWriter, MetadataIsIndexedAndReadBothWays) {
  ave::test::ScratchDir dir;
  const auto file = dir / "m.mcap";
  {
    McapWriter w(file, small_chunks(Compression::zstd));
    const auto c = w.add_channel(0, "/x", "raw");
    const std::vector<std::uint8_t> d = {1, 2, 3};
    w.write(c, 5, 5, d);
    w.add_metadata(Metadata{"session", {{"label", "walk"}, {"rig", "r1"}}});
    w.write(c, 6, 6, d);
    w.close();
  }
  McapReader r(file);
  ASSERT_EQ(r.summary().metadata_indexes.size(), 1U);
  const auto md = r.metadata();
  ASSERT_EQ(md.size(), 1U);
  EXPECT_EQ(md[0].name, "session");
  EXPECT_EQ(md[0].metadata.at("label"), "walk");
  EXPECT_EQ(r.summary().chunks.size(), 2U);  // metadata closed the first chunk
  McapReaderOptions lin;
  lin.path = ReadPath::linear;
  McapReader l(file, lin);
  while (l.next()) {
  }
  ASSERT_EQ(l.metadata().size(), 1U);
  EXPECT_EQ(l.metadata()[0].metadata.at("rig"), "r1");
  std::string skip;
  const auto v = test::validate_with_mcap_core(file, skip);
  if (!v) GTEST_SKIP() << skip;
  EXPECT_EQ(v->exit_code, 0) << v->raw;
  EXPECT_EQ(v->result["metadataCount"], 1);
}

TEST(McapWriter, DurationBoundClosesChunks) {
  ave::test::ScratchDir dir;
  const auto file = dir / "d.mcap";
  McapWriterOptions o = small_chunks(Compression::lz4);
  o.chunk_size_bytes = 1 << 20;
  o.max_chunk_duration_ns = 1'000'000'000;  // 1 s
  {
    McapWriter w(file, o);
    const auto c = w.add_channel(0, "/x", "raw");
    const std::vector<std::uint8_t> d = {1};
    for (int i = 0; i < 100; ++i) w.write(c, static_cast<std::uint64_t>(i) * 100'000'000ULL, 0, d);  // 10 Hz, 10 s
    w.close();
  }
  McapReader r(file);
  ASSERT_EQ(r.summary().chunks.size(), 10U);
  for (const auto& c : r.summary().chunks) EXPECT_LE(c.message_end_time - c.message_start_time, 1'000'000'000U);
}

TEST(McapWriter, RejectsUnknownChannelsAndBadOptions) {
  ave::test::ScratchDir dir;
  McapWriterOptions o;
  o.chunk_size_bytes = 0;
  EXPECT_THROW(McapWriter(dir / "x.mcap", o), std::invalid_argument);
  McapWriter w(dir / "y.mcap");
  EXPECT_THROW(w.write(3, 0, 0, {}), std::invalid_argument);
  EXPECT_THROW(w.add_channel(9, "/t", "json"), std::invalid_argument);
  EXPECT_THROW(McapWriter(dir / "no" / "such" / "dir.mcap"), base::core::OutputError);
}

} // namespace
} // namespace ave::ingest::recording
