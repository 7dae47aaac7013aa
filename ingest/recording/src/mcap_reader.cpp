#include "ingest/recording/mcap_reader.hpp"

#include "compression.hpp"
#include "crc32.hpp"
#include "file_source.hpp"
#include "record_codec.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <functional>
#include <numeric>

namespace ave::ingest::recording {

using detail::ByteCursor;
using detail::FileSource;
using detail::RawRecord;

namespace detail {

void register_schema(std::map<std::uint16_t, Schema>& schemas, Schema s, const std::string& input,
                     const std::string& where) {
  if (s.id == 0) return;  // spec: a Schema with id 0 is invalid and ignored
  const auto [it, inserted] = schemas.emplace(s.id, s);
  if (!inserted && !(it->second == s))
    throw base::core::InputError(input, fmt::format("{}: schema {} is redefined differently", where, s.id));
}

void register_channel(std::map<std::uint16_t, Channel>& channels, const std::map<std::uint16_t, Schema>& schemas,
                      Channel c, const std::string& input, const std::string& where) {
  if (c.schema_id != 0 && !schemas.contains(c.schema_id))
    throw base::core::InputError(input, fmt::format("{}: channel {} uses schema {} before its Schema record", where, c.id,
                                        c.schema_id));
  const auto [it, inserted] = channels.emplace(c.id, c);
  if (!inserted && !(it->second == c))
    throw base::core::InputError(input, fmt::format("{}: channel {} is redefined differently", where, c.id));
}

ChunkContents decode_chunk(const RawRecord& rec, const McapReaderLimits& limits, const std::string& input,
                           std::map<std::uint16_t, Schema>& schemas, std::map<std::uint16_t, Channel>& channels) {
  const std::string where = fmt::format("chunk at offset {}", rec.offset);
  ByteCursor c(rec.content.data(), rec.content.size(), input, where);
  ChunkContents out;
  out.info.chunk_start_offset = rec.offset;
  out.info.chunk_length = 9 + rec.content.size();
  out.info.message_start_time = c.u64();
  out.info.message_end_time = c.u64();
  out.info.uncompressed_size = c.u64();
  const std::uint32_t crc = c.u32();
  out.info.compression = c.str();
  const std::uint64_t stored_len = c.u64();
  const std::uint8_t* stored = c.raw(stored_len, "chunk records");
  out.info.compressed_size = stored_len;
  const auto compression = parse_compression(out.info.compression);
  if (!compression || out.info.compression == "none")
    c.fail(fmt::format("unsupported compression \"{}\"", out.info.compression));
  if (out.info.uncompressed_size > limits.max_chunk_uncompressed_bytes)
    c.fail(fmt::format("uncompressed size {} exceeds the limit of {} bytes", out.info.uncompressed_size,
                       limits.max_chunk_uncompressed_bytes));
  std::string why;
  auto records = detail::decompress(*compression, stored, stored_len, out.info.uncompressed_size, why);
  if (!records) c.fail(why);
  if (crc != 0) {
    const std::uint32_t actual = detail::crc32(records->data(), records->size());
    if (actual != crc) c.fail(fmt::format("CRC mismatch (stored {:08x}, computed {:08x})", crc, actual));
  }
  ByteCursor inner(records->data(), records->size(), input, where);
  while (!inner.at_end()) {
    const std::size_t at = inner.position();
    const std::string rwhere = fmt::format("{}, record at byte {}", where, at);
    const auto op = static_cast<Opcode>(inner.u8());
    const std::uint64_t len = inner.u64();
    const std::uint8_t* body = inner.raw(len, "record");
    ByteCursor rc(body, len, input, rwhere);
    switch (op) {
      case Opcode::schema:
        register_schema(schemas, decode_schema(rc), input, rwhere);
        break;
      case Opcode::channel:
        register_channel(channels, schemas, decode_channel(rc), input, rwhere);
        break;
      case Opcode::message: {
        Message m = decode_message(rc);
        if (!channels.contains(m.channel_id))
          rc.fail(fmt::format("message on channel {} before its Channel record", m.channel_id));
        out.messages.push_back(std::move(m));
        break;
      }
      case Opcode::header:
      case Opcode::footer:
      case Opcode::chunk:
      case Opcode::message_index:
      case Opcode::chunk_index:
      case Opcode::attachment:
      case Opcode::attachment_index:
      case Opcode::statistics:
      case Opcode::metadata:
      case Opcode::metadata_index:
      case Opcode::summary_offset:
      case Opcode::data_end:
        rc.fail(fmt::format("record type 0x{:02x} is not allowed inside a chunk", static_cast<int>(op)));
      default:
        break;  // unknown opcodes are skipped (spec)
    }
  }
  return out;
}

// One step of a linear walk: handles the record at `pos`. Returns false at the end (DataEnd, or
// a cut when tolerated).
bool LinearWalker::step(LinearVisitor& v) {
  if (done_) return false;
  RawRecord rec;
  std::string why;
  const auto res = src_.read_record(pos_, rec, why, limits_.max_record_bytes);
  if (res != FileSource::Read::ok) {
    done_ = true;
    if (res == FileSource::Read::eof) why = "the file ends without a DataEnd record (recording interrupted)";
    cut_ = Truncation{pos_, src_.size(), why};
    if (!tolerate_)
      throw base::core::InputError(src_.name(), fmt::format("cut short at offset {}: {} (ave log recover salvages the complete "
                                                "chunks)",
                                                pos_, why));
    return false;
  }
  const std::string where = fmt::format("record at offset {}", rec.offset);
  ByteCursor c(rec.content.data(), rec.content.size(), src_.name(), where);
  if (rec.op != Opcode::data_end) {
    std::uint8_t head[9];
    head[0] = static_cast<std::uint8_t>(rec.op);
    for (int i = 0; i < 8; ++i) head[1 + i] = static_cast<std::uint8_t>(rec.content.size() >> (8 * i));
    crc_ = detail::crc32_update(crc_, head, 9);
    crc_ = detail::crc32_update(crc_, rec.content.data(), rec.content.size());
  }
  switch (rec.op) {
    case Opcode::schema:
      register_schema(schemas_, decode_schema(c), src_.name(), where);
      break;
    case Opcode::channel:
      register_channel(channels_, schemas_, decode_channel(c), src_.name(), where);
      break;
    case Opcode::message: {
      Message m = decode_message(c);
      if (!channels_.contains(m.channel_id))
        c.fail(fmt::format("message on channel {} before its Channel record", m.channel_id));
      v.on_loose_message(std::move(m), rec.offset, 9 + rec.content.size());
      break;
    }
    case Opcode::chunk:
      v.on_chunk(decode_chunk(rec, limits_, src_.name(), schemas_, channels_));
      break;
    case Opcode::metadata:
      v.on_metadata(decode_metadata(c), MetadataIndex{rec.offset, 9 + rec.content.size(), ""});
      break;
    case Opcode::data_end: {
      const std::uint32_t stored = c.u32();
      if (stored != 0 && stored != crc_)
        c.fail(fmt::format("data section CRC mismatch (stored {:08x}, computed {:08x})", stored, crc_));
      data_end_offset_ = rec.offset;
      done_ = true;
      pos_ = rec.offset + 9 + rec.content.size();
      return false;
    }
    case Opcode::header:
      c.fail("a second Header record");
    case Opcode::footer:
      c.fail("a Footer record before DataEnd");
    case Opcode::chunk_index:
    case Opcode::statistics:
    case Opcode::summary_offset:
    case Opcode::metadata_index:
    case Opcode::attachment_index:
      c.fail(fmt::format("summary record type 0x{:02x} in the data section", static_cast<int>(rec.op)));
    case Opcode::message_index:
    case Opcode::attachment:
    default:
      break;  // indexes are rebuilt from the chunks; attachments and unknown records are skipped
  }
  pos_ = rec.offset + 9 + rec.content.size();
  return true;
}

} // namespace detail

using detail::ChunkContents;
using detail::LinearVisitor;
using detail::LinearWalker;

struct McapReader::Impl {
  FileSource src;
  McapReaderOptions options;
  McapSummary summary;
  std::uint64_t header_end = 0;
  std::uint64_t data_end_offset = 0;  // indexed path: where DataEnd is
  bool use_index = false;
  bool has_statistics = false;
  bool has_footer = false;  // the file ends with a Footer record and the magic
  std::map<std::uint16_t, Schema> schemas;
  std::map<std::uint16_t, Channel> channels;
  std::deque<Message> pending;
  std::vector<Metadata> metadata_seen;
  std::optional<Truncation> truncation;

