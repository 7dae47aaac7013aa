// HEIC/HEIF: read_photo_metadata on HEIC files made at run time from corpus JPEGs with libheif's
// heif-enc (Debian's libheif-examples, which copies the JPEG's EXIF and XMP into the HEIC), checked
// field by field against exiftool's reading of the same HEIC file (exiftool -j -n -G1), as
// photo_corpus_test.cpp does for the JPEGs. Also an exiftool-edited HEIC, a HEIC without EXIF and
// truncated HEICs.
#include "ave/base/core/error.hpp"
#include "photo_reference.hpp"
#include "ave/perception/photo/photo_metadata.hpp"
#include "test_support.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <optional>
#include <string>
#include <vector>

namespace {

using ave::perception::photo::test::diag35;
using ave::perception::photo::test::print_rel_tol;

namespace fs = std::filesystem;
using ave::perception::photo::PhotoMetadata;
using nlohmann::json;


// A Canon EOS 600D JPEG (150x100 px) with make, model, LensModel, GPS (west longitude, altitude),
// DateTimeOriginal + SubSecTimeOriginal and focal-plane resolution; heif-enc encodes it in ~0.2 s.
constexpr const char* camera_jpeg = "data/photos/exif-corpus/exifr/issue-exifr-59.jpg";
// A JPEG without EXIF (250x188 px).
constexpr const char* no_exif_jpeg = "data/photos/exif-corpus/exifr/noexif.jpg";

// Skips the test unless the tools are installed (tools/setup.sh installs both).
#define AVE_REQUIRE_PROGRAM(name, debian_package)                                        \
  if (!::ave::test::program_available(name)) {                                          \
    GTEST_SKIP() << name << " is not installed (Debian package " << debian_package      \
                 << ", see tools/setup.sh)";                                            \
  }                                                                                     \
  static_assert(true)

// heif-enc src -> out; fails the test (returns false) when the encoder fails.
bool heif_enc(const fs::path& src, const fs::path& out) {
  const auto r = ave::test::run_process({"heif-enc", "-q", "50", "-o", out.string(), src.string()});
  EXPECT_EQ(r.exit_code, 0) << "heif-enc failed: " << r.out << r.err;
  EXPECT_TRUE(fs::exists(out));
  return r.exit_code == 0 && fs::exists(out);
}

// exiftool's reading of one file, as the corpus references were made.
json exiftool_json(const fs::path& file) {
  const auto r = ave::test::run_process({"exiftool", "-j", "-n", "-G1", file.string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  const auto j = json::parse(r.out, nullptr, false);
  if (j.is_discarded() || !j.is_array() || j.empty()) {
    ADD_FAILURE() << "exiftool output is not a JSON array: " << r.out;
    return json::object();
  }
  return j[0];
}

std::optional<double> ref_num(const json& e, const char* key) {
  if (!e.contains(key) || !e[key].is_number()) return std::nullopt;
  return e[key].get<double>();
}
std::optional<std::string> ref_str(const json& e, const char* key) {
  if (!e.contains(key)) return std::nullopt;
  if (e[key].is_string()) return e[key].get<std::string>();
  return e[key].dump();
}

// Number agreement to the precision exiftool prints; both absent also agrees.
template <class T>
void expect_same(const char* field, const std::optional<T>& ours, const std::optional<double>& ref) {
  ASSERT_EQ(ours.has_value(), ref.has_value())
      << field << ": ours " << (ours ? fmt::format("{}", *ours) : "-") << ", exiftool " << (ref ? fmt::format("{}", *ref) : "-");
  if (ref) {
    EXPECT_NEAR(static_cast<double>(*ours), *ref, print_rel_tol * std::max(1.0, std::abs(*ref))) << field;
  }
}
void expect_same_text(const char* field, const std::string& ours, const std::optional<std::string>& ref) {
  EXPECT_EQ(ours, ref.value_or("")) << field;
}

// exiftool's "YYYY:MM:DD HH:MM:SS[.ff]" -> ns of that wall clock.
std::optional<std::int64_t> parse_ref_time_ns(const std::string& s) {
  int y, mo, d, h, mi, se;
  if (std::sscanf(s.c_str(), "%4d:%2d:%2d %2d:%2d:%2d", &y, &mo, &d, &h, &mi, &se) != 6) return std::nullopt;
  std::int64_t frac = 0, scale = 100'000'000;
  for (std::size_t i = 20; s.size() > 19 && s[19] == '.' && i < s.size() && std::isdigit(static_cast<unsigned char>(s[i])); ++i) {
    frac += (s[i] - '0') * scale;
    scale /= 10;
  }
  const auto days = std::chrono::sys_days(std::chrono::year(y) / mo / d).time_since_epoch().count();
  return ((std::int64_t{days} * 24 + h) * 60 + mi) * 60'000'000'000LL + se * 1'000'000'000LL + frac;
}

// Every field read_photo_metadata reports that exiftool also reads from the file.
void expect_agrees_with_exiftool(const PhotoMetadata& m, const json& e) {
  SCOPED_TRACE(m.file);
  EXPECT_EQ(m.format, "heif");
  EXPECT_EQ(ref_str(e, "File:FileType").value_or(""), "HEIC");
  expect_same_text("make", m.make, ref_str(e, "IFD0:Make"));
  expect_same_text("model", m.model, ref_str(e, "IFD0:Model"));
  expect_same_text("lens", m.lens, ref_str(e, "ExifIFD:LensModel"));
  expect_same_text("lens_make", m.lens_make, ref_str(e, "ExifIFD:LensMake"));
  expect_same("focal_length_mm", m.focal_length_mm, ref_num(e, "ExifIFD:FocalLength"));
  expect_same("focal_length_35mm", m.focal_length_35mm_mm, ref_num(e, "ExifIFD:FocalLengthIn35mmFormat"));
  expect_same("focal_plane_x_res", m.focal_plane_x_resolution, ref_num(e, "ExifIFD:FocalPlaneXResolution"));
  expect_same("focal_plane_y_res", m.focal_plane_y_resolution, ref_num(e, "ExifIFD:FocalPlaneYResolution"));
  expect_same("focal_plane_unit", m.focal_plane_resolution_unit, ref_num(e, "ExifIFD:FocalPlaneResolutionUnit"));
  // The HEIC's own pixel size (its 'ispe' property), which exiftool reports as File:ImageWidth.
  expect_same("stored_width", m.stored_width_px, ref_num(e, "File:ImageWidth"));
  expect_same("stored_height", m.stored_height_px, ref_num(e, "File:ImageHeight"));
  {
    auto w = ref_num(e, "ExifIFD:ExifImageWidth"), h = ref_num(e, "ExifIFD:ExifImageHeight");
    if (!w || !h) {
      w = ref_num(e, "File:ImageWidth");
      h = ref_num(e, "File:ImageHeight");
    }
    expect_same("image_width", m.image_width_px, w);
    expect_same("image_height", m.image_height_px, h);
  }
  EXPECT_EQ(m.orientation, static_cast<int>(ref_num(e, "IFD0:Orientation").value_or(1))) << "orientation";
  // GPS, signed by its refs.
  ASSERT_EQ(m.gps.has_value(), e.contains("GPS:GPSLatitude")) << "gps";
  if (m.gps) {
    EXPECT_EQ(m.gps->source, "exif");
    const double lat = *ref_num(e, "GPS:GPSLatitude") * (ref_str(e, "GPS:GPSLatitudeRef") == "S" ? -1 : 1);
    const double lon = *ref_num(e, "GPS:GPSLongitude") * (ref_str(e, "GPS:GPSLongitudeRef") == "W" ? -1 : 1);
    expect_same("gps_lat", std::optional<double>(m.gps->lat_deg), std::optional<double>(lat));
    expect_same("gps_lon", std::optional<double>(m.gps->lon_deg), std::optional<double>(lon));
    // exiftool's Composite:GPSLatitude/Longitude apply the refs the same way.
    expect_same("gps_lat (composite)", std::optional<double>(m.gps->lat_deg), ref_num(e, "Composite:GPSLatitude"));
    expect_same("gps_lon (composite)", std::optional<double>(m.gps->lon_deg), ref_num(e, "Composite:GPSLongitude"));
    auto alt = ref_num(e, "GPS:GPSAltitude");
    if (alt && ref_num(e, "GPS:GPSAltitudeRef") == 1.0) *alt = -*alt;
    expect_same("gps_alt_m", m.gps->alt_m, alt);
    expect_same("gps_img_direction", m.gps->img_direction_deg, ref_num(e, "GPS:GPSImgDirection"));
  }
  // DateTimeOriginal with its sub-seconds.
  const auto ref_dto = ref_str(e, "Composite:SubSecDateTimeOriginal") ? ref_str(e, "Composite:SubSecDateTimeOriginal")
                                                                      : ref_str(e, "ExifIFD:DateTimeOriginal");
  ASSERT_EQ(m.capture_time.has_value(), ref_dto.has_value()) << "datetime_original";
  if (ref_dto) {
    const auto ns = parse_ref_time_ns(*ref_dto);
    ASSERT_TRUE(ns) << *ref_dto;
    EXPECT_EQ(m.capture_time->local_ns, *ns) << "datetime_original " << *ref_dto;
  }
  // Intrinsics: the displayed image is the HEIC's pixels after Orientation.
  if (m.intrinsics) {
    const int w = static_cast<int>(*ref_num(e, "File:ImageWidth")), h = static_cast<int>(*ref_num(e, "File:ImageHeight"));
    const bool swap = m.orientation >= 5;
    EXPECT_EQ(m.intrinsics->width_px, swap ? h : w);
    EXPECT_EQ(m.intrinsics->height_px, swap ? w : h);
    EXPECT_DOUBLE_EQ(m.intrinsics->cx_px, m.intrinsics->width_px / 2.0);
    EXPECT_DOUBLE_EQ(m.intrinsics->cy_px, m.intrinsics->height_px / 2.0);
  }
}

std::vector<std::uint8_t> read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(PhotoHeic, HeifEncCopyOfCameraJpegAgreesWithExiftool) {
  AVE_REQUIRE_PROGRAM("heif-enc", "libheif-examples");
  AVE_REQUIRE_PROGRAM("exiftool", "libimage-exiftool-perl");
  AVE_REQUIRE_SHARED_FILE(src, camera_jpeg);
  const ave::test::ScratchDir dir;
  const fs::path heic = dir / "camera.heic";
  ASSERT_TRUE(heif_enc(src, heic));
  const json e = exiftool_json(heic);
  // heif-enc must have carried the EXIF over, or this test would test nothing.
  ASSERT_TRUE(e.contains("IFD0:Make") && e.contains("GPS:GPSLatitude") && e.contains("ExifIFD:DateTimeOriginal"))
      << "heif-enc dropped the EXIF: " << e.dump();

  const PhotoMetadata m = ave::perception::photo::read_photo_metadata(heic);
  std::printf("  %s: warnings [%s]\n", heic.filename().c_str(), fmt::format("{}", fmt::join(m.warnings, " | ")).c_str());
  expect_agrees_with_exiftool(m, e);
  // The values themselves, so that a reader and exiftool agreeing on nothing cannot pass.
  EXPECT_EQ(m.make, "Canon");
  EXPECT_EQ(m.model, "Canon EOS 600D");
  EXPECT_EQ(m.lens, "EF-S15-85mm f/3.5-5.6 IS USM");
  ASSERT_TRUE(m.gps);
  EXPECT_NEAR(m.gps->lat_deg, 37.746765, 1e-6);
  EXPECT_NEAR(m.gps->lon_deg, -119.5298833, 1e-6);
  ASSERT_TRUE(m.gps->alt_m);
  EXPECT_DOUBLE_EQ(*m.gps->alt_m, 1960.0);
  EXPECT_EQ(m.stored_width_px, 150);
  EXPECT_EQ(m.stored_height_px, 100);
  EXPECT_EQ(m.orientation, 1);

  // Intrinsics: this camera gives no 35 mm equivalent, and its focal-plane resolution refers to the
  // 5184 px original, so the sensor comes from the built-in table, exactly as for the source JPEG
  // (whose intrinsics photo_corpus_test.cpp holds against exiftool, with the table-vs-maker-note
  // sensor difference explained there). Same pixels, same EXIF: the same camera.
  const PhotoMetadata jpeg = ave::perception::photo::read_photo_metadata(src);
  ASSERT_TRUE(m.intrinsics);
  ASSERT_TRUE(jpeg.intrinsics);
  EXPECT_EQ(m.intrinsics->source, ave::perception::photo::IntrinsicsSource::sensor_database);
  EXPECT_EQ(m.intrinsics->source, jpeg.intrinsics->source);
  EXPECT_DOUBLE_EQ(m.intrinsics->fx_px, jpeg.intrinsics->fx_px);
  EXPECT_DOUBLE_EQ(m.intrinsics->fy_px, jpeg.intrinsics->fy_px);
  EXPECT_EQ(m.intrinsics->width_px, jpeg.intrinsics->width_px);
  EXPECT_EQ(m.intrinsics->height_px, jpeg.intrinsics->height_px);
}

// exiftool rewrites the HEIC's Exif item (Orientation 6, a 35 mm equivalent): a second writer's
// layout, and intrinsics that exiftool's Composite:FocalLength35efl determines exactly.
TEST(PhotoHeic, ExiftoolEditedHeicAgreesWithExiftool) {
  AVE_REQUIRE_PROGRAM("heif-enc", "libheif-examples");
  AVE_REQUIRE_PROGRAM("exiftool", "libimage-exiftool-perl");
  AVE_REQUIRE_SHARED_FILE(src, camera_jpeg);
  const ave::test::ScratchDir dir;
  const fs::path heic = dir / "edited.heic";
  ASSERT_TRUE(heif_enc(src, heic));
  const auto r = ave::test::run_process({"exiftool", "-q", "-n", "-overwrite_original", "-IFD0:Orientation=6",
                                         "-ExifIFD:FocalLengthIn35mmFormat=136", heic.string()});
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const json e = exiftool_json(heic);
  ASSERT_EQ(ref_num(e, "IFD0:Orientation"), 6.0) << e.dump();
  ASSERT_EQ(ref_num(e, "ExifIFD:FocalLengthIn35mmFormat"), 136.0) << e.dump();

  const PhotoMetadata m = ave::perception::photo::read_photo_metadata(heic);
  std::printf("  %s: warnings [%s]\n", heic.filename().c_str(), fmt::format("{}", fmt::join(m.warnings, " | ")).c_str());
  expect_agrees_with_exiftool(m, e);
  EXPECT_EQ(m.orientation, 6);
  ASSERT_TRUE(m.intrinsics);
  const auto& k = *m.intrinsics;
  EXPECT_EQ(k.source, ave::perception::photo::IntrinsicsSource::focal_35mm_equivalent);
  // Rotated a quarter turn: 100 x 150 as displayed.
  EXPECT_EQ(k.width_px, 100);
  EXPECT_EQ(k.height_px, 150);
  // f35 back through the diagonal rule is exiftool's FocalLength35efl (= the 136 mm written).
  const auto f35efl = ref_num(e, "Composite:FocalLength35efl");
  ASSERT_TRUE(f35efl);
  EXPECT_NEAR(std::max(k.fx_px, k.fy_px) * diag35 / std::hypot(k.width_px, k.height_px), *f35efl, 1e-9 * *f35efl);
  EXPECT_DOUBLE_EQ(k.fx_px, k.fy_px);
}

// A HEIC without any EXIF: a result with the pixel size and nothing invented.
TEST(PhotoHeic, HeicWithoutExifGivesPixelSizeOnly) {
  AVE_REQUIRE_PROGRAM("heif-enc", "libheif-examples");
  AVE_REQUIRE_PROGRAM("exiftool", "libimage-exiftool-perl");
  AVE_REQUIRE_SHARED_FILE(src, no_exif_jpeg);
  const ave::test::ScratchDir dir;
  const fs::path heic = dir / "noexif.heic";
  ASSERT_TRUE(heif_enc(src, heic));
  const json e = exiftool_json(heic);
  ASSERT_FALSE(e.contains("File:ExifByteOrder")) << "expected a HEIC without an Exif item: " << e.dump();

  const PhotoMetadata m = ave::perception::photo::read_photo_metadata(heic);
  std::printf("  %s: warnings [%s]\n", heic.filename().c_str(), fmt::format("{}", fmt::join(m.warnings, " | ")).c_str());
  expect_agrees_with_exiftool(m, e);
  EXPECT_EQ(m.stored_width_px, 250);
  EXPECT_EQ(m.stored_height_px, 188);
  EXPECT_TRUE(m.make.empty());
  EXPECT_FALSE(m.gps);
  EXPECT_FALSE(m.capture_time);
  EXPECT_FALSE(m.intrinsics);
  EXPECT_EQ(m.orientation, 1);
  EXPECT_TRUE(ave::perception::photo::to_exif_json(m)["error"].is_null());
}

// Truncations of a real HEIC (from a file and from memory): a per-file error naming the file, or a
// partial result; never a crash (ASan/UBSan) or a hang.
TEST(PhotoHeic, TruncatedHeicGivesErrorOrPartialResult) {
  AVE_REQUIRE_PROGRAM("heif-enc", "libheif-examples");
  AVE_REQUIRE_SHARED_FILE(src, camera_jpeg);
  const ave::test::ScratchDir dir;
  const fs::path heic = dir / "camera.heic";
  ASSERT_TRUE(heif_enc(src, heic));
  const auto bytes = read_bytes(heic);
  ASSERT_GT(bytes.size(), 1000u);
  int read = 0, rejected = 0, with_gps = 0;
  constexpr std::size_t steps = 48;
  for (std::size_t n = 1; n < steps; ++n) {
    const std::size_t len = bytes.size() * n / steps;
    const fs::path cut = dir / fmt::format("cut_{:02}.heic", n);
    {
      std::ofstream out(cut, std::ios::binary);
      out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(len));
    }
    const auto t0 = std::chrono::steady_clock::now();
    for (const bool from_file : {true, false}) {
      try {
        const PhotoMetadata m = from_file ? ave::perception::photo::read_photo_metadata(cut)
                                          : ave::perception::photo::read_photo_metadata(std::span<const std::uint8_t>(bytes.data(), len), cut.string());
        ++read;
        if (m.gps) ++with_gps;
        EXPECT_GE(m.orientation, 1);
        EXPECT_LE(m.orientation, 8);
        EXPECT_TRUE(ave::perception::photo::to_exif_json(m)["error"].is_null());
      } catch (const ave::base::core::InputError& err) {
        ++rejected;
        EXPECT_NE(std::string(err.what()).find(cut.filename().string()), std::string::npos) << "error must name the file";
      }
    }
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_LT(ms, 5000.0) << len << " bytes";
  }
  std::printf("  %zu truncations x 2: %d read (%d with GPS), %d rejected\n", steps - 1, read, with_gps, rejected);
  EXPECT_EQ(read + rejected, 2 * static_cast<int>(steps - 1));
  // The first 1/48th (a few hundred bytes) cannot hold the item locations: it must be rejected.
  EXPECT_GE(rejected, 2);
  // And the untruncated file still reads fully.
  EXPECT_TRUE(ave::perception::photo::read_photo_metadata(heic).gps);
}

}  // namespace
