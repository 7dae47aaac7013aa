#pragma once
// The MCAP records AVE reads and writes, as in the published specification (https://mcap.dev/spec,
// major version 0). All integers in the file are little-endian; times are uint64 nanoseconds.
#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace ave::ingest::recording {

// "\x89MCAP0\r\n": first and last 8 bytes of every MCAP file.
inline constexpr std::array<std::uint8_t, 8> mcap_magic = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum class Opcode : std::uint8_t {
  header = 0x01,
  footer = 0x02,
  schema = 0x03,
  channel = 0x04,
  message = 0x05,
  chunk = 0x06,
  message_index = 0x07,
  chunk_index = 0x08,
  attachment = 0x09,
  attachment_index = 0x0a,
  statistics = 0x0b,
  metadata = 0x0c,
  metadata_index = 0x0d,
  summary_offset = 0x0e,
  data_end = 0x0f,
};

// Chunk compression. In the file: "" (none), "zstd" (a Zstandard frame), "lz4" (an LZ4 *frame*,
// not a raw block: the MCAP readers use LZ4F).
enum class Compression { none, zstd, lz4 };

// The name stored in Chunk and ChunkIndex records: "", "zstd" or "lz4".
std::string_view compression_name(Compression compression);
// Accepts the stored names and "none" (command lines); nullopt for anything else.
std::optional<Compression> parse_compression(std::string_view name);

struct Header {
  std::string profile;  // "" for AVE's logs (no ROS profile)
  std::string library;  // "ave <version>"
};

struct Schema {
  std::uint16_t id = 0;  // 1..65535; 0 is reserved ("no schema")
  std::string name;      // e.g. "foxglove.CompressedImage"
  std::string encoding;  // e.g. "jsonschema"
  std::string data;      // the schema itself (bytes; JSON text for jsonschema)
  bool operator==(const Schema&) const = default;
};

struct Channel {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;  // 0: no schema
  std::string topic;
  std::string message_encoding;  // e.g. "json"
  std::map<std::string, std::string> metadata;  // sorted: serialised in key order (deterministic)
  bool operator==(const Channel&) const = default;
};

struct Message {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time = 0;      // ns
  std::uint64_t publish_time = 0;  // ns
  std::vector<std::uint8_t> data;
};

struct ChunkIndex {
  std::uint64_t message_start_time = 0;
  std::uint64_t message_end_time = 0;
  std::uint64_t chunk_start_offset = 0;  // offset of the Chunk record's opcode
  std::uint64_t chunk_length = 0;        // whole Chunk record, opcode and length included
  std::map<std::uint16_t, std::uint64_t> message_index_offsets;  // channel -> MessageIndex offset
  std::uint64_t message_index_length = 0;  // all MessageIndex records after the chunk, in bytes
  std::string compression;
  std::uint64_t compressed_size = 0;    // bytes of the chunk's records field as stored
  std::uint64_t uncompressed_size = 0;
};

struct Statistics {
  std::uint64_t message_count = 0;
  std::uint16_t schema_count = 0;
  std::uint32_t channel_count = 0;
  std::uint32_t attachment_count = 0;
  std::uint32_t metadata_count = 0;
  std::uint32_t chunk_count = 0;
  std::uint64_t message_start_time = 0;  // 0 when there are no messages
  std::uint64_t message_end_time = 0;
  std::map<std::uint16_t, std::uint64_t> channel_message_counts;
};

struct Metadata {
  std::string name;
  std::map<std::string, std::string> metadata;
};

struct MetadataIndex {
  std::uint64_t offset = 0;  // of the Metadata record's opcode
  std::uint64_t length = 0;  // whole record
  std::string name;
};

} // namespace ave::ingest::recording