  // file order, linear path
  std::optional<LinearWalker> walker;
  // indexed path and log_time order: units (chunks, or loose messages) in the order to load them
  struct Unit {
    std::uint64_t offset = 0, length = 0, start = 0, end = 0;
    bool chunk = true;
  };
  std::vector<std::vector<Unit>> groups;  // log_time order: overlapping units, loaded together
  std::size_t next_group = 0;
  bool units_ready = false;
  std::uint64_t delivered = 0;
  bool finished = false;
  std::optional<Truncation> pending_cut;  // log_time order on a cut file: reported at the end

  Impl(const std::filesystem::path& p, McapReaderOptions o) : src(p), options(std::move(o)) {}

  void read_header();
  void read_summary();
  void load_unit(const Unit& u);
  void prepare_units();
  bool refill();
};

void McapReader::Impl::read_header() {
  summary.file_bytes = src.size();
  std::vector<std::uint8_t> magic;
  if (src.size() < mcap_magic.size() || !src.read_at(0, mcap_magic.size(), magic) ||
      !std::equal(magic.begin(), magic.end(), mcap_magic.begin()))
    throw base::core::InputError(src.name(), "not an MCAP file (no MCAP magic at offset 0)");
  RawRecord rec;
  std::string why;
  const auto res = src.read_record(mcap_magic.size(), rec, why, options.limits.max_record_bytes);
  if (res != FileSource::Read::ok)
    throw base::core::InputError(src.name(), fmt::format("offset 8: no complete Header record ({})",
                                             res == FileSource::Read::eof ? "file ends after the magic" : why));
  if (rec.op != Opcode::header)
    throw base::core::InputError(src.name(), fmt::format("offset 8: expected a Header record, found opcode 0x{:02x}",
                                             static_cast<int>(rec.op)));
  ByteCursor c(rec.content.data(), rec.content.size(), src.name(), "Header at offset 8");
  summary.header.profile = c.str();
  summary.header.library = c.str();
  header_end = 8 + 9 + rec.content.size();
  std::vector<std::uint8_t> tail;
  const std::uint64_t tail_bytes = 9 + 20 + mcap_magic.size();
  has_footer = src.size() >= header_end + tail_bytes && src.read_at(src.size() - tail_bytes, tail_bytes, tail) &&
               tail[0] == static_cast<std::uint8_t>(Opcode::footer) &&
               std::equal(mcap_magic.begin(), mcap_magic.end(), tail.begin() + 29);
}

// A linear walk that reached DataEnd: without a Footer and magic after it the file is still cut.
static std::optional<Truncation> missing_footer(const FileSource& src, bool has_footer, std::uint64_t pos) {
  if (has_footer) return std::nullopt;
  return Truncation{pos, src.size(), "the file ends after DataEnd without a Footer and magic"};
}

void McapReader::Impl::read_summary() {
  constexpr std::uint64_t footer_bytes = 9 + 20;
  const std::uint64_t size = src.size();
  const auto no_summary = [&](std::string why) { summary.summary_problem = std::move(why); };
  if (size < header_end + footer_bytes + mcap_magic.size()) return no_summary("no Footer (file too short)");
  std::vector<std::uint8_t> tail;
  const std::uint64_t footer_at = size - footer_bytes - mcap_magic.size();
  if (!src.read_at(footer_at, footer_bytes + mcap_magic.size(), tail)) return no_summary("cannot read the Footer");
  if (!std::equal(mcap_magic.begin(), mcap_magic.end(), tail.begin() + footer_bytes))
    return no_summary("no trailing magic (the recording did not finish)");
  const std::string fwhere = fmt::format("Footer at offset {}", footer_at);
  if (tail[0] != static_cast<std::uint8_t>(Opcode::footer) || detail::load_le(tail.data() + 1, 8) != 20)
    throw base::core::InputError(src.name(), fwhere + ": not a Footer record");
  const std::uint64_t summary_start = detail::load_le(tail.data() + 9, 8);
  const std::uint64_t summary_offset_start = detail::load_le(tail.data() + 17, 8);
  const auto summary_crc = static_cast<std::uint32_t>(detail::load_le(tail.data() + 25, 4));
  if (summary_start == 0) return no_summary("the file has no summary section");
  constexpr std::uint64_t data_end_bytes = 9 + 4;
  if (summary_start < header_end + data_end_bytes || summary_start > footer_at)
    throw base::core::InputError(src.name(), fmt::format("{}: summary start {} outside the file's data", fwhere, summary_start));
  if (summary_offset_start != 0 && (summary_offset_start < summary_start || summary_offset_start > footer_at))
    throw base::core::InputError(src.name(), fmt::format("{}: summary offset start {} outside the summary", fwhere,
                                             summary_offset_start));
  const std::uint64_t section = footer_at - summary_start;
  if (section > options.limits.max_summary_bytes)
    throw base::core::InputError(src.name(), fmt::format("{}: summary of {} bytes exceeds the limit of {}", fwhere, section,
                                             options.limits.max_summary_bytes));
  std::vector<std::uint8_t> bytes;
  if (!src.read_at(summary_start - data_end_bytes, section + data_end_bytes, bytes))
    throw base::core::InputError(src.name(), fwhere + ": cannot read the summary");
  if (summary_crc != 0) {
    std::uint32_t crc = detail::crc32(bytes.data() + data_end_bytes, section);
    crc = detail::crc32_update(crc, tail.data(), 25);
    if (crc != summary_crc)
      throw base::core::InputError(src.name(), fmt::format("{}: summary CRC mismatch (stored {:08x}, computed {:08x})", fwhere,
                                               summary_crc, crc));
  }
  data_end_offset = summary_start - data_end_bytes;
  if (bytes[0] != static_cast<std::uint8_t>(Opcode::data_end) || detail::load_le(bytes.data() + 1, 8) != 4)
    throw base::core::InputError(src.name(), fmt::format("offset {}: expected the DataEnd record before the summary",
                                             data_end_offset));
  ByteCursor c(bytes.data() + data_end_bytes, section, src.name(), "summary");
  while (!c.at_end()) {
    const std::uint64_t at = summary_start + c.position();
    const std::string where = fmt::format("summary record at offset {}", at);
    const auto op = static_cast<Opcode>(c.u8());
    const std::uint64_t len = c.u64();
    const std::uint8_t* body = c.raw(len, "record");
    ByteCursor rc(body, len, src.name(), where);
    switch (op) {
      case Opcode::schema:
        detail::register_schema(schemas, detail::decode_schema(rc), src.name(), where);
        break;
      case Opcode::channel:
        detail::register_channel(channels, schemas, detail::decode_channel(rc), src.name(), where);
        break;
      case Opcode::chunk_index: {
        ChunkIndex ci = detail::decode_chunk_index(rc);
        if (ci.chunk_start_offset < header_end || ci.chunk_length < 9 ||
            ci.chunk_length > data_end_offset - std::min(data_end_offset, ci.chunk_start_offset))
          rc.fail(fmt::format("chunk at {} of {} bytes lies outside the data section", ci.chunk_start_offset,
                              ci.chunk_length));
        summary.chunks.push_back(std::move(ci));
        break;
      }
      case Opcode::statistics:
        if (has_statistics) rc.fail("a second Statistics record");
        summary.statistics = detail::decode_statistics(rc);
        has_statistics = true;
        break;
      case Opcode::metadata_index: {
        MetadataIndex mi = detail::decode_metadata_index(rc);
        if (mi.offset < header_end || mi.length < 9 || mi.length > data_end_offset - std::min(data_end_offset, mi.offset))
          rc.fail("metadata index points outside the data section");
        summary.metadata_indexes.push_back(std::move(mi));
        break;
      }
      case Opcode::summary_offset:
      case Opcode::attachment_index:
        break;
      case Opcode::header:
      case Opcode::footer:
      case Opcode::message:
      case Opcode::chunk:
      case Opcode::message_index:
      case Opcode::attachment:
      case Opcode::metadata:
      case Opcode::data_end:
        rc.fail(fmt::format("record type 0x{:02x} is not allowed in the summary", static_cast<int>(op)));
      default:
        break;
    }
  }
  std::stable_sort(summary.chunks.begin(), summary.chunks.end(),
                   [](const ChunkIndex& a, const ChunkIndex& b) { return a.chunk_start_offset < b.chunk_start_offset; });
  summary.schemas = schemas;
  summary.channels = channels;
  summary.summary_intact = true;
  summary.summary_problem.clear();
}

void McapReader::Impl::load_unit(const Unit& u) {
  RawRecord rec;
  std::string why;
  if (src.read_record(u.offset, rec, why, options.limits.max_record_bytes) != FileSource::Read::ok)
    throw base::core::InputError(src.name(), fmt::format("offset {}: the index points at no complete record ({})", u.offset, why));
  if (9 + rec.content.size() != u.length)
    throw base::core::InputError(src.name(), fmt::format("offset {}: record length differs from the index", u.offset));
  if (u.chunk) {
    if (rec.op != Opcode::chunk)
      throw base::core::InputError(src.name(), fmt::format("offset {}: the chunk index points at no Chunk record", u.offset));
    ChunkContents cc = detail::decode_chunk(rec, options.limits, src.name(), schemas, channels);
    for (auto& m : cc.messages) pending.push_back(std::move(m));
  } else {
    ByteCursor c(rec.content.data(), rec.content.size(), src.name(), fmt::format("record at offset {}", u.offset));
    pending.push_back(detail::decode_message(c));
  }
}

// log_time order (and the indexed path): the units to load and how they group.
void McapReader::Impl::prepare_units() {
  units_ready = true;
  std::vector<Unit> units;
  if (use_index) {
    for (const auto& ci : summary.chunks)
      units.push_back(Unit{ci.chunk_start_offset, ci.chunk_length, ci.message_start_time, ci.message_end_time, true});
  } else {
    // A pre-pass over the data registers every Schema and Channel and finds the chunks.
    struct Collect final : LinearVisitor {
      std::vector<Unit>& units;
      explicit Collect(std::vector<Unit>& u) : units(u) {}
      void on_chunk(ChunkContents&& c) override {
        units.push_back(Unit{c.info.chunk_start_offset, c.info.chunk_length, c.info.message_start_time,
                             c.info.message_end_time, true});
      }
      void on_loose_message(Message&& m, std::uint64_t offset, std::uint64_t length) override {
        units.push_back(Unit{offset, length, m.log_time, m.log_time, false});
      }
    } collect(units);
    LinearWalker w(src, header_end, options.limits, true);
    while (w.step(collect)) {
    }
    if (w.cut()) pending_cut = w.cut();
    else pending_cut = missing_footer(src, has_footer, w.position());
    for (const auto& [id, s] : w.schemas()) schemas.emplace(id, s);
    for (const auto& [id, c] : w.channels()) channels.emplace(id, c);
  }
  if (options.order == ReadOrder::file) {
    for (const auto& u : units) groups.push_back({u});
    return;
  }
  std::vector<std::size_t> idx(units.size());
  std::iota(idx.begin(), idx.end(), std::size_t{0});
  std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return units[a].start < units[b].start; });
  std::uint64_t group_end = 0;
  for (std::size_t i : idx) {
    if (groups.empty() || units[i].start > group_end) {
      groups.emplace_back();
      group_end = units[i].end;
    }
    groups.back().push_back(units[i]);
    group_end = std::max(group_end, units[i].end);
  }
  // Within a group, load in file order so the stable sort keeps recorded order for equal times.
  for (auto& g : groups)
    std::sort(g.begin(), g.end(), [](const Unit& a, const Unit& b) { return a.offset < b.offset; });
}

