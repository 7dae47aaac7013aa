#pragma once
// Reading an MCAP file as untrusted input: positioned reads bounded by the file size, record
// framing, chunk decoding, and the linear walk shared by McapReader and recover().
#include "ingest/recording/mcap_reader.hpp"

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace ave::ingest::recording::detail {

struct RawRecord {
  Opcode op = Opcode::header;
  std::uint64_t offset = 0;  // of the opcode
  std::vector<std::uint8_t> content;
};

// An open file, read with pread. Not copyable; closes on destruction.
class FileSource {
public:
  explicit FileSource(const std::filesystem::path& path);  // InputError when it cannot be opened
  ~FileSource();
  FileSource(FileSource&& other) noexcept;
  FileSource& operator=(FileSource&& other) noexcept;
  FileSource(const FileSource&) = delete;
  FileSource& operator=(const FileSource&) = delete;

  std::uint64_t size() const { return size_; }
  const std::string& name() const { return name_; }
  const std::filesystem::path& path() const { return path_; }

  // Reads [offset, offset+n) into out; false if that range is not inside the file. Throws
  // InputError on an I/O error.
  bool read_at(std::uint64_t offset, std::uint64_t n, std::vector<std::uint8_t>& out) const;

  enum class Read { ok, eof, torn };
  // The record at `offset`: eof when offset is the end of the file, torn (with why) when the
  // file ends inside it. Its length is checked against the file size and `max_record_bytes`
  // (InputError) before the content is read.
  Read read_record(std::uint64_t offset, RawRecord& rec, std::string& why, std::uint64_t max_record_bytes) const;

private:
  std::filesystem::path path_;
  std::string name_;
  int fd_ = -1;
  std::uint64_t size_ = 0;
};

struct ChunkContents {
  ChunkIndex info;  // offsets, times, sizes (message index fields left empty)
  std::vector<Message> messages;
};

void register_schema(std::map<std::uint16_t, Schema>& schemas, Schema s, const std::string& input,
                     const std::string& where);
void register_channel(std::map<std::uint16_t, Channel>& channels, const std::map<std::uint16_t, Schema>& schemas,
                      Channel c, const std::string& input, const std::string& where);
// Decompresses and CRC-checks a Chunk record, registering the Schemas and Channels it holds.
ChunkContents decode_chunk(const RawRecord& rec, const McapReaderLimits& limits, const std::string& input,
                           std::map<std::uint16_t, Schema>& schemas, std::map<std::uint16_t, Channel>& channels);

class LinearVisitor {
public:
  virtual ~LinearVisitor() = default;
  virtual void on_chunk(ChunkContents&& chunk) = 0;
  virtual void on_loose_message(Message&& message, std::uint64_t offset, std::uint64_t length) = 0;
  virtual void on_metadata(Metadata&&, const MetadataIndex&) {}
};

// Walks the data section record by record from `start` (just after the Header).
class LinearWalker {
public:
  LinearWalker(const FileSource& src, std::uint64_t start, McapReaderLimits limits, bool tolerate_truncation)
      : src_(src), limits_(limits), tolerate_(tolerate_truncation), pos_(start) {
    // The data section CRC covers the magic and Header too.
    std::vector<std::uint8_t> head;
    if (src.read_at(0, start, head)) crc_ = crc32_of(head);
  }
  // Handles one record; false once DataEnd is reached or the file is cut (cut() then says
  // where; without tolerate_truncation the cut throws InputError instead).
  bool step(LinearVisitor& v);

  std::uint64_t position() const { return pos_; }
  const std::optional<Truncation>& cut() const { return cut_; }
  std::uint64_t data_end_offset() const { return data_end_offset_; }
  const std::map<std::uint16_t, Schema>& schemas() const { return schemas_; }
  const std::map<std::uint16_t, Channel>& channels() const { return channels_; }

private:
  static std::uint32_t crc32_of(const std::vector<std::uint8_t>& v);
  const FileSource& src_;
  McapReaderLimits limits_;
  bool tolerate_;
  std::uint64_t pos_;
  std::uint32_t crc_ = 0;
  bool done_ = false;
  std::uint64_t data_end_offset_ = 0;
  std::optional<Truncation> cut_;
  std::map<std::uint16_t, Schema> schemas_;
  std::map<std::uint16_t, Channel> channels_;
};

} // namespace ave::ingest::recording::detail
