// Crashes, truncation, corruption and full disks: what a replay log must survive.
#include "recording_test_util.hpp"

#include "ingest/recording/recover.hpp"
#include "test_support.hpp"

#include "ave/base/core/error.hpp"

#include <gtest/gtest.h>

#include <csignal>
#include <cstdlib>
#include <fcntl.h>
#include <random>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

namespace ave::ingest::recording {
namespace {

using test::read_all;
using test::read_bytes;
using test::write_bytes;
using test::write_sample;

McapWriterOptions opts(Compression c, std::size_t chunk = 2048) {
  McapWriterOptions o;
  o.compression = c;
  o.chunk_size_bytes = chunk;
  o.fsync_on_close = false;
  return o;
}

std::vector<std::uint8_t> payload(std::uint64_t i) {
  std::string s = "{\"i\":" + std::to_string(i) + ",\"pad\":\"" + std::string(i % 97, 'p') + "\"}";
  return {s.begin(), s.end()};
}

// Child: writes messages i = 0, 1, ... (payload(i), log time i) to `file` forever, reporting the
// number of messages in committed chunks on `report_fd` each time a chunk completes. With
// `stop_after` > 0 it stops after that many committed chunks, holding an open chunk, and waits.
[[noreturn]] void child_writer(const std::filesystem::path& file, int report_fd, int stop_after, Compression c) {
  try {
    McapWriterOptions o = opts(c, 4096);
    o.fsync_each_chunk = false;
    McapWriter w(file, o);
    const auto s = w.add_schema("x", "jsonschema", "{}");
    const auto ch = w.add_channel(s, "/x", "json");
    std::uint64_t last_chunks = 0;
    for (std::uint64_t i = 0;; ++i) {
      const auto p = payload(i);
      w.write(ch, i, i, p);
      const auto pr = w.progress();
      if (pr.chunks_committed != last_chunks) {
        last_chunks = pr.chunks_committed;
        const std::uint64_t n = pr.messages_committed;
        if (::write(report_fd, &n, sizeof n) != static_cast<ssize_t>(sizeof n)) _exit(3);
        if (stop_after > 0 && static_cast<int>(last_chunks) == stop_after) {
          // Some messages in the open (memory-only) chunk, then wait to be killed.
          for (std::uint64_t k = 1; k <= 5; ++k) w.write(ch, i + k, i + k, payload(i + k));
          for (;;) ::pause();
        }
      }
    }
  } catch (...) {
    _exit(4);
  }
}

struct Killed {
  std::uint64_t committed = 0;  // messages in chunks the child reported complete
};

Killed run_and_kill(const std::filesystem::path& file, int stop_after, int reports_before_kill, Compression c) {
  int fds[2];
  if (::pipe(fds) != 0) throw std::runtime_error("pipe");
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    child_writer(file, fds[1], stop_after, c);
  }
  ::close(fds[1]);
  Killed k;
  std::uint64_t n = 0;
  for (int i = 0; i < reports_before_kill && ::read(fds[0], &n, sizeof n) == static_cast<ssize_t>(sizeof n); ++i)
    k.committed = n;
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  // Reports the child managed to send before dying count as committed too.
  while (::read(fds[0], &n, sizeof n) == static_cast<ssize_t>(sizeof n)) k.committed = n;
  ::close(fds[0]);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  return k;
}

void expect_prefix(const std::vector<Message>& msgs, std::uint64_t n) {
  ASSERT_EQ(msgs.size(), n);
  for (std::uint64_t i = 0; i < n; ++i) {
    ASSERT_EQ(msgs[i].log_time, i);
    ASSERT_EQ(msgs[i].data, payload(i)) << i;
  }
}

void expect_reference_accepts(const std::filesystem::path& file, std::uint64_t messages) {
  std::string skip;
  const auto v = test::validate_with_mcap_core(file, skip);
  if (!v) {
    std::printf("[ reference reader skipped: %s ]\n", skip.c_str());
    return;
  }
  ASSERT_EQ(v->exit_code, 0) << v->raw;
  EXPECT_EQ(v->result["messageCount"].get<std::uint64_t>(), messages);
}

class Kill9 : public ::testing::TestWithParam<Compression> {};

TEST_P(Kill9, CompletedChunksSurviveAndRecoverMakesAValidFile) {
  ave::test::ScratchDir dir;
  const auto file = dir / "crash.mcap";
  const Killed k = run_and_kill(file, 6, 6, GetParam());
  ASSERT_GT(k.committed, 0U);

  McapReader r(file);  // no footer: the linear path
  EXPECT_FALSE(r.summary().summary_intact);
  EXPECT_FALSE(r.indexed());
  std::vector<Message> got;
  try {
    while (auto m = r.next()) got.push_back(std::move(*m));
    ADD_FAILURE() << "a log without DataEnd must end in InputError (strict mode)";
  } catch (const base::core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("crash.mcap"), std::string::npos) << e.what();
  }
  expect_prefix(got, k.committed);

