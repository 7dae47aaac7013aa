#pragma once
// Serialisation of each MCAP record, shared by the writer (encode) and reader (decode). The
// layouts follow the specification's field tables field by field.
#include "byte_io.hpp"

#include <span>

namespace ave::ingest::recording::detail {

inline void encode_header(ByteWriter& w, const Header& h) {
  const auto at = w.begin_record(Opcode::header);
  w.str(h.profile);
  w.str(h.library);
  w.end_record(at);
}

inline void encode_schema(ByteWriter& w, const Schema& s) {
  const auto at = w.begin_record(Opcode::schema);
  w.u16(s.id);
  w.str(s.name);
  w.str(s.encoding);
  w.u32(static_cast<std::uint32_t>(s.data.size()));
  w.bytes(s.data.data(), s.data.size());
  w.end_record(at);
}

inline void encode_channel(ByteWriter& w, const Channel& c) {
  const auto at = w.begin_record(Opcode::channel);
  w.u16(c.id);
  w.u16(c.schema_id);
  w.str(c.topic);
  w.str(c.message_encoding);
  w.string_map(c.metadata);
  w.end_record(at);
}

inline void encode_message(ByteWriter& w, const Message& m, std::span<const std::uint8_t> data) {
  const auto at = w.begin_record(Opcode::message);
  w.u16(m.channel_id);
  w.u32(m.sequence);
  w.u64(m.log_time);
  w.u64(m.publish_time);
  w.bytes(data.data(), data.size());
  w.end_record(at);
}

inline void encode_chunk_index(ByteWriter& w, const ChunkIndex& c) {
  const auto at = w.begin_record(Opcode::chunk_index);
  w.u64(c.message_start_time);
  w.u64(c.message_end_time);
  w.u64(c.chunk_start_offset);
  w.u64(c.chunk_length);
  w.u32(static_cast<std::uint32_t>(c.message_index_offsets.size() * 10));
  for (const auto& [ch, off] : c.message_index_offsets) {
    w.u16(ch);
    w.u64(off);
  }
  w.u64(c.message_index_length);
  w.str(c.compression);
  w.u64(c.compressed_size);
  w.u64(c.uncompressed_size);
  w.end_record(at);
}

inline void encode_statistics(ByteWriter& w, const Statistics& s) {
  const auto at = w.begin_record(Opcode::statistics);
  w.u64(s.message_count);
  w.u16(s.schema_count);
  w.u32(s.channel_count);
  w.u32(s.attachment_count);
  w.u32(s.metadata_count);
  w.u32(s.chunk_count);
  w.u64(s.message_start_time);
  w.u64(s.message_end_time);
  w.u32(static_cast<std::uint32_t>(s.channel_message_counts.size() * 10));
  for (const auto& [ch, n] : s.channel_message_counts) {
    w.u16(ch);
    w.u64(n);
  }
  w.end_record(at);
}

inline void encode_metadata(ByteWriter& w, const Metadata& m) {
  const auto at = w.begin_record(Opcode::metadata);
  w.str(m.name);
  w.string_map(m.metadata);
  w.end_record(at);
}

inline void encode_metadata_index(ByteWriter& w, const MetadataIndex& m) {
  const auto at = w.begin_record(Opcode::metadata_index);
  w.u64(m.offset);
  w.u64(m.length);
  w.str(m.name);
  w.end_record(at);
}

inline Schema decode_schema(ByteCursor& c) {
  Schema s;
  s.id = c.u16();
  s.name = c.str();
  s.encoding = c.str();
  const std::uint32_t n = c.u32();
  const std::uint8_t* p = c.raw(n, "schema data");
  s.data.assign(reinterpret_cast<const char*>(p), n);
  return s;
}

inline Channel decode_channel(ByteCursor& c) {
  Channel ch;
  ch.id = c.u16();
  ch.schema_id = c.u16();
  ch.topic = c.str();
  ch.message_encoding = c.str();
  ch.metadata = c.string_map();
  return ch;
}

// The message's data is the rest of the record.
inline Message decode_message(ByteCursor& c) {
  Message m;
  m.channel_id = c.u16();
  m.sequence = c.u32();
  m.log_time = c.u64();
  m.publish_time = c.u64();
  const std::size_t n = c.remaining();
  const std::uint8_t* p = c.raw(n, "message data");
  m.data.assign(p, p + n);
  return m;
}

inline ChunkIndex decode_chunk_index(ByteCursor& c) {
  ChunkIndex ci;
  ci.message_start_time = c.u64();
  ci.message_end_time = c.u64();
  ci.chunk_start_offset = c.u64();
  ci.chunk_length = c.u64();
  ci.message_index_offsets = c.u16_u64_map();
  ci.message_index_length = c.u64();
  ci.compression = c.str();
  ci.compressed_size = c.u64();
  ci.uncompressed_size = c.u64();
  return ci;
}

inline Statistics decode_statistics(ByteCursor& c) {
  Statistics s;
  s.message_count = c.u64();
  s.schema_count = c.u16();
  s.channel_count = c.u32();
  s.attachment_count = c.u32();
  s.metadata_count = c.u32();
  s.chunk_count = c.u32();
  s.message_start_time = c.u64();
  s.message_end_time = c.u64();
  s.channel_message_counts = c.u16_u64_map();
  return s;
}

inline Metadata decode_metadata(ByteCursor& c) {
  Metadata m;
  m.name = c.str();
  m.metadata = c.string_map();
  return m;
}

inline MetadataIndex decode_metadata_index(ByteCursor& c) {
  MetadataIndex m;
  m.offset = c.u64();
  m.length = c.u64();
  m.name = c.str();
  return m;
}

} // namespace ave::ingest::recording::detail