bool McapReader::Impl::refill() {
  if (!units_ready) prepare_units();
  while (pending.empty()) {
    if (next_group >= groups.size()) return false;
    for (const auto& u : groups[next_group]) load_unit(u);
    ++next_group;
    if (options.order == ReadOrder::log_time)
      std::stable_sort(pending.begin(), pending.end(),
                       [](const Message& a, const Message& b) { return a.log_time < b.log_time; });
  }
  return true;
}

McapReader::McapReader(const std::filesystem::path& path, McapReaderOptions options)
    : impl_(std::make_unique<Impl>(path, std::move(options))) {
  Impl& s = *impl_;
  s.read_header();
  if (s.options.path != ReadPath::linear) s.read_summary();
  if (s.options.path == ReadPath::indexed && !s.summary.summary_intact)
    throw base::core::InputError(s.src.name(), "no intact summary to read through: " + s.summary.summary_problem);
  // A summary without chunk indexes but with messages means messages outside chunks: linear.
  s.use_index = s.summary.summary_intact &&
                (s.options.path == ReadPath::indexed || !s.summary.chunks.empty() ||
                 (s.has_statistics && s.summary.statistics.message_count == 0));
  if (!s.use_index && s.options.order == ReadOrder::file)
    s.walker.emplace(s.src, s.header_end, s.options.limits, s.options.tolerate_truncation);
}

