#pragma once
// Standard base64 (RFC 4648, with padding), as JSON carries bytes (foxglove.CompressedImage.data).
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace ave::ingest::recording::detail {

std::string base64_encode(const std::uint8_t* data, std::size_t size);
// Strict: length a multiple of 4, padding only at the end, no other characters. nullopt if not.
std::optional<std::vector<std::uint8_t>> base64_decode(std::string_view text);

} // namespace ave::ingest::recording::detail
