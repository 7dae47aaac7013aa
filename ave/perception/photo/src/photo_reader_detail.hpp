#pragma once
// Internal interfaces between the reader's translation units.
#include "ave/perception/photo/photo_metadata.hpp"

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace ave::perception::photo::detail {

std::optional<Intrinsics> derive_intrinsics(const PhotoMetadata& m, std::vector<std::string>* warnings);

// True when the bytes start like an ISO BMFF (HEIF/HEIC/AVIF) file: a box whose type is "ftyp".
bool looks_like_bmff(std::span<const std::uint8_t> bytes);

// The raw EXIF block of a HEIF file (a TIFF header and IFDs, offset header already removed),
// via libheif; nullopt when the file has none. Throws std::runtime_error on a file libheif cannot
// parse. Only built with libheif (AVE_PHOTO_HAVE_LIBHEIF); otherwise returns nullopt.
std::optional<std::vector<std::uint8_t>> heif_exif_block(std::span<const std::uint8_t> bytes,
                                                         int& width_px, int& height_px);
bool have_libheif();

}  // namespace ave::perception::photo::detail
