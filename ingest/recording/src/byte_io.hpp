#pragma once
// Little-endian encoding of MCAP fields, and a bounds-checked cursor for decoding them. Every read
// checks the remaining length first, so a corrupt length can never read or allocate past the
// record it belongs to.
#include "ave/base/core/error.hpp"
#include "ingest/recording/mcap_types.hpp"

#include <fmt/format.h>

#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace ave::ingest::recording::detail {

class ByteWriter {
public:
  explicit ByteWriter(std::vector<std::uint8_t>& buffer) : buf_(buffer) {}

  void u8(std::uint8_t v) { buf_.push_back(v); }
  void u16(std::uint16_t v) { put_le(v, 2); }
  void u32(std::uint32_t v) { put_le(v, 4); }
  void u64(std::uint64_t v) { put_le(v, 8); }
  void bytes(const void* data, std::size_t n) {
    const auto* p = static_cast<const std::uint8_t*>(data);
    buf_.insert(buf_.end(), p, p + n);
  }
  // uint32 byte length, then the bytes.
  void str(std::string_view s) {
    u32(static_cast<std::uint32_t>(s.size()));
    bytes(s.data(), s.size());
  }
  void string_map(const std::map<std::string, std::string>& m) {
    const std::size_t len_at = begin_u32_length();
    for (const auto& [k, v] : m) {
      str(k);
      str(v);
    }
    end_u32_length(len_at);
  }
  // Opcode and a uint64 length placeholder; returns where the length goes.
  std::size_t begin_record(Opcode op) {
    u8(static_cast<std::uint8_t>(op));
    const std::size_t at = buf_.size();
    u64(0);
    return at;
  }
  void end_record(std::size_t length_at) { patch_le(length_at, buf_.size() - length_at - 8, 8); }
  std::size_t begin_u32_length() {
    const std::size_t at = buf_.size();
    u32(0);
    return at;
  }
  void end_u32_length(std::size_t at) { patch_le(at, buf_.size() - at - 4, 4); }
  std::size_t size() const { return buf_.size(); }

private:
  void put_le(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) buf_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void patch_le(std::size_t at, std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) buf_[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  std::vector<std::uint8_t>& buf_;
};

inline std::uint64_t load_le(const std::uint8_t* p, int n) {
  std::uint64_t v = 0;
  for (int i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return v;
}

// Decodes fields of one record. `base_offset` is the file offset of data[0] (or, inside a chunk,
// the chunk's file offset: errors then name "chunk at N, byte M"), used only for messages.
class ByteCursor {
public:
  ByteCursor(const std::uint8_t* data, std::size_t size, const std::string& input, std::string where)
      : p_(data), n_(size), input_(input), where_(std::move(where)) {}

  std::size_t remaining() const { return n_ - pos_; }
  std::size_t position() const { return pos_; }
  bool at_end() const { return pos_ == n_; }

  std::uint8_t u8() { return static_cast<std::uint8_t>(take(1)); }
  std::uint16_t u16() { return static_cast<std::uint16_t>(take(2)); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(take(4)); }
  std::uint64_t u64() { return take(8); }
  std::string str() {
    const std::uint32_t len = u32();
    need(len, "string");
    std::string s(reinterpret_cast<const char*>(p_ + pos_), len);
    pos_ += len;
    return s;
  }
  // A view of the next n bytes (checked), advancing past them.
  const std::uint8_t* raw(std::uint64_t n, const char* what) {
    need(n, what);
    const std::uint8_t* at = p_ + pos_;
    pos_ += static_cast<std::size_t>(n);
    return at;
  }
  std::map<std::string, std::string> string_map() {
    const std::uint32_t len = u32();
    need(len, "map");
    const std::size_t end = pos_ + len;
    std::map<std::string, std::string> m;
    ByteCursor inner(p_ + pos_, len, input_, where_);
    while (!inner.at_end()) {
      std::string k = inner.str();
      std::string v = inner.str();
      if (!m.emplace(std::move(k), std::move(v)).second) fail("duplicate key in map");
    }
    pos_ = end;
    return m;
  }
  // Map<uint16, uint64> (ChunkIndex message_index_offsets, Statistics channel_message_counts).
  std::map<std::uint16_t, std::uint64_t> u16_u64_map() {
    const std::uint32_t len = u32();
    need(len, "map");
    if (len % 10 != 0) fail("map<uint16,uint64> length is not a multiple of 10");
    std::map<std::uint16_t, std::uint64_t> m;
    for (std::uint32_t i = 0; i < len / 10; ++i) {
      const std::uint16_t k = u16();
      const std::uint64_t v = u64();
      if (!m.emplace(k, v).second) fail("duplicate key in map");
    }
    return m;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw base::core::InputError(input_, fmt::format("{}: {}", where_, what));
  }

private:
  void need(std::uint64_t n, const char* what) const {
    if (n > remaining())
      fail(fmt::format("{} of {} bytes runs past the end of the record ({} bytes left)", what, n, remaining()));
  }
  std::uint64_t take(int n) {
    need(static_cast<std::uint64_t>(n), "field");
    const std::uint64_t v = load_le(p_ + pos_, n);
    pos_ += static_cast<std::size_t>(n);
    return v;
  }
  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t pos_ = 0;
  const std::string& input_;
  std::string where_;
};

} // namespace ave::ingest::recording::detail
