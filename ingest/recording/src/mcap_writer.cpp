#include "ingest/recording/mcap_writer.hpp"

#include "compression.hpp"
#include "crc32.hpp"
#include "record_codec.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <stdexcept>
#include <unistd.h>

namespace ave::ingest::recording {

using detail::ByteWriter;

namespace {
constexpr std::size_t max_chunk_size_option = std::size_t{1} << 30;

std::string errno_text(int e) { return std::strerror(e); }
} // namespace

McapWriter::McapWriter(const std::filesystem::path& path, McapWriterOptions options)
    : path_(path), options_(std::move(options)) {
  if (options_.chunk_size_bytes == 0 || options_.chunk_size_bytes > max_chunk_size_option)
    throw std::invalid_argument(fmt::format("MCAP chunk size {} outside 1 B .. 1 GiB", options_.chunk_size_bytes));
  if (options_.library.empty()) options_.library = std::string("ave ") + AVE_RECORDING_VERSION;
  fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw base::core::OutputError(path_.string(), "cannot create: " + errno_text(errno));
  std::vector<std::uint8_t> head(mcap_magic.begin(), mcap_magic.end());
  ByteWriter w(head);
  detail::encode_header(w, Header{options_.profile, options_.library});
  try {
    write_out(head, true);
  } catch (...) {
    ::close(fd_);
    fd_ = -1;
    throw;
  }
}

McapWriter::McapWriter(McapWriter&& other) noexcept
    : path_(std::move(other.path_)), options_(std::move(other.options_)), fd_(other.fd_), failed_(other.failed_),
      position_(other.position_), data_crc_(other.data_crc_), schemas_(std::move(other.schemas_)),
      channels_(std::move(other.channels_)), next_sequence_(std::move(other.next_sequence_)),
      chunk_(std::move(other.chunk_)), chunk_indexes_(std::move(other.chunk_indexes_)),
      metadata_indexes_(std::move(other.metadata_indexes_)), stats_(std::move(other.stats_)),
      messages_committed_(other.messages_committed_) {
  other.fd_ = -1;
}

McapWriter::~McapWriter() {
  if (fd_ < 0) return;
  try {
    close();
  } catch (const std::exception& e) {
    spdlog::error("{}: could not finish the MCAP log: {}", path_.string(), e.what());
  }
}

void McapWriter::check_usable() const {
  if (fd_ < 0) throw std::logic_error(path_.string() + ": MCAP writer used after close");
  if (failed_) throw base::core::OutputError(path_.string(), "an earlier write failed; the file holds the chunks written before it");
}

std::uint16_t McapWriter::add_schema(std::string name, std::string encoding, std::string data) {
  const std::uint16_t id = schemas_.empty() ? 1 : static_cast<std::uint16_t>(schemas_.rbegin()->first + 1);
  if (id == 0) throw std::invalid_argument("MCAP: more than 65535 schemas");
  define_schema(Schema{id, std::move(name), std::move(encoding), std::move(data)});
  return id;
}

std::uint16_t McapWriter::add_channel(std::uint16_t schema_id, std::string topic, std::string message_encoding,
                                      std::map<std::string, std::string> metadata) {
  if (!channels_.empty() && channels_.rbegin()->first == 0xFFFF) throw std::invalid_argument("MCAP: channel ids used up");
  const std::uint16_t id = channels_.empty() ? 0 : static_cast<std::uint16_t>(channels_.rbegin()->first + 1);
  define_channel(Channel{id, schema_id, std::move(topic), std::move(message_encoding), std::move(metadata)});
  return id;
}

void McapWriter::define_schema(const Schema& schema) {
  if (schema.id == 0) throw std::invalid_argument("MCAP: schema id 0 is reserved");
  const auto [it, inserted] = schemas_.emplace(schema.id, schema);
  if (!inserted && !(it->second == schema))
    throw std::invalid_argument(fmt::format("MCAP: schema id {} is already defined differently", schema.id));
}

void McapWriter::define_channel(const Channel& channel) {
  if (channel.schema_id != 0 && !schemas_.contains(channel.schema_id))
    throw std::invalid_argument(fmt::format("MCAP: channel {} uses unknown schema {}", channel.id, channel.schema_id));
  const auto [it, inserted] = channels_.emplace(channel.id, channel);
  if (!inserted && !(it->second == channel))
    throw std::invalid_argument(fmt::format("MCAP: channel id {} is already defined differently", channel.id));
}

void McapWriter::write(std::uint16_t channel_id, std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
                       std::span<const std::uint8_t> data) {
  check_usable();
  if (!channels_.contains(channel_id)) throw std::invalid_argument(fmt::format("MCAP: unknown channel {}", channel_id));
  Message m;
  m.channel_id = channel_id;
  m.sequence = next_sequence_[channel_id]++;
  m.log_time = log_time_ns;
  m.publish_time = publish_time_ns;
  append_message(m, data);
}

void McapWriter::write(const Message& message) {
  check_usable();
  if (!channels_.contains(message.channel_id))
    throw std::invalid_argument(fmt::format("MCAP: unknown channel {}", message.channel_id));
  next_sequence_[message.channel_id] = message.sequence + 1;
  append_message(message, message.data);
}

void McapWriter::append_message(const Message& m, std::span<const std::uint8_t> data) {
  // A chunk would exceed the duration bound with this message: close it first.
  if (options_.max_chunk_duration_ns > 0 && chunk_.messages > 0) {
    const std::uint64_t lo = std::min(chunk_.start, m.log_time), hi = std::max(chunk_.end, m.log_time);
    if (hi - lo > options_.max_chunk_duration_ns) finish_chunk();
  }
  ByteWriter w(chunk_.records);
  const Channel& ch = channels_.at(m.channel_id);
  if (!chunk_.channels_written.contains(ch.id)) {
    if (ch.schema_id != 0 && !chunk_.schemas_written.contains(ch.schema_id)) {
      detail::encode_schema(w, schemas_.at(ch.schema_id));
      chunk_.schemas_written.insert(ch.schema_id);
    }
    detail::encode_channel(w, ch);
    chunk_.channels_written.insert(ch.id);
  }
  chunk_.index[m.channel_id].emplace_back(m.log_time, chunk_.records.size());
  detail::encode_message(w, m, data);
  if (chunk_.messages == 0) chunk_.start = chunk_.end = m.log_time;
  chunk_.start = std::min(chunk_.start, m.log_time);
  chunk_.end = std::max(chunk_.end, m.log_time);
  ++chunk_.messages;

  if (stats_.message_count == 0) stats_.message_start_time = stats_.message_end_time = m.log_time;
  stats_.message_start_time = std::min(stats_.message_start_time, m.log_time);
  stats_.message_end_time = std::max(stats_.message_end_time, m.log_time);
  ++stats_.message_count;
  ++stats_.channel_message_counts[m.channel_id];

  if (chunk_.records.size() >= options_.chunk_size_bytes) finish_chunk();
}

void McapWriter::finish_chunk() {
  if (chunk_.messages == 0) return;
  const std::uint32_t crc = detail::crc32(chunk_.records.data(), chunk_.records.size());
  std::vector<std::uint8_t> stored;
  const bool raw = options_.compression == Compression::none;
  if (!raw) stored = detail::compress(options_.compression, options_.compression_level, chunk_.records.data(),
                                      chunk_.records.size());
  const std::vector<std::uint8_t>& body = raw ? chunk_.records : stored;

  std::vector<std::uint8_t> out;
  out.reserve(body.size() + 128 + chunk_.index.size() * 64);
  ByteWriter w(out);
  ChunkIndex ci;
  ci.chunk_start_offset = position_;
  ci.message_start_time = chunk_.start;
  ci.message_end_time = chunk_.end;
  ci.compression = std::string(compression_name(options_.compression));
  ci.compressed_size = body.size();
  ci.uncompressed_size = chunk_.records.size();
  const auto at = w.begin_record(Opcode::chunk);
  w.u64(chunk_.start);
  w.u64(chunk_.end);
  w.u64(chunk_.records.size());
  w.u32(crc);
  w.str(ci.compression);
  w.u64(body.size());
  w.bytes(body.data(), body.size());
  w.end_record(at);
  ci.chunk_length = out.size();
  for (const auto& [channel, entries] : chunk_.index) {
    ci.message_index_offsets[channel] = position_ + out.size();
    const auto mi = w.begin_record(Opcode::message_index);
    w.u16(channel);
    w.u32(static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [t, off] : entries) {
      w.u64(t);
      w.u64(off);
    }
    w.end_record(mi);
  }
  ci.message_index_length = out.size() - ci.chunk_length;

  write_out(out, true);
  if (options_.fsync_each_chunk && ::fdatasync(fd_) != 0) fail("fdatasync failed: " + errno_text(errno));
  chunk_indexes_.push_back(std::move(ci));
  ++stats_.chunk_count;
  messages_committed_ += chunk_.messages;
  chunk_ = OpenChunk{};
}

void McapWriter::write_out(std::vector<std::uint8_t>& bytes, bool data_section) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int e = n < 0 ? errno : ENOSPC;
      // Leave the file ending at the last complete write: no torn chunk for readers to meet.
      if (::ftruncate(fd_, static_cast<off_t>(position_)) != 0) {
        spdlog::warn("{}: could not cut the torn write back to {} bytes: {}", path_.string(), position_,
                     errno_text(errno));
      }
      ::lseek(fd_, static_cast<off_t>(position_), SEEK_SET);
      fail(fmt::format("write of {} bytes at offset {} failed: {}", bytes.size(), position_ + done, errno_text(e)));
    }
    done += static_cast<std::size_t>(n);
  }
  if (data_section) data_crc_ = detail::crc32_update(data_crc_, bytes.data(), bytes.size());
  position_ += bytes.size();
}

