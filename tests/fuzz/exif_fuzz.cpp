// libFuzzer target: arbitrary bytes through read_photo_metadata. The only acceptable outcomes are
// a result or ave::base::core::InputError; anything else (crash, sanitizer report, hang, other exception)
// is a bug.
#include "ave/base/core/error.hpp"
#include "ave/base/core/json_text.hpp"
#include "ave/perception/photo/photo_metadata.hpp"

#include <cstddef>
#include <cstdint>
#include <span>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const auto m = ave::perception::photo::read_photo_metadata(std::span<const std::uint8_t>(data, size), "fuzz-input");
    (void)ave::base::core::json_text(ave::perception::photo::to_exif_json(m));
  } catch (const ave::base::core::InputError&) {
  }
  return 0;
}