McapReader::~McapReader() = default;
McapReader::McapReader(McapReader&&) noexcept = default;
McapReader& McapReader::operator=(McapReader&&) noexcept = default;

const McapSummary& McapReader::summary() const { return impl_->summary; }
bool McapReader::indexed() const { return impl_->use_index; }
const std::optional<Truncation>& McapReader::truncation() const { return impl_->truncation; }
const std::filesystem::path& McapReader::path() const { return impl_->src.path(); }

const Channel* McapReader::channel(std::uint16_t id) const {
  const auto& m = impl_->walker ? impl_->walker->channels() : impl_->channels;
  const auto it = m.find(id);
  return it == m.end() ? nullptr : &it->second;
}

const Schema* McapReader::schema(std::uint16_t id) const {
  const auto& m = impl_->walker ? impl_->walker->schemas() : impl_->schemas;
  const auto it = m.find(id);
  return it == m.end() ? nullptr : &it->second;
}

std::optional<Message> McapReader::next() {
  Impl& s = *impl_;
  if (s.finished) return std::nullopt;
  if (s.walker) {
    struct Push final : LinearVisitor {
      Impl& s;
      explicit Push(Impl& i) : s(i) {}
      void on_chunk(ChunkContents&& c) override {
        for (auto& m : c.messages) s.pending.push_back(std::move(m));
      }
      void on_loose_message(Message&& m, std::uint64_t, std::uint64_t) override { s.pending.push_back(std::move(m)); }
      void on_metadata(Metadata&& m, const MetadataIndex&) override { s.metadata_seen.push_back(std::move(m)); }
    } push(s);
    while (s.pending.empty()) {
      bool more = false;
      try {
        more = s.walker->step(push);
      } catch (...) {
        s.finished = true;
        throw;
      }
      if (!more) {
        if (s.walker->cut()) s.truncation = s.walker->cut();
        else if (!s.truncation && (s.truncation = missing_footer(s.src, s.has_footer, s.walker->position())) &&
                 !s.options.tolerate_truncation)
          throw base::core::InputError(s.src.name(), fmt::format("cut short at offset {}: {}", s.truncation->valid_bytes,
                                                     s.truncation->reason));
        if (s.pending.empty()) {
          s.finished = true;
          return std::nullopt;
        }
      }
    }
  } else if (!s.refill()) {
    s.finished = true;
    if (s.use_index && s.has_statistics && s.options.order == ReadOrder::file &&
        s.delivered != s.summary.statistics.message_count)
      throw base::core::InputError(s.src.name(), fmt::format("the summary counts {} messages but the chunks hold {}",
                                                 s.summary.statistics.message_count, s.delivered));
    if (s.pending_cut) {
      s.truncation = s.pending_cut;
      if (!s.options.tolerate_truncation)
        throw base::core::InputError(s.src.name(), fmt::format("cut short at offset {}: {}", s.pending_cut->valid_bytes,
                                                   s.pending_cut->reason));
    }
    return std::nullopt;
  }
  Message m = std::move(s.pending.front());
  s.pending.pop_front();
  ++s.delivered;
  return m;
}