  McapReaderOptions tol;
  tol.tolerate_truncation = true;
  McapReader t(file, tol);
  std::vector<Message> got2;
  while (auto m = t.next()) got2.push_back(std::move(*m));
  expect_prefix(got2, k.committed);
  ASSERT_TRUE(t.truncation().has_value());

  const auto fixed = dir / "fixed.mcap";
  const RecoveryReport rep = recover(file, fixed);
  EXPECT_EQ(rep.messages_kept, k.committed);
  EXPECT_EQ(rep.chunks_kept, 6U);
  EXPECT_EQ(rep.bytes_cut, 0U);  // chunks are written whole: nothing torn
  expect_prefix(read_all(fixed), k.committed);
  McapReader f(fixed);
  EXPECT_TRUE(f.summary().summary_intact);
  expect_reference_accepts(fixed, k.committed);
}

TEST_P(Kill9, KilledWhileWritingKeepsEveryReportedChunk) {
  ave::test::ScratchDir dir;
  const auto file = dir / "crash.mcap";
  const Killed k = run_and_kill(file, 0, 40, GetParam());  // killed while still writing
  const auto fixed = dir / "fixed.mcap";
  const RecoveryReport rep = recover(file, fixed);
  EXPECT_GE(rep.messages_kept, k.committed);
  const auto msgs = read_all(fixed);
  expect_prefix(msgs, rep.messages_kept);
  expect_reference_accepts(fixed, rep.messages_kept);
}

INSTANTIATE_TEST_SUITE_P(Compressions, Kill9, ::testing::Values(Compression::none, Compression::zstd, Compression::lz4),
                         test::compression_test_name);

TEST(McapRecover, TornLastChunkIsCutAndCounted) {
  ave::test::ScratchDir dir;
  const auto file = dir / "full.mcap";
  // Uncompressed: a torn zstd or lz4 chunk of one block decodes to nothing, so nothing is counted.
  const auto w = write_sample(file, opts(Compression::none, 4096), 800);
  McapReader r(file);
  const auto& chunks = r.summary().chunks;
  ASSERT_GE(chunks.size(), 4U);
  const ChunkIndex& last = chunks.back();
  // Keep everything before the last chunk and 80 % of it.
  auto bytes = read_bytes(file);
  bytes.resize(last.chunk_start_offset + last.chunk_length * 8 / 10);
  const auto torn = dir / "torn.mcap";
  write_bytes(torn, bytes);
  std::uint64_t before_last = 0;
  {
    McapReader full(file, McapReaderOptions{});
    const auto scan = full.scan();
    before_last = scan.statistics.message_count;
  }
  const RecoveryReport rep = recover(torn, dir / "fixed.mcap");
  EXPECT_EQ(rep.chunks_kept, chunks.size() - 1);
  EXPECT_EQ(rep.chunks_cut, 1U);
  EXPECT_EQ(rep.bytes_cut, last.chunk_length * 8 / 10);
  ASSERT_EQ(rep.cuts.size(), 1U);
  EXPECT_EQ(rep.cuts[0].offset, last.chunk_start_offset);
  // The torn chunk's decompressible prefix shows some of the messages it held.
  const std::uint64_t in_last = before_last - rep.messages_kept;
  EXPECT_GT(rep.messages_cut, 0U);
  EXPECT_LE(rep.messages_cut, in_last);
  const auto msgs = read_all(dir / "fixed.mcap");
  ASSERT_EQ(msgs.size(), rep.messages_kept);
  for (std::size_t i = 0; i < msgs.size(); ++i) ASSERT_EQ(msgs[i].data, w.messages[i].data);
  expect_reference_accepts(dir / "fixed.mcap", rep.messages_kept);
}

