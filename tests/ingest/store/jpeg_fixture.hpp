#pragma once
// Small valid JPEGs with EXIF written by hand (no encoder needed): an 8x8 grey baseline image, an
// APP1 Exif segment (IFD0 Make/Model/Orientation, Exif IFD times and focal lengths, GPS IFD), a COM
// segment that makes every file distinct, and optional padding so files have a chosen size.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace ave::test {

struct JpegSpec {
  std::string make = "AVE", model = "TestCam";
  std::string datetime_original = "2023:06:01 12:00:00";  // EXIF "YYYY:MM:DD HH:MM:SS"
  std::optional<std::string> offset_time;                  // "+02:00"
  double focal_length_mm = 4.2;
  int focal_35mm = 26;
  int pixel_width = 4000, pixel_height = 3000;
  std::optional<double> lat_deg, lon_deg, alt_m, img_direction_deg;  // GPS when lat/lon set
  std::string comment;          // makes the file unique
  std::size_t padding_bytes = 0;  // extra COM bytes
};

std::vector<std::uint8_t> make_jpeg(const JpegSpec& spec);
void write_file(const std::filesystem::path& path, const std::vector<std::uint8_t>& bytes);

} // namespace ave::test