void McapWriter::fail(const std::string& what) {
  failed_ = true;
  throw base::core::OutputError(path_.string(), what);
}

void McapWriter::add_metadata(const Metadata& metadata) {
  check_usable();
  finish_chunk();
  std::vector<std::uint8_t> out;
  ByteWriter w(out);
  detail::encode_metadata(w, metadata);
  const MetadataIndex mi{position_, out.size(), metadata.name};
  write_out(out, true);
  metadata_indexes_.push_back(mi);
  ++stats_.metadata_count;
}

void McapWriter::flush_chunk() {
  check_usable();
  finish_chunk();
}

WriterProgress McapWriter::progress() const {
  return WriterProgress{position_, chunk_indexes_.size(), messages_committed_, chunk_.messages};
}

void McapWriter::close() {
  if (fd_ < 0) return;
  if (failed_) {
    // The file keeps the header and every chunk completed before the failure; no summary.
    ::close(fd_);
    fd_ = -1;
    return;
  }
  try {
    finish_chunk();
    std::vector<std::uint8_t> out;
    ByteWriter w(out);
    const auto de = w.begin_record(Opcode::data_end);
    w.u32(data_crc_);
    w.end_record(de);

    const std::uint64_t summary_start = position_ + out.size();
    struct Group {
      Opcode op;
      std::uint64_t start, length;
    };
    std::vector<Group> groups;
    const auto group = [&](Opcode op, const auto& emit) {
      const std::uint64_t begin = position_ + out.size();
      emit();
      const std::uint64_t len = position_ + out.size() - begin;
      if (len > 0) groups.push_back(Group{op, begin, len});
    };
    group(Opcode::schema, [&] {
      for (const auto& [id, s] : schemas_) detail::encode_schema(w, s);
    });
    group(Opcode::channel, [&] {
      for (const auto& [id, c] : channels_) detail::encode_channel(w, c);
    });
    stats_.schema_count = static_cast<std::uint16_t>(schemas_.size());
    stats_.channel_count = static_cast<std::uint32_t>(channels_.size());
    group(Opcode::statistics, [&] { detail::encode_statistics(w, stats_); });
    group(Opcode::metadata_index, [&] {
      for (const auto& m : metadata_indexes_) detail::encode_metadata_index(w, m);
    });
    group(Opcode::chunk_index, [&] {
      for (const auto& c : chunk_indexes_) detail::encode_chunk_index(w, c);
    });
    const std::uint64_t summary_offset_start = position_ + out.size();
    for (const auto& g : groups) {
      const auto so = w.begin_record(Opcode::summary_offset);
      w.u8(static_cast<std::uint8_t>(g.op));
      w.u64(g.start);
      w.u64(g.length);
      w.end_record(so);
    }
    // Footer; its CRC covers the summary start through the footer's summary_offset_start field.
    const std::size_t footer_at = out.size();
    w.u8(static_cast<std::uint8_t>(Opcode::footer));
    w.u64(8 + 8 + 4);
    w.u64(summary_start);
    w.u64(summary_offset_start);
    const std::size_t summary_in_out = static_cast<std::size_t>(summary_start - position_);
    const std::uint32_t summary_crc =
        detail::crc32(out.data() + summary_in_out, out.size() - summary_in_out);
    (void)footer_at;
    w.u32(summary_crc);
    w.bytes(mcap_magic.data(), mcap_magic.size());
    write_out(out, false);
    if (options_.fsync_on_close && ::fsync(fd_) != 0) fail("fsync failed: " + errno_text(errno));
  } catch (...) {
    ::close(fd_);
    fd_ = -1;
    throw;
  }
  const int rc = ::close(fd_);
  fd_ = -1;
  if (rc != 0) throw base::core::OutputError(path_.string(), "close failed: " + errno_text(errno));
}

} // namespace ave::ingest::recording