long peak_rss_kib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

// Issue 14: a chunk that claims 1 GiB uncompressed in a small log costs what it holds, not what it
// claims, in the reader and in recover: memory grows with the data as it decompresses.
TEST(McapReader, AChunkClaimingAHugeSizeCostsOnlyWhatItHolds) {
  for (const Compression c : {Compression::zstd, Compression::lz4}) {
    SCOPED_TRACE(c == Compression::zstd ? "zstd" : "lz4");
    ave::test::ScratchDir dir;
    const auto file = dir / "small.mcap";
    write_sample(file, opts(c, 4096), 400);
    McapReader r(file);
    const auto chunks = r.summary().chunks;
    ASSERT_GE(chunks.size(), 2U);
    auto bytes = read_bytes(file);
    // The chunk record: opcode (1), length (8), then start, end time (8 each) and uncompressed size.
    const std::size_t field = chunks[0].chunk_start_offset + 9 + 16;
    for (int i = 0; i < 8; ++i) bytes[field + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>((std::uint64_t{1} << 30) >> (8 * i));
    write_bytes(dir / "claims.mcap", bytes);
    const long before = peak_rss_kib();
    McapReaderOptions linear;
    linear.path = ReadPath::linear;
    EXPECT_THROW(read_all(dir / "claims.mcap", linear), base::core::InputError);
    const RecoveryReport rep = recover(dir / "claims.mcap", dir / "fixed.mcap");
    EXPECT_EQ(rep.chunks_cut, 1U);
    EXPECT_EQ(rep.chunks_kept, chunks.size() - 1);
    EXPECT_LT(peak_rss_kib() - before, 64 * 1024) << "peak RSS grew by " << (peak_rss_kib() - before) << " KiB";
  }
}

TEST(McapRecover, DamagedMiddleChunkIsSkippedAndLaterChunksKept) {
  ave::test::ScratchDir dir;
  const auto file = dir / "full.mcap";
  write_sample(file, opts(Compression::lz4, 4096), 800);
  McapReader r(file);
  const auto chunks = r.summary().chunks;
  ASSERT_GE(chunks.size(), 4U);
  auto bytes = read_bytes(file);
  bytes[chunks[1].chunk_start_offset + chunks[1].chunk_length - 3] ^= 0x5A;  // inside its compressed records
  write_bytes(dir / "bad.mcap", bytes);
  const RecoveryReport rep = recover(dir / "bad.mcap", dir / "fixed.mcap");
  EXPECT_EQ(rep.chunks_kept, chunks.size() - 1);
  EXPECT_EQ(rep.chunks_cut, 1U);
  EXPECT_EQ(rep.bytes_cut, chunks[1].chunk_length);
  McapReader f(dir / "fixed.mcap");
  EXPECT_EQ(f.summary().statistics.message_count, rep.messages_kept);
  EXPECT_LT(rep.messages_kept, 800U);
  expect_reference_accepts(dir / "fixed.mcap", rep.messages_kept);
}

TEST(McapRecover, RefusesToOverwriteItsInputAndNonMcap) {
  ave::test::ScratchDir dir;
  write_sample(dir / "a.mcap", opts(Compression::zstd), 10);
  EXPECT_THROW(recover(dir / "a.mcap", dir / "a.mcap"), base::core::OutputError);
  write_bytes(dir / "junk", {1, 2, 3, 4, 5, 6, 7, 8, 9, 10});
  EXPECT_THROW(recover(dir / "junk", dir / "b.mcap"), base::core::InputError);
}

// Messages in chunks lying wholly inside the first `n` bytes.
std::uint64_t messages_within(const McapSummary& full, const std::vector<std::uint64_t>& per_chunk, std::uint64_t n) {
  std::uint64_t total = 0;
  for (std::size_t i = 0; i < full.chunks.size(); ++i)
    if (full.chunks[i].chunk_start_offset + full.chunks[i].chunk_length <= n) total += per_chunk[i];
  return total;
}

TEST(McapRobustness, TruncationAtEveryOffset) {
  ave::test::ScratchDir dir;
  const auto file = dir / "small.mcap";
  write_sample(file, opts(Compression::zstd, 300), 40);
  const auto bytes = read_bytes(file);
  McapReader r(file);
  const McapSummary full = r.summary();
  ASSERT_GE(full.chunks.size(), 3U);
  // Messages per chunk, from reading each chunk's prefix file.
  std::vector<std::uint64_t> per_chunk;
  {
    std::uint64_t prev = 0;
    for (const auto& c : full.chunks) {
      auto cut = bytes;
      cut.resize(c.chunk_start_offset + c.chunk_length);
      write_bytes(dir / "p.mcap", cut);
      McapReaderOptions tol;
      tol.tolerate_truncation = true;
      const std::uint64_t n = read_all(dir / "p.mcap", tol).size();
      per_chunk.push_back(n - prev);
      prev = n;
    }
    ASSERT_EQ(prev, 40U);
  }
  const auto cutfile = dir / "cut.mcap";
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    write_bytes(cutfile, std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(n)));
    bool threw = false;
    try {
      McapReader s(cutfile);
      while (s.next()) {
      }
    } catch (const base::core::InputError& e) {
      threw = true;
      ASSERT_NE(std::string(e.what()).find("cut.mcap"), std::string::npos);
    }
    ASSERT_TRUE(threw) << "truncated to " << n << " bytes of " << bytes.size();
    const std::size_t header_end = 8 + 9 + 8 + full.header.library.size();
    if (n < header_end) continue;  // no complete Header: not MCAP at all
    McapReaderOptions tol;
    tol.tolerate_truncation = true;
    McapReader t(cutfile, tol);
    std::uint64_t got = 0;
    while (t.next()) ++got;
    ASSERT_EQ(got, messages_within(full, per_chunk, n)) << n;
    ASSERT_TRUE(t.truncation().has_value()) << n;
  }
}

