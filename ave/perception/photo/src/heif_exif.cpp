// HEIF EXIF via libheif: used when Exiv2 0.27 cannot read a HEIF file's metadata itself.
#include "photo_reader_detail.hpp"

#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>

#ifdef AVE_PHOTO_HAVE_LIBHEIF
#include <libheif/heif.h>
#endif

namespace ave::perception::photo::detail {

bool looks_like_bmff(std::span<const std::uint8_t> bytes) {
  return bytes.size() >= 12 && std::memcmp(bytes.data() + 4, "ftyp", 4) == 0;
}

#ifdef AVE_PHOTO_HAVE_LIBHEIF
bool have_libheif() { return true; }

std::optional<std::vector<std::uint8_t>> heif_exif_block(std::span<const std::uint8_t> bytes,
                                                         int& width_px, int& height_px) {
  std::unique_ptr<heif_context, decltype(&heif_context_free)> ctx(heif_context_alloc(), &heif_context_free);
  if (!ctx) throw std::runtime_error("libheif: out of memory");
  heif_error err = heif_context_read_from_memory_without_copy(ctx.get(), bytes.data(), bytes.size(), nullptr);
  if (err.code != heif_error_Ok) throw std::runtime_error(std::string("libheif: ") + err.message);
  heif_image_handle* raw_handle = nullptr;
  err = heif_context_get_primary_image_handle(ctx.get(), &raw_handle);
  if (err.code != heif_error_Ok) throw std::runtime_error(std::string("libheif: ") + err.message);
  std::unique_ptr<heif_image_handle, decltype(&heif_image_handle_release)> handle(raw_handle,
                                                                                  &heif_image_handle_release);
  // The coded size from the 'ispe' property, before the file's own transforms (irot/imir/clap):
  // the size Exiv2's BMFF reader and exiftool (File:ImageWidth) report, to which the EXIF
  // Orientation then applies. heif_image_handle_get_width would give the size after irot, and
  // applying an iPhone's EXIF Orientation 6 on top of its irot would rotate twice.
  width_px = heif_image_handle_get_ispe_width(handle.get());
  height_px = heif_image_handle_get_ispe_height(handle.get());
  heif_item_id id = 0;
  if (heif_image_handle_get_list_of_metadata_block_IDs(handle.get(), "Exif", &id, 1) < 1) return std::nullopt;
  const std::size_t size = heif_image_handle_get_metadata_size(handle.get(), id);
  if (size < 4 || size > max_photo_file_bytes) return std::nullopt;
  std::vector<std::uint8_t> block(size);
  err = heif_image_handle_get_metadata(handle.get(), id, block.data());
  if (err.code != heif_error_Ok) throw std::runtime_error(std::string("libheif: ") + err.message);
  // ISO/IEC 23008-12 Annex A: the Exif item starts with a 4-byte big-endian offset to the TIFF
  // header, counted from the end of those 4 bytes.
  const std::uint32_t off = (std::uint32_t{block[0]} << 24) | (std::uint32_t{block[1]} << 16) |
                            (std::uint32_t{block[2]} << 8) | std::uint32_t{block[3]};
  if (off > size - 4) throw std::runtime_error("HEIF Exif item: TIFF header offset past the item's end");
  block.erase(block.begin(), block.begin() + 4 + static_cast<std::ptrdiff_t>(off));
  return block;
}
#else
bool have_libheif() { return false; }
std::optional<std::vector<std::uint8_t>> heif_exif_block(std::span<const std::uint8_t>, int&, int&) {
  return std::nullopt;
}
#endif

}  // namespace ave::perception::photo::detail
