#pragma once
// A low-level MCAP writer (https://mcap.dev/spec).
//
// File layout it writes:
//   magic, Header{profile, library "ave <version>"},
//   per chunk: Chunk{Schema and Channel records of every channel the chunk uses, then its
//              Messages in the order written}, one MessageIndex per channel (channel id order),
//   Metadata records (between chunks, where add_metadata was called),
//   DataEnd{CRC-32 of every byte before it},
//   summary: Schemas, Channels, Statistics, MetadataIndexes, ChunkIndexes (one group each),
//   SummaryOffsets (one per non-empty group), Footer{summary CRC}, magic.
//
// Every chunk carries the Schema and Channel records it needs, so each chunk can be read (and
// salvaged by recover()) on its own.
//
// Output is deterministic: the same calls give the same bytes (nothing depends on the clock, the
// host or memory addresses; compression is single-threaded).
//
// Durability: the header is written at open; each chunk (with its message indexes) is written to
// the file descriptor in one piece when complete, so after a crash or kill -9 the file holds
// every completed chunk intact and at most one torn chunk at its end (recover() salvages it). An
// option fsyncs after each chunk. Messages of the open chunk are only in memory until it closes.
#include "ingest/recording/mcap_types.hpp"

#include <cstdint>
#include <filesystem>
#include <map>
#include <set>
#include <span>
#include <string>
#include <vector>

namespace ave::ingest::recording {

struct McapWriterOptions {
  Compression compression = Compression::zstd;
  int compression_level = 0;  // 0: the library's default (zstd 3, lz4 fast)
  // A chunk is closed once its uncompressed records reach this many bytes (a single larger
  // message makes a larger chunk). Valid range 1 B .. 1 GiB.
  std::size_t chunk_size_bytes = 1024 * 1024;
  // Also close a chunk once its messages' log times span this long (0: no limit): bounds what a
  // crash can lose when data is slow. Uses log times only, so output stays deterministic.
  std::uint64_t max_chunk_duration_ns = 0;
  bool fsync_each_chunk = false;  // fdatasync after each chunk (durable across power loss)
  bool fsync_on_close = true;     // fsync the finished file
  std::string profile;            // Header.profile
  std::string library;            // Header.library; empty: "ave <version>"
};

// What has reached the file so far (complete chunks only).
struct WriterProgress {
  std::uint64_t bytes_committed = 0;       // file size after the last complete write
  std::uint64_t chunks_committed = 0;
  std::uint64_t messages_committed = 0;    // messages inside committed chunks
  std::uint64_t messages_pending = 0;      // messages in the open chunk (memory only)
};

class McapWriter {
public:
  // Creates (truncates) `path` and writes the magic and Header. Throws ave::base::core::OutputError naming
  // the file when it cannot be created or written; std::invalid_argument for bad options.
  McapWriter(const std::filesystem::path& path, McapWriterOptions options = {});
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;
  McapWriter(McapWriter&& other) noexcept;
  McapWriter& operator=(McapWriter&&) = delete;
  // Closes the file if close() was not called (errors are logged, not thrown).
  ~McapWriter();

  // Registers a schema; returns its id (1, 2, ... in call order). Nothing is written until a
  // message of a channel using it is.
  std::uint16_t add_schema(std::string name, std::string encoding, std::string data);
  // Registers a channel; schema_id is 0 or a registered schema. Returns its id (0, 1, ...).
  std::uint16_t add_channel(std::uint16_t schema_id, std::string topic, std::string message_encoding,
                            std::map<std::string, std::string> metadata = {});
  // Registers records with given ids (recovery keeps the ids of the file it salvages). Throws
  // std::invalid_argument when the id is taken by a different record; identical is a no-op.
  void define_schema(const Schema& schema);
  void define_channel(const Channel& channel);

  // Appends a message to the open chunk; the sequence number counts per channel from 0.
  // Throws std::invalid_argument for an unknown channel, ave::base::core::OutputError when a chunk this
  // closes cannot be written (the file then keeps every earlier chunk intact).
  void write(std::uint16_t channel_id, std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
             std::span<const std::uint8_t> data);
  // The same with the message's own sequence number.
  void write(const Message& message);

  // Closes the open chunk (if it holds messages) and writes a Metadata record after it.
  void add_metadata(const Metadata& metadata);

  // Writes the open chunk now (durability points, e.g. before a planned stop).
  void flush_chunk();

  // Writes the last chunk, DataEnd, the summary and the footer, and closes the file. Idempotent.
  // Throws ave::base::core::OutputError when the file cannot be finished.
  void close();

  const std::filesystem::path& path() const { return path_; }
  WriterProgress progress() const;
  bool is_open() const { return fd_ >= 0; }

private:
  struct OpenChunk {
    std::vector<std::uint8_t> records;
    std::set<std::uint16_t> channels_written, schemas_written;
    std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> index;  // channel -> (time, offset)
    std::uint64_t start = 0, end = 0, messages = 0;
  };
  void check_usable() const;
  void append_message(const Message& m, std::span<const std::uint8_t> data);
  void finish_chunk();
  void write_out(std::vector<std::uint8_t>& bytes, bool data_section);
  [[noreturn]] void fail(const std::string& what);

  std::filesystem::path path_;
  McapWriterOptions options_;
  int fd_ = -1;
  bool failed_ = false;
  std::uint64_t position_ = 0;
  std::uint32_t data_crc_ = 0;
  std::map<std::uint16_t, Schema> schemas_;
  std::map<std::uint16_t, Channel> channels_;
  std::map<std::uint16_t, std::uint32_t> next_sequence_;
  OpenChunk chunk_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::vector<MetadataIndex> metadata_indexes_;
  Statistics stats_;
  std::uint64_t messages_committed_ = 0;
};

} // namespace ave::ingest::recording
