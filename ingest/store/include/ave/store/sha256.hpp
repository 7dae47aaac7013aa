#pragma once
// SHA-256 (FIPS 180-4), the content hash that names every image in the store.
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>

namespace ave::store {

using Sha256Digest = std::array<std::uint8_t, 32>;

// Incremental hasher: update() any number of times, then finish() once.
class Sha256 {
public:
  Sha256();
  void update(std::span<const std::uint8_t> bytes);
  void update(std::string_view text);
  // Returns the digest; the object must not be updated afterwards (throws std::logic_error).
  Sha256Digest finish();

private:
  void compress(const std::uint8_t* block);
  std::array<std::uint32_t, 8> h_{};
  std::array<std::uint8_t, 64> buffer_{};
  std::size_t buffered_ = 0;
  std::uint64_t total_bytes_ = 0;
  bool finished_ = false;
};

Sha256Digest sha256(std::span<const std::uint8_t> bytes);
// Lower-case hexadecimal, 64 characters.
std::string to_hex(const Sha256Digest& digest);
std::string sha256_hex(std::span<const std::uint8_t> bytes);
// Hashes a file by streaming it. Throws ave::InputError(file, why) when it cannot be read.
std::string sha256_file_hex(const std::filesystem::path& file);
// True when `text` is 64 lower-case hexadecimal characters.
bool is_sha256_hex(std::string_view text);

} // namespace ave::store
