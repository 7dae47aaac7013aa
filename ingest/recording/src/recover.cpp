#include "ingest/recording/recover.hpp"

#include "byte_io.hpp"
#include "compression.hpp"
#include "file_source.hpp"
#include "record_codec.hpp"

#include "ave/base/core/error.hpp"
#include "ingest/recording/mcap_reader.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <system_error>

namespace ave::ingest::recording {

using detail::ByteCursor;
using detail::FileSource;
using detail::RawRecord;

nlohmann::json RecoveryReport::to_json() const {
  nlohmann::json cuts_j = nlohmann::json::array();
  for (const auto& c : cuts) cuts_j.push_back({{"offset", c.offset}, {"bytes", c.bytes}, {"reason", c.reason}});
  return {{"input_bytes", input_bytes},   {"input_summary_intact", input_summary_intact},
          {"chunks_kept", chunks_kept},   {"loose_records_kept", loose_records_kept},
          {"messages_kept", messages_kept}, {"bytes_kept", bytes_kept},
          {"chunks_cut", chunks_cut},     {"bytes_cut", bytes_cut},
          {"messages_cut_at_least", messages_cut}, {"cuts", cuts_j},
          {"output_bytes", output_bytes}};
}

namespace {

// Complete Message records at the start of a (partial) chunk's records.
std::uint64_t count_messages(const std::vector<std::uint8_t>& records) {
  std::uint64_t n = 0;
  std::size_t pos = 0;
  while (records.size() - pos >= 9) {
    const std::uint64_t len = detail::load_le(records.data() + pos + 1, 8);
    if (len > records.size() - pos - 9) break;
    if (records[pos] == static_cast<std::uint8_t>(Opcode::message)) ++n;
    pos += 9 + static_cast<std::size_t>(len);
  }
  return n;
}

// Messages readable in the prefix of a chunk record cut off at the end of the file.
std::uint64_t messages_in_torn_chunk(const FileSource& src, std::uint64_t offset, const McapReaderLimits& limits) {
  std::vector<std::uint8_t> bytes;
  const std::uint64_t avail = std::min<std::uint64_t>(src.size() - offset, limits.max_record_bytes);
  if (!src.read_at(offset, avail, bytes) || bytes.size() < 9 + 8 + 8 + 8 + 4 + 4) return 0;
  try {
    ByteCursor c(bytes.data() + 9, bytes.size() - 9, src.name(), "torn chunk");
    c.u64();
    c.u64();
    const std::uint64_t uncompressed = c.u64();
    c.u32();
    const auto compression = parse_compression(c.str());
    const std::uint64_t stored_len = c.u64();
    if (!compression) return 0;
    const std::size_t have = std::min<std::uint64_t>(stored_len, c.remaining());
    const std::uint8_t* p = c.raw(have, "records");
    const auto prefix = detail::decompress_prefix(
        *compression, p, have, static_cast<std::size_t>(std::min(uncompressed, limits.max_chunk_uncompressed_bytes)));
    return count_messages(prefix);
  } catch (const base::core::InputError&) {
    return 0;
  }
}

std::optional<Compression> first_chunk_compression(const FileSource& src, std::uint64_t pos,
                                                   const McapReaderLimits& limits) {
  // Only the first few records are looked at: the writer puts a chunk right after the Header.
  for (int i = 0; i < 16; ++i) {
    std::vector<std::uint8_t> head;
    if (!src.read_at(pos, 9, head)) return std::nullopt;
    const std::uint64_t len = detail::load_le(head.data() + 1, 8);
    if (head[0] == static_cast<std::uint8_t>(Opcode::chunk)) {
      std::vector<std::uint8_t> fixed;
      if (!src.read_at(pos + 9, std::min<std::uint64_t>(len, 28 + 4 + 16), fixed) || fixed.size() < 32) return std::nullopt;
      const std::uint64_t n = detail::load_le(fixed.data() + 28, 4);
      if (n > fixed.size() - 32) return std::nullopt;
      return parse_compression(std::string(reinterpret_cast<const char*>(fixed.data() + 32), n));
    }
    if (len > limits.max_record_bytes || len > src.size()) return std::nullopt;
    pos += 9 + len;
  }
  return std::nullopt;
}

} // namespace

RecoveryReport recover(const std::filesystem::path& input, const std::filesystem::path& output,
                       const RecoverOptions& options) {
  std::error_code ec;
  if (std::filesystem::equivalent(input, output, ec))
    throw base::core::OutputError(output.string(), "the recovered file must not replace its input");

  // Magic, Header, and whether the input is complete.
  McapReaderOptions ro;
  ro.path = ReadPath::linear;
  const McapReader probe(input, ro);
  FileSource src(input);
  RecoveryReport report;
  report.input_bytes = src.size();
  std::uint64_t pos = 0;
  {
    std::vector<std::uint8_t> head;
    src.read_at(8, 9, head);
    pos = 8 + 9 + detail::load_le(head.data() + 1, 8);
  }
  try {
    McapReader full(input);
    report.input_summary_intact = full.summary().summary_intact;
  } catch (const base::core::InputError&) {
    report.input_summary_intact = false;
  }

  McapWriterOptions wo = options.writer;
  wo.compression = options.compression.value_or(
      first_chunk_compression(src, pos, McapReaderLimits{}).value_or(options.writer.compression));
  if (wo.library.empty())
    wo.library = fmt::format("ave {} (recovered from a log by \"{}\")", AVE_RECORDING_VERSION, probe.summary().header.library);
  wo.profile = probe.summary().header.profile;
  McapWriter writer(output, wo);

  const McapReaderLimits limits;
  std::map<std::uint16_t, Schema> schemas;
  std::map<std::uint16_t, Channel> channels;
  const auto cut = [&](std::uint64_t offset, std::uint64_t bytes, std::string reason) {
    spdlog::warn("{}: cutting {} bytes at offset {}: {}", src.name(), bytes, offset, reason);
    report.bytes_cut += bytes;
    report.cuts.push_back(CutRegion{offset, bytes, std::move(reason)});
  };
  const auto define_new = [&](const std::map<std::uint16_t, Schema>& s, const std::map<std::uint16_t, Channel>& c) {
    for (const auto& [id, sc] : s) writer.define_schema(sc);
    for (const auto& [id, ch] : c) writer.define_channel(ch);
  };

  while (true) {
    RawRecord rec;
    std::string why;
    FileSource::Read res;
    try {
      res = src.read_record(pos, rec, why, limits.max_record_bytes);
    } catch (const base::core::InputError& e) {
      cut(pos, src.size() - pos, e.what());
      break;
    }
    if (res == FileSource::Read::eof) break;
    if (res == FileSource::Read::torn) {
      std::vector<std::uint8_t> op;
      const bool is_chunk = src.read_at(pos, 1, op) && op[0] == static_cast<std::uint8_t>(Opcode::chunk);
      if (is_chunk) {
        ++report.chunks_cut;
        report.messages_cut += messages_in_torn_chunk(src, pos, limits);
      }
      cut(pos, src.size() - pos, why);
      break;
    }
    const std::uint64_t length = 9 + rec.content.size();
    const std::string where = fmt::format("record at offset {}", pos);
    if (rec.op == Opcode::data_end) break;  // the summary after it is rebuilt
    try {
      auto s2 = schemas;
      auto c2 = channels;
      ByteCursor c(rec.content.data(), rec.content.size(), src.name(), where);
      switch (rec.op) {
        case Opcode::chunk: {
          detail::ChunkContents cc = detail::decode_chunk(rec, limits, src.name(), s2, c2);
          define_new(s2, c2);
          for (const auto& m : cc.messages) writer.write(m);
          report.messages_kept += cc.messages.size();
          ++report.chunks_kept;
          report.bytes_kept += length;
          break;
        }
        case Opcode::schema:
          detail::register_schema(s2, detail::decode_schema(c), src.name(), where);
          define_new(s2, c2);
          ++report.loose_records_kept;
          report.bytes_kept += length;
          break;
        case Opcode::channel:
          detail::register_channel(c2, s2, detail::decode_channel(c), src.name(), where);
          define_new(s2, c2);
          ++report.loose_records_kept;
          report.bytes_kept += length;
          break;
        case Opcode::message: {
          const Message m = detail::decode_message(c);
          if (!c2.contains(m.channel_id)) c.fail(fmt::format("message on unknown channel {}", m.channel_id));
          writer.write(m);
          ++report.messages_kept;
          ++report.loose_records_kept;
          report.bytes_kept += length;
          break;
        }
        case Opcode::metadata:
          writer.add_metadata(detail::decode_metadata(c));
          ++report.loose_records_kept;
          report.bytes_kept += length;
          break;
        case Opcode::header:
        case Opcode::footer:
        case Opcode::chunk_index:
        case Opcode::statistics:
        case Opcode::summary_offset:
        case Opcode::metadata_index:
        case Opcode::attachment_index:
          c.fail(fmt::format("record type 0x{:02x} does not belong in the data section", static_cast<int>(rec.op)));
        default:
          break;  // message indexes are rebuilt; attachments and unknown records are not carried
      }
      schemas = std::move(s2);
      channels = std::move(c2);
    } catch (const base::core::InputError& e) {
      if (rec.op == Opcode::chunk) ++report.chunks_cut;
      cut(pos, length, e.what());
    }
    pos += length;
  }
  writer.close();
  report.output_bytes = std::filesystem::file_size(output);
  spdlog::info("{}: recovered {} messages in {} chunks into {}; cut {} bytes ({} chunks, at least {} messages)",
               src.name(), report.messages_kept, report.chunks_kept, output.string(), report.bytes_cut,
               report.chunks_cut, report.messages_cut);
  return report;
}

} // namespace ave::ingest::recording