std::vector<Metadata> McapReader::metadata() {
  Impl& s = *impl_;
  if (!s.use_index) return s.metadata_seen;
  std::vector<Metadata> out;
  for (const auto& mi : s.summary.metadata_indexes) {
    RawRecord rec;
    std::string why;
    if (s.src.read_record(mi.offset, rec, why, s.options.limits.max_record_bytes) != FileSource::Read::ok ||
        rec.op != Opcode::metadata || 9 + rec.content.size() != mi.length)
      throw base::core::InputError(s.src.name(), fmt::format("offset {}: the metadata index points at no Metadata record", mi.offset));
    ByteCursor c(rec.content.data(), rec.content.size(), s.src.name(), fmt::format("Metadata at offset {}", mi.offset));
    out.push_back(detail::decode_metadata(c));
  }
  return out;
}

McapSummary McapReader::scan() {
  Impl& s = *impl_;
  McapSummary out;
  out.header = s.summary.header;
  out.file_bytes = s.src.size();
  out.summary_intact = s.summary.summary_intact;
  out.summary_problem = s.summary.summary_problem;
  struct Build final : LinearVisitor {
    McapSummary& out;
    explicit Build(McapSummary& o) : out(o) {}
    void count(const Message& m) {
      Statistics& st = out.statistics;
      if (st.message_count == 0) st.message_start_time = st.message_end_time = m.log_time;
      st.message_start_time = std::min(st.message_start_time, m.log_time);
      st.message_end_time = std::max(st.message_end_time, m.log_time);
      ++st.message_count;
      ++st.channel_message_counts[m.channel_id];
    }
    void on_chunk(ChunkContents&& c) override {
      for (const auto& m : c.messages) count(m);
      out.chunks.push_back(std::move(c.info));
      ++out.statistics.chunk_count;
    }
    void on_loose_message(Message&& m, std::uint64_t, std::uint64_t) override { count(m); }
    void on_metadata(Metadata&& m, const MetadataIndex& where) override {
      out.metadata_indexes.push_back(MetadataIndex{where.offset, where.length, m.name});
      ++out.statistics.metadata_count;
    }
  } build(out);
  LinearWalker w(s.src, s.header_end, s.options.limits, s.options.tolerate_truncation);
  while (w.step(build)) {
  }
  out.truncation = w.cut();
  if (!out.truncation) {
    out.truncation = missing_footer(s.src, s.has_footer, w.position());
    if (out.truncation && !s.options.tolerate_truncation)
      throw base::core::InputError(s.src.name(), fmt::format("cut short at offset {}: {}", out.truncation->valid_bytes,
                                                 out.truncation->reason));
  }
  out.schemas = w.schemas();
  out.channels = w.channels();
  out.statistics.schema_count = static_cast<std::uint16_t>(out.schemas.size());
  out.statistics.channel_count = static_cast<std::uint32_t>(out.channels.size());

  if (s.summary.summary_intact) {
    const auto disagree = [&](const std::string& what) {
      throw base::core::InputError(s.src.name(), "the summary disagrees with the data: " + what);
    };
    if (w.data_end_offset() != s.data_end_offset) disagree("DataEnd offset");
    const Statistics& a = s.summary.statistics;
    const Statistics& b = out.statistics;
    if (s.has_statistics &&
        (a.message_count != b.message_count || a.chunk_count != b.chunk_count ||
         a.channel_message_counts != b.channel_message_counts || a.message_start_time != b.message_start_time ||
         a.message_end_time != b.message_end_time))
      disagree(fmt::format("statistics ({} messages in {} chunks stated, {} in {} found)", a.message_count,
                           a.chunk_count, b.message_count, b.chunk_count));
    if (s.summary.chunks.size() != out.chunks.size()) disagree("number of chunk indexes");
    for (std::size_t i = 0; i < out.chunks.size(); ++i) {
      const ChunkIndex& x = s.summary.chunks[i];
      const ChunkIndex& y = out.chunks[i];
      if (x.chunk_start_offset != y.chunk_start_offset || x.chunk_length != y.chunk_length ||
          x.message_start_time != y.message_start_time || x.message_end_time != y.message_end_time ||
          x.compression != y.compression || x.compressed_size != y.compressed_size ||
          x.uncompressed_size != y.uncompressed_size)
        disagree(fmt::format("chunk index {} (offset {})", i, x.chunk_start_offset));
      out.chunks[i].message_index_offsets = x.message_index_offsets;
      out.chunks[i].message_index_length = x.message_index_length;
    }
    // The summary also lists channels that never got a message; those in the data must match it.
    for (const auto& [id, c] : out.channels)
      if (!s.summary.channels.contains(id) || !(s.summary.channels.at(id) == c)) disagree(fmt::format("channel {}", id));
    for (const auto& [id, sc] : out.schemas)
      if (!s.summary.schemas.contains(id) || !(s.summary.schemas.at(id) == sc)) disagree(fmt::format("schema {}", id));
    out.channels = s.summary.channels;
    out.schemas = s.summary.schemas;
    out.statistics.schema_count = static_cast<std::uint16_t>(out.schemas.size());
    out.statistics.channel_count = static_cast<std::uint32_t>(out.channels.size());
  }
  return out;
}

} // namespace ave::ingest::recording
