// libFuzzer target: arbitrary bytes through read_photo_metadata. The only acceptable outcomes are
// a result or ave::InputError; anything else (crash, sanitizer report, hang, other exception)
// is a bug.
#include "ave/core/error.hpp"
#include "ave/core/json_text.hpp"
#include "ave/photo/photo_metadata.hpp"

#include <cstddef>
#include <cstdint>
#include <span>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const auto m = ave::photo::read_photo_metadata(std::span<const std::uint8_t>(data, size), "fuzz-input");
    (void)ave::json_text(ave::photo::to_exif_json(m));
  } catch (const ave::InputError&) {
  }
  return 0;
}