// Opens, scans and reads everything; true when it threw InputError.
bool rejects(const std::filesystem::path& p) {
  try {
    McapReader r(p);
    r.scan();
    while (r.next()) {
    }
    McapReaderOptions lin;
    lin.path = ReadPath::linear;
    McapReader l(p, lin);
    while (l.next()) {
    }
    return false;
  } catch (const base::core::InputError&) {
    return true;
  }
}

TEST(McapRobustness, EveryByteFlipIsDetected) {
  ave::test::ScratchDir dir;
  const auto file = dir / "small.mcap";
  write_sample(file, opts(Compression::lz4, 256), 12);
  const auto bytes = read_bytes(file);
  const auto bad = dir / "bad.mcap";
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    auto b = bytes;
    b[i] ^= 0x01;
    write_bytes(bad, b);
    ASSERT_TRUE(rejects(bad)) << "flipping bit 0 of byte " << i << " of " << bytes.size() << " went unnoticed";
  }
}

TEST(McapRobustness, RandomCorruptionNeverCrashes) {
  ave::test::ScratchDir dir;
  const auto file = dir / "small.mcap";
  write_sample(file, opts(Compression::zstd, 512), 60);
  const auto bytes = read_bytes(file);
  std::mt19937_64 rng(42);
  const auto bad = dir / "bad.mcap";
  int detected = 0;
  for (int iter = 0; iter < 400; ++iter) {
    auto b = bytes;
    const int hits = 1 + static_cast<int>(rng() % 8);
    for (int h = 0; h < hits; ++h) b[rng() % b.size()] = static_cast<std::uint8_t>(rng());
    if (rng() % 4 == 0) b.resize(rng() % b.size());
    write_bytes(bad, b);
    if (b == bytes) continue;
    if (rejects(bad)) ++detected;
    // recover() never crashes either; on MCAP-looking input it writes a valid file.
    try {
      recover(bad, dir / "rec.mcap");
      McapReader ok(dir / "rec.mcap");
      ok.scan();
    } catch (const base::core::InputError&) {
    }
  }
  EXPECT_GE(detected, 395);
}

