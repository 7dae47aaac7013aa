#pragma once
// A low-level MCAP reader (https://mcap.dev/spec) for untrusted files.
//
// Two paths:
//  - indexed: magic, Header, then Footer -> summary (CRC-checked) -> Schemas, Channels,
//    Statistics, ChunkIndexes; chunks are then read where the index points;
//  - linear: records from the start of the file (chunks decompressed and CRC-checked, the data
//    section CRC checked at DataEnd). Used when there is no intact summary (a recording cut short
//    by a crash or kill -9) or when asked for.
// Every length, count and offset is checked against the file size and the limits below BEFORE
// anything is allocated. Errors are ave::base::core::InputError naming the file and the byte offset.
//
// Order: next() gives messages in FILE order, the order they were written; replay uses it, so
// messages with equal log times come back in their recorded order. ReadOrder::log_time gives
// them sorted by log time instead (stable: equal log times keep file order).
#include "ingest/recording/mcap_types.hpp"

#include <cstdint>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace ave::ingest::recording {

struct McapReaderLimits {
  std::uint64_t max_record_bytes = std::uint64_t{1} << 30;           // any one record
  std::uint64_t max_chunk_uncompressed_bytes = std::uint64_t{1} << 30;  // one chunk, decompressed
  std::uint64_t max_summary_bytes = std::uint64_t{256} << 20;        // the whole summary section
};

enum class ReadPath { automatic, indexed, linear };
enum class ReadOrder { file, log_time };

struct McapReaderOptions {
  ReadPath path = ReadPath::automatic;  // automatic: indexed when the summary is intact
  ReadOrder order = ReadOrder::file;
  // false (default): a file that ends early (no DataEnd/footer, or a torn record at its end)
  // makes next() throw InputError once every complete record before the cut has been returned.
  // true: next() then just ends, and truncation() says where the file was cut.
  bool tolerate_truncation = false;
  McapReaderLimits limits;
};

// Where a file that ends early was cut.
struct Truncation {
  std::uint64_t valid_bytes = 0;  // offset of the first byte not part of a complete record
  std::uint64_t file_bytes = 0;
  std::string reason;
};

// What a file's summary says (or, without one, what a linear scan found).
struct McapSummary {
  Header header;
  bool summary_intact = false;  // Footer, summary and its CRC present and valid
  std::string summary_problem;  // why not, when !summary_intact
  std::uint64_t file_bytes = 0;
  std::map<std::uint16_t, Schema> schemas;
  std::map<std::uint16_t, Channel> channels;
  Statistics statistics;
  std::vector<ChunkIndex> chunks;  // file order
  std::vector<MetadataIndex> metadata_indexes;
  std::optional<Truncation> truncation;  // scan() of a file cut short (tolerate_truncation)
};

class McapReader {
public:
  // Opens `path`, checks the magic and Header, and reads the summary when one is intact.
  // Throws InputError for a file that is not MCAP, or (with ReadPath::indexed) has no intact
  // summary.
  explicit McapReader(const std::filesystem::path& path, McapReaderOptions options = {});
  ~McapReader();
  McapReader(McapReader&&) noexcept;
  McapReader& operator=(McapReader&&) noexcept;
  McapReader(const McapReader&) = delete;
  McapReader& operator=(const McapReader&) = delete;

  // The summary as read from the file; without an intact summary, only header/file_bytes and
  // summary_problem are set until scan() is called.
  const McapSummary& summary() const;
  bool indexed() const;  // reading through the summary's chunk indexes

  // Reads the whole file linearly (every chunk decompressed and CRC-checked, the data section
  // CRC checked) and returns what it holds: the summary rebuilt from the data. With an intact
  // summary, also checks that it agrees with the data (InputError if not). Does not disturb next().
  McapSummary scan();

  // The next message, or nullopt at the end. Throws InputError for corrupt data.
  std::optional<Message> next();

  // Schema and Channel records seen so far (all of them on the indexed path).
  const Channel* channel(std::uint16_t id) const;
  const Schema* schema(std::uint16_t id) const;
  // Metadata records of the file (read on demand through the index, or met on the linear path).
  std::vector<Metadata> metadata();

  // Set once next() has ended on a file cut short (tolerate_truncation).
  const std::optional<Truncation>& truncation() const;
  const std::filesystem::path& path() const;

  struct Impl;

private:
  std::unique_ptr<Impl> impl_;
};

} // namespace ave::ingest::recording
