#pragma once
// SHA-256 (FIPS 180-4), the content hash that names every image in the store. Computed by
// OpenSSL's libcrypto (EVP); its types stay out of this header.
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>

struct evp_md_ctx_st;  // OpenSSL's EVP_MD_CTX

namespace ave::ingest::store {

using Sha256Digest = std::array<std::uint8_t, 32>;

// Incremental hasher: update() any number of times, then finish() once.
// Copying copies the state so far; a moved-from hasher throws std::logic_error when used.
// std::bad_alloc when libcrypto cannot allocate, std::runtime_error when it fails otherwise.
class Sha256 {
public:
  Sha256();
  Sha256(const Sha256& other);
  Sha256& operator=(const Sha256& other);
  Sha256(Sha256&& other) noexcept;
  Sha256& operator=(Sha256&& other) noexcept;
  ~Sha256();

  void update(std::span<const std::uint8_t> bytes);
  void update(std::string_view text);
  // Returns the digest; the object must not be updated afterwards (throws std::logic_error).
  Sha256Digest finish();

private:
  evp_md_ctx_st* ctx_ = nullptr;
  bool finished_ = false;
};

Sha256Digest sha256(std::span<const std::uint8_t> bytes);
// Lower-case hexadecimal, 64 characters.
std::string to_hex(const Sha256Digest& digest);
std::string sha256_hex(std::span<const std::uint8_t> bytes);
// Hashes a file by streaming it. Throws ave::base::core::InputError(file, why) when it cannot be read.
std::string sha256_file_hex(const std::filesystem::path& file);
// True when `text` is 64 lower-case hexadecimal characters.
bool is_sha256_hex(std::string_view text);

} // namespace ave::ingest::store
