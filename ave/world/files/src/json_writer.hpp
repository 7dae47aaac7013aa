#pragma once
// A minimal streaming JSON writer for the glTF exporter: it appends compact JSON text to a
// std::string without building a document tree. A city's glTF has hundreds of thousands of
// accessors and tag objects; a DOM (tinygltf's Model, then nlohmann::json) costs several
// allocations per value and most of the export time, while the text itself is written once.
//
// Output matches nlohmann::json::dump() for what the exporter writes: strings are escaped the
// same way (", \, control characters; other UTF-8 passes through), doubles are the shortest
// text that reads back to the same value and always carry a '.' or an exponent, so that a reader
// keeps them as real numbers; non-finite doubles become null. Where nlohmann would throw on
// invalid UTF-8, each invalid byte becomes U+FFFD so that one bad OSM tag cannot fail an export.
#include <fmt/format.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <iterator>
#include <string>
#include <string_view>
#include <vector>

namespace ave::world::files::detail {

class JsonWriter {
public:
  explicit JsonWriter(std::string& out) : out_(out) {}

  JsonWriter& begin_object() {
    prefix();
    out_ += '{';
    first_.push_back(true);
    return *this;
  }
  JsonWriter& end_object() {
    out_ += '}';
    first_.pop_back();
    return *this;
  }
  JsonWriter& begin_array() {
    prefix();
    out_ += '[';
    first_.push_back(true);
    return *this;
  }
  JsonWriter& end_array() {
    out_ += ']';
    first_.pop_back();
    return *this;
  }
  JsonWriter& key(std::string_view k) {
    comma();
    append_string(out_, k);
    out_ += ':';
    after_key_ = true;
    return *this;
  }
  JsonWriter& value(std::string_view s) {
    prefix();
    append_string(out_, s);
    return *this;
  }
  JsonWriter& value(const char* s) { return value(std::string_view(s)); }
  JsonWriter& value(const std::string& s) { return value(std::string_view(s)); }
  JsonWriter& value(bool b) {
    prefix();
    out_ += b ? "true" : "false";
    return *this;
  }
  JsonWriter& value(int v) { return integer(static_cast<std::int64_t>(v)); }
  JsonWriter& value(std::size_t v) {
    prefix();
    fmt::format_to(std::back_inserter(out_), "{}", v);
    return *this;
  }
  JsonWriter& value(double d) {
    prefix();
    append_double(out_, d);
    return *this;
  }
  // Raw, already valid JSON text (e.g. a value written by another JsonWriter).
  JsonWriter& raw_value(std::string_view json) {
    prefix();
    out_ += json;
    return *this;
  }

  template <typename T>
  JsonWriter& member(std::string_view k, const T& v) {
    key(k);
    return value(v);
  }

  static void append_double(std::string& out, double d) {
    if (!std::isfinite(d)) {
      out += "null";
      return;
    }
    const std::size_t start = out.size();
    fmt::format_to(std::back_inserter(out), "{}", d);
    if (out.find_first_of(".e", start) == std::string::npos) out += ".0";
  }

  static void append_string(std::string& out, std::string_view s) {
    out += '"';
    std::size_t i = 0;
    const std::size_t n = s.size();
    while (i < n) {
      // The run of bytes that pass through unchanged, appended in one go.
      std::size_t j = i;
      while (j < n) {
        const auto c = static_cast<unsigned char>(s[j]);
        if (c < 0x20 || c == '"' || c == '\\' || c >= 0x80) break;
        ++j;
      }
      out.append(s.data() + i, j - i);
      i = j;
      if (i == n) break;
      const auto c = static_cast<unsigned char>(s[i]);
      if (c >= 0x80) {
        const std::size_t len = utf8_sequence_length(s, i);
        if (len == 0) {
          out += "\xEF\xBF\xBD";  // U+FFFD REPLACEMENT CHARACTER
          ++i;
        } else {
          out.append(s.data() + i, len);
          i += len;
        }
        continue;
      }
      switch (c) {
        case '"': out += "\\\""; break;
        case '\\': out += "\\\\"; break;
        case '\b': out += "\\b"; break;
        case '\f': out += "\\f"; break;
        case '\n': out += "\\n"; break;
        case '\r': out += "\\r"; break;
        case '\t': out += "\\t"; break;
        default: fmt::format_to(std::back_inserter(out), "\\u{:04x}", static_cast<unsigned>(c)); break;
      }
      ++i;
    }
    out += '"';
  }

private:
  // The length of the well-formed UTF-8 sequence starting at s[i] (a byte >= 0x80), or 0.
  static std::size_t utf8_sequence_length(std::string_view s, std::size_t i) {
    const auto b = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
    const auto cont = [&](std::size_t k) { return k < s.size() && (b(k) & 0xC0) == 0x80; };
    const unsigned char c = b(i);
    if (c >= 0xC2 && c <= 0xDF) return cont(i + 1) ? 2 : 0;
    if (c >= 0xE0 && c <= 0xEF) {
      if (i + 1 >= s.size()) return 0;
      const unsigned char c1 = b(i + 1);
      const bool ok1 = c == 0xE0 ? (c1 >= 0xA0 && c1 <= 0xBF) : c == 0xED ? (c1 >= 0x80 && c1 <= 0x9F) : cont(i + 1);
      return ok1 && cont(i + 2) ? 3 : 0;
    }
    if (c >= 0xF0 && c <= 0xF4) {
      if (i + 1 >= s.size()) return 0;
      const unsigned char c1 = b(i + 1);
      const bool ok1 = c == 0xF0 ? (c1 >= 0x90 && c1 <= 0xBF) : c == 0xF4 ? (c1 >= 0x80 && c1 <= 0x8F) : cont(i + 1);
      return ok1 && cont(i + 2) && cont(i + 3) ? 4 : 0;
    }
    return 0;
  }

  void comma() {
    if (first_.empty()) return;
    if (!first_.back()) out_ += ',';
    first_.back() = false;
  }
  void prefix() {
    if (after_key_) {
      after_key_ = false;
      return;
    }
    comma();
  }
  JsonWriter& integer(std::int64_t v) {
    prefix();
    fmt::format_to(std::back_inserter(out_), "{}", v);
    return *this;
  }

  std::string& out_;
  std::vector<bool> first_;
  bool after_key_ = false;
};

} // namespace ave::world::files::detail
