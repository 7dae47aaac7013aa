#include "base64.hpp"

#include <openssl/evp.h>

#include <algorithm>
#include <cstddef>

namespace ave::ingest::recording::detail {
namespace {

// EVP_{En,De}codeBlock take an int length: larger inputs go through in pieces that are whole
// base64 quanta (3 bytes in, 4 characters out).
constexpr std::size_t kEncodePieceBytes = std::size_t{3} << 28;
constexpr std::size_t kDecodePieceChars = std::size_t{4} << 28;

bool in_alphabet(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '+' || c == '/';
}

} // namespace

std::string base64_encode(const std::uint8_t* data, std::size_t size) {
  // +1: EVP_EncodeBlock writes a terminating NUL after the last quantum.
  std::string out((size + 2) / 3 * 4 + 1, '\0');
  auto* t = reinterpret_cast<unsigned char*>(out.data());
  for (std::size_t done = 0; done < size;) {
    const std::size_t n = std::min(size - done, kEncodePieceBytes);
    t += EVP_EncodeBlock(t, data + done, static_cast<int>(n));
    done += n;
  }
  out.pop_back();
  return out;
}

std::optional<std::vector<std::uint8_t>> base64_decode(std::string_view text) {
  // EVP_DecodeBlock is lenient where this contract is strict: it skips leading blanks and
  // trailing non-base64 characters, decodes '=' anywhere as zero bits and counts padding as
  // output bytes. So the text is checked here first and the padding taken off the result.
  if (text.size() % 4 != 0) return std::nullopt;
  std::size_t pad = 0;
  if (!text.empty() && text.back() == '=') pad = text[text.size() - 2] == '=' ? 2 : 1;
  const std::size_t data_chars = text.size() - pad;
  for (std::size_t i = 0; i < data_chars; ++i)
    if (!in_alphabet(text[i])) return std::nullopt;  // '=' before the last quantum's end included

  std::vector<std::uint8_t> out(text.size() / 4 * 3);
  auto* t = out.data();
  const auto* f = reinterpret_cast<const unsigned char*>(text.data());
  for (std::size_t done = 0; done < text.size();) {
    const std::size_t n = std::min(text.size() - done, kDecodePieceChars);
    const int got = EVP_DecodeBlock(t, f + done, static_cast<int>(n));
    if (got < 0) return std::nullopt;
    t += got;
    done += n;
  }
  out.erase(out.end() - static_cast<std::ptrdiff_t>(pad), out.end());
  return out;
}

} // namespace ave::ingest::recording::detail