TEST(McapRobustness, HugeDeclaredSizesAreRejectedBeforeAllocating) {
  ave::test::ScratchDir dir;
  const auto file = dir / "x.mcap";
  write_sample(file, opts(Compression::none, 1 << 20), 3);
  McapReader r(file);
  const auto c = r.summary().chunks.at(0);
  auto bytes = read_bytes(file);
  // uncompressed_size field (after opcode, length, start, end) -> 2^62.
  const std::size_t at = c.chunk_start_offset + 9 + 16;
  for (int i = 0; i < 8; ++i) bytes[at + static_cast<std::size_t>(i)] = i == 7 ? 0x40 : 0;
  write_bytes(dir / "huge.mcap", bytes);
  McapReaderOptions lin;
  lin.path = ReadPath::linear;
  try {
    read_all(dir / "huge.mcap", lin);
    ADD_FAILURE() << "accepted a chunk of 2^62 bytes";
  } catch (const base::core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("exceeds the limit"), std::string::npos) << e.what();
  }
  // A record length of 2^63 is a cut, not an allocation.
  bytes = read_bytes(file);
  for (int i = 0; i < 8; ++i) bytes[c.chunk_start_offset + 1 + static_cast<std::size_t>(i)] = i == 7 ? 0x80 : 0;
  write_bytes(dir / "len.mcap", bytes);
  EXPECT_TRUE(rejects(dir / "len.mcap"));
  // Not MCAP at all.
  write_bytes(dir / "text.mcap", {'h', 'e', 'l', 'l', 'o'});
  EXPECT_THROW(McapReader(dir / "text.mcap"), base::core::InputError);
}

TEST(McapFullDisk, DevFullGivesOutputErrorNamingTheFile) {
  if (::access("/dev/full", W_OK) != 0) GTEST_SKIP() << "/dev/full is not writable here";
  try {
    McapWriter w("/dev/full");
    ADD_FAILURE() << "writing the header to /dev/full succeeded";
  } catch (const base::core::OutputError& e) {
    EXPECT_EQ(e.output(), "/dev/full");
    EXPECT_NE(std::string(e.what()).find("No space"), std::string::npos) << e.what();
  }
}

TEST(McapFullDisk, FileSizeLimitLeavesCompletedChunksIntact) {
  // RLIMIT_FSIZE in a child: writes past the limit fail with EFBIG, as on a full disk.
  ave::test::ScratchDir dir;
  const auto file = dir / "limited.mcap";
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    std::signal(SIGXFSZ, SIG_IGN);
    rlimit lim{};
    lim.rlim_cur = lim.rlim_max = 40000;
    ::setrlimit(RLIMIT_FSIZE, &lim);
    int code = 1;
    std::uint64_t committed = 0;
    try {
      McapWriter w(file, opts(Compression::none, 3000));
      const auto ch = w.add_channel(0, "/x", "json");
      for (std::uint64_t i = 0; i < 100000; ++i) {
        w.write(ch, i, i, payload(i));
        committed = w.progress().messages_committed;
      }
    } catch (const base::core::OutputError& e) {
      code = std::string(e.what()).find("limited.mcap") != std::string::npos ? 0 : 2;
    } catch (...) {
      code = 3;
    }
    if (::write(fds[1], &committed, sizeof committed) != static_cast<ssize_t>(sizeof committed)) code = 4;
    _exit(code);
  }
  ::close(fds[1]);
  std::uint64_t committed = 0;
  ASSERT_EQ(::read(fds[0], &committed, sizeof committed), static_cast<ssize_t>(sizeof committed));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0) << "the writer did not raise OutputError naming the file";
  ASSERT_GT(committed, 0U);
  EXPECT_LE(std::filesystem::file_size(file), 40000U);
  McapReaderOptions tol;
  tol.tolerate_truncation = true;
  const auto msgs = read_all(file, tol);
  expect_prefix(msgs, committed);
  const RecoveryReport rep = recover(file, dir / "fixed.mcap");
  EXPECT_EQ(rep.messages_kept, committed);
  EXPECT_EQ(rep.bytes_cut, 0U);  // the torn write was cut back by the writer
  expect_reference_accepts(dir / "fixed.mcap", committed);
}

} // namespace
} // namespace ave::ingest::recording
