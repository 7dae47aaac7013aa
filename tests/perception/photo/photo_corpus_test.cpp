// read_photo_metadata against exiftool 12.57's reading of every real photo in
// ../shared/data/photos (exiftool -j -n -G1 -u --System:all), and the malformed files.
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
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace {

using ave::perception::photo::test::diag35;
using ave::perception::photo::test::print_rel_tol;

namespace fs = std::filesystem;
using ave::perception::photo::PhotoMetadata;
using Value = std::variant<std::monostate, double, std::string>;


std::vector<fs::path> reference_files() {
  std::vector<fs::path> out;
  for (const char* rel : {"data/photos/exif-corpus/exif-py/exiftool.json", "data/photos/exif-corpus/exif-samples/exiftool.json",
                          "data/photos/exif-corpus/exifr/exiftool.json", "data/photos/exif-corpus/immich-test-assets/exiftool.json",
                          "data/photos/exif-corpus/mapillary_tools/exiftool.json", "data/photos/exif-corpus/opensfm-lund/exiftool.json",
                          "data/photos/posed/opensfm-berlin/images/exiftool.json"})
    if (auto p = ave::test::shared_file(rel)) out.push_back(*p);
  return out;
}

Value ref_value(const nlohmann::json& e, std::initializer_list<const char*> keys) {
  for (const char* k : keys) {
    if (!e.contains(k)) continue;
    const auto& v = e[k];
    if (v.is_number()) return v.get<double>();
    if (v.is_string() && !v.get<std::string>().empty()) return v.get<std::string>();
    if (v.is_boolean()) return v.get<bool>() ? "True" : "False";
  }
  return {};
}

std::optional<double> as_number(const Value& v) {
  if (const auto* d = std::get_if<double>(&v)) return *d;
  if (const auto* s = std::get_if<std::string>(&v)) {
    try {
      std::size_t n = 0;
      const double x = std::stod(*s, &n);
      if (n == s->size()) return x;
    } catch (const std::exception&) {
    }
  }
  return std::nullopt;
}

std::string show(const Value& v) {
  if (std::holds_alternative<std::monostate>(v)) return "-";
  if (const auto* d = std::get_if<double>(&v)) return fmt::format("{:.15g}", *d);
  return "\"" + std::get<std::string>(v) + "\"";
}

// exiftool's "YYYY:MM:DD HH:MM:SS[.fff][Z|+hh:mm]" -> ns of that wall clock, and zone.
struct RefTime {
  std::int64_t ns;
  std::optional<int> offset_min;
  int frac_digits;
};
std::optional<RefTime> parse_ref_time(const std::string& s) {
  int y, mo, d, h, mi, se;
  if (std::sscanf(s.c_str(), "%4d:%2d:%2d %2d:%2d:%2d", &y, &mo, &d, &h, &mi, &se) != 6) return std::nullopt;
  std::size_t pos = 19;
  std::int64_t frac = 0;
  int digits = 0;
  if (pos < s.size() && s[pos] == '.') {
    ++pos;
    std::int64_t scale = 100'000'000;
    while (pos < s.size() && std::isdigit(static_cast<unsigned char>(s[pos]))) {
      frac += (s[pos] - '0') * scale;
      scale /= 10;
      ++digits;
      ++pos;
    }
  }
  std::optional<int> off;
  if (pos < s.size()) {
    if (s[pos] == 'Z') off = 0;
    else {
      int oh = 0, om = 0;
      if (std::sscanf(s.c_str() + pos + 1, "%2d:%2d", &oh, &om) == 2) off = (s[pos] == '-' ? -1 : 1) * (oh * 60 + om);
    }
  }
  const auto days = std::chrono::sys_days(std::chrono::year(y) / mo / d).time_since_epoch().count();
  return RefTime{((std::int64_t{days} * 24 + h) * 60 + mi) * 60 * 1'000'000'000LL + se * 1'000'000'000LL + frac, off, digits};
}

// Disagreements that are understood, one row per file and field, with the reason. Anything not
// listed fails the test.
struct Explained {
  const char* file;
  const char* field;
  const char* reason;
};
const Explained explained[] = {
    {"Canon_40D.jpg", "focal_length_35efl",
     "exiftool's Composite:FocalLength35efl (218.54) comes from the Canon maker note's sensor size; we take "
     "the sensor from the built-in table (22.2 x 14.8 mm), 0.2 % apart, because this file's "
     "FocalPlaneXResolution refers to the original 3888 px and implies a 0.57 mm sensor for 100 px"},
    {"broken1.jpg", "focal_length_35efl",
     "exiftool derives the sensor from FocalPlaneX AND Y resolution; this Canon 30D's Y resolution implies "
     "a 17.8 mm high sensor on a 3:2 frame (non-square pixels), which we reject with a warning; also the "
     "stored 600x900 pixels were rotated by software, so we report intrinsics unknown"},
    {"broken1.jpg", "lens",
     "XMP aux:Lens is in an XMP packet that Exiv2's XMP toolkit rejects (error 201, XMLValidator); we report the "
     "XMP as undecodable in the warnings, exiftool's own parser is lenient"},
    {"Canon_40D.jpg", "fov_long_side_deg", "follows from the focal_length_35efl difference above (0.45 %)"},
    {"corrupted.jpg", "focal_length_35efl",
     "Olympus u1020 has no f35 or focal-plane data; our table's 6.17 x 4.55 mm (the 1/2.33\" format) vs the "
     "sensor exiftool takes from the Olympus maker note: 0.46 % apart"},
    {"corrupted.jpg", "fov_long_side_deg", "follows from the focal_length_35efl difference (table sensor) and the 36 mm width rule"},
    {"issue-exifr-13.jpg", "focal_length_35efl",
     "stored pixels 100x67 are the 5472x3648 frame rounded to whole pixels; we scale fx and fy per axis, so "
     "f35 back-computed from the 100x67 diagonal is 0.35 % above the file's 28 mm"},
    {"issue-exifr-13.jpg", "fov_long_side_deg", "the 36 mm width rule plus the 67 px rounding above"},
    {"issue-exifr-59.jpg", "focal_length_35efl",
     "Canon 600D has no f35; our table sensor 22.3 x 14.9 mm (Canon's published size) vs the one exiftool takes "
     "from the Canon maker note: 2.6 % apart"},
    {"issue-exifr-59.jpg", "fov_long_side_deg", "follows from the table sensor above and the 36 mm width rule"},
    {"adobe_coords.jpg", "focal_length_35efl",
     "EXIF says 7776x3888 (2:1, the 360 camera's frame) but the stored pixels are 32x28: cropped, so we report "
     "intrinsics unknown with a warning; exiftool scales regardless"},
    {"Kodak_CX7530.jpg", "image_width",
     "ExifImageWidth is stored with 2 values (\"100 0\"); Exif defines a count of 1 and we use the first"},
    {"Kodak_CX7530.jpg", "image_height",
     "ExifImageHeight is stored with 2 values (\"78 0\"); Exif defines a count of 1 and we use the first"},
    {"corrupt_exif_2.jpg", "gps_alt_ref",
     "GPSAltitudeRef is stored as a RATIONAL 0/100 (-n prints it raw as \"0 100\"); we read its value, 0, with a warning"},
};

const Explained* find_explained(const std::string& file, const std::string& field) {
  for (const auto& e : explained)
    if (file == e.file && field == e.field) return &e;
  return nullptr;
}

struct Row {
  int agree = 0, disagree = 0, absent_both = 0, explained = 0;
};

struct Comparison {
  std::map<std::string, Row> rows;
  std::vector<std::string> unexplained, explained_lines;

  void add(const std::string& file, const std::string& field, const Value& ours, const Value& ref,
           const char* rule_reason = nullptr) {
    Row& r = rows[field];
    const bool ours_absent = std::holds_alternative<std::monostate>(ours);
    const bool ref_absent = std::holds_alternative<std::monostate>(ref);
    if (ours_absent && ref_absent) {
      ++r.absent_both;
      return;
    }
    bool same = false;
    if (!ours_absent && !ref_absent) {
      const auto a = as_number(ours), b = as_number(ref);
      if (a && b)
        same = std::abs(*a - *b) <= print_rel_tol * std::max(1.0, std::abs(*b));
      else
        same = show(ours) == show(ref);
    }
    if (same) {
      ++r.agree;
      return;
    }
    ++r.disagree;
    const std::string line = fmt::format("{} {}: ours {} exiftool {}", file, field, show(ours), show(ref));
    const Explained* e = find_explained(file, field);
    if (rule_reason || e) {
      ++r.explained;
      explained_lines.push_back(line + " -- " + (rule_reason ? rule_reason : e->reason));
    } else {
      unexplained.push_back(line);
    }
  }
};

template <class T>
Value v(const std::optional<T>& o) {
  if (!o) return {};
  return static_cast<double>(*o);
}
Value vs(const std::string& s) { return s.empty() ? Value{} : Value{s}; }

// GPS:GPSLatitude (unsigned in -n output) signed by its ref.
Value signed_by_ref(const nlohmann::json& e, const char* key, const char* ref_key, const char* negative) {
  const auto x = as_number(ref_value(e, {key}));
  if (!x) return {};
  const Value ref = ref_value(e, {ref_key});
  return std::holds_alternative<std::string>(ref) && std::get<std::string>(ref) == negative ? -*x : *x;
}

TEST(PhotoCorpus, AgreesWithExiftool) {
  const auto refs = reference_files();
  if (refs.empty()) GTEST_SKIP() << "../shared/data/photos is absent (set AVE_SHARED_DIR)";
  Comparison c;
  int files = 0, errors = 0;
  for (const auto& ref_path : refs) {
    std::ifstream in(ref_path);
    const auto entries = nlohmann::json::parse(in);
    for (const auto& e : entries) {
      const std::string name = e["SourceFile"].get<std::string>();
      const fs::path file = ref_path.parent_path() / name;
      ++files;
      PhotoMetadata m;
      try {
        m = ave::perception::photo::read_photo_metadata(file);
      } catch (const ave::base::core::InputError& err) {
        ++errors;
        // exiftool reads every corpus file as a JPEG; so must we.
        ADD_FAILURE() << "could not read " << file << ": " << err.what();
        continue;
      }
      c.add(name, "make", vs(m.make), ref_value(e, {"IFD0:Make", "XMP-tiff:Make"}));
      c.add(name, "model", vs(m.model), ref_value(e, {"IFD0:Model", "XMP-tiff:Model"}));
      c.add(name, "lens", vs(m.lens), ref_value(e, {"ExifIFD:LensModel", "XMP-exifEX:LensModel", "XMP-aux:Lens"}));
      c.add(name, "lens_make", vs(m.lens_make), ref_value(e, {"ExifIFD:LensMake", "XMP-exifEX:LensMake"}));
      c.add(name, "focal_length_mm", v(m.focal_length_mm), ref_value(e, {"ExifIFD:FocalLength", "XMP-exif:FocalLength"}));
      {
        const Value ref = ref_value(e, {"ExifIFD:FocalLengthIn35mmFormat", "XMP-exif:FocalLengthIn35mmFilm"});
        const bool zero = as_number(ref) == 0.0;
        c.add(name, "focal_length_35mm", v(m.focal_length_35mm_mm), ref,
              zero ? "0 means \"unknown\" (Exif 2.3, FocalLengthIn35mmFilm); we report it as absent" : nullptr);
      }
      c.add(name, "focal_plane_x_res", v(m.focal_plane_x_resolution), ref_value(e, {"ExifIFD:FocalPlaneXResolution"}));
      c.add(name, "focal_plane_y_res", v(m.focal_plane_y_resolution), ref_value(e, {"ExifIFD:FocalPlaneYResolution"}));
      c.add(name, "focal_plane_unit", v(m.focal_plane_resolution_unit), ref_value(e, {"ExifIFD:FocalPlaneResolutionUnit"}));
      {
        Value w = ref_value(e, {"ExifIFD:ExifImageWidth"}), h = ref_value(e, {"ExifIFD:ExifImageHeight"});
        if (std::holds_alternative<std::monostate>(w) || std::holds_alternative<std::monostate>(h)) {
          w = ref_value(e, {"IFD0:ImageWidth", "File:ImageWidth"});
          h = ref_value(e, {"IFD0:ImageHeight", "File:ImageHeight"});
        }
        c.add(name, "image_width", v(m.image_width_px), w);
        c.add(name, "image_height", v(m.image_height_px), h);
      }
      c.add(name, "stored_width", v(m.stored_width_px), ref_value(e, {"File:ImageWidth"}));
      c.add(name, "stored_height", v(m.stored_height_px), ref_value(e, {"File:ImageHeight"}));
      {
        const Value ref = ref_value(e, {"IFD0:Orientation", "XMP-tiff:Orientation"});
        const bool absent = std::holds_alternative<std::monostate>(ref);
        c.add(name, "orientation", absent && m.orientation == 1 ? Value{} : Value{double(m.orientation)}, ref);
      }
      // GPS: EXIF GPS IFD (with its refs) first, XMP as the fallback, as we read it.
      {
        const bool exif_gps = e.contains("GPS:GPSLatitude") && e["GPS:GPSLatitude"].is_number() &&
                              e.contains("GPS:GPSLatitudeRef") && e.contains("GPS:GPSLongitudeRef");
        Value lat, lon, alt, alt_ref, dir, dir_ref, bearing, bearing_ref, dop, hpos;
        if (exif_gps) {
          lat = signed_by_ref(e, "GPS:GPSLatitude", "GPS:GPSLatitudeRef", "S");
          lon = signed_by_ref(e, "GPS:GPSLongitude", "GPS:GPSLongitudeRef", "W");
          alt = ref_value(e, {"GPS:GPSAltitude"});
          if (as_number(ref_value(e, {"GPS:GPSAltitudeRef"})) == 1.0 && as_number(alt)) alt = -*as_number(alt);
          alt_ref = ref_value(e, {"GPS:GPSAltitudeRef"});
          dir = ref_value(e, {"GPS:GPSImgDirection"});
          dir_ref = ref_value(e, {"GPS:GPSImgDirectionRef"});
          bearing = ref_value(e, {"GPS:GPSDestBearing"});
          bearing_ref = ref_value(e, {"GPS:GPSDestBearingRef"});
          dop = ref_value(e, {"GPS:GPSDOP"});
          hpos = ref_value(e, {"GPS:GPSHPositioningError"});
        } else if (e.contains("XMP-exif:GPSLatitude")) {
          lat = ref_value(e, {"XMP-exif:GPSLatitude"});
          lon = ref_value(e, {"XMP-exif:GPSLongitude"});
          alt = ref_value(e, {"XMP-exif:GPSAltitude"});
          alt_ref = ref_value(e, {"XMP-exif:GPSAltitudeRef"});
          dir = ref_value(e, {"XMP-exif:GPSImgDirection"});
          dir_ref = ref_value(e, {"XMP-exif:GPSImgDirectionRef"});
          dop = ref_value(e, {"XMP-exif:GPSDOP"});
        }
        const auto& g = m.gps;
        c.add(name, "gps_lat", g ? Value{g->lat_deg} : Value{}, lat);
        c.add(name, "gps_lon", g ? Value{g->lon_deg} : Value{}, lon);
        c.add(name, "gps_alt_m", g ? v(g->alt_m) : Value{}, alt);
        c.add(name, "gps_alt_ref", g && g->alt_ref ? Value{g->alt_ref == ave::perception::photo::AltitudeRef::below_sea_level ? 1.0 : 0.0} : Value{},
              alt_ref);
        c.add(name, "gps_img_direction", g ? v(g->img_direction_deg) : Value{}, dir);
        c.add(name, "gps_img_direction_ref",
              g && g->img_direction_ref ? Value{std::string(ave::perception::photo::to_string(*g->img_direction_ref))} : Value{}, dir_ref);
        c.add(name, "gps_dest_bearing", g ? v(g->dest_bearing_deg) : Value{}, bearing);
        c.add(name, "gps_dest_bearing_ref",
              g && g->dest_bearing_ref ? Value{std::string(ave::perception::photo::to_string(*g->dest_bearing_ref))} : Value{}, bearing_ref);
        c.add(name, "gps_dop", g ? v(g->dop) : Value{}, dop);
        c.add(name, "gps_hpos_error_m", g ? v(g->hpos_error_m) : Value{}, hpos);
        // GPS time, compared to the digits exiftool prints (it keeps the seconds' own decimals).
        Value ref_t = ref_value(e, {"Composite:GPSDateTime"});
        if (!exif_gps || std::holds_alternative<std::monostate>(ref_t)) ref_t = g ? ref_value(e, {"XMP-exif:GPSDateTime"}) : Value{};
        Value ours_t;
        if (const auto* s = std::get_if<std::string>(&ref_t)) {
          const auto rt = parse_ref_time(*s);
          ASSERT_TRUE(rt) << *s;
          const std::int64_t ref_ns = rt->ns - std::int64_t{rt->offset_min.value_or(0)} * 60'000'000'000LL;
          ref_t = double(ref_ns) / 1e9;
          if (g && g->gps_time_utc_ns) {
            const std::int64_t unit = static_cast<std::int64_t>(std::pow(10, 9 - rt->frac_digits));
            // Our ns rounded to exiftool's printed digits.
            ours_t = double((*g->gps_time_utc_ns + unit / 2) / unit * unit) / 1e9;
          }
        } else if (g && g->gps_time_utc_ns) {
          ours_t = double(*g->gps_time_utc_ns) / 1e9;
        }
        c.add(name, "gps_time_utc", ours_t, ref_t);
      }
      // Capture time: EXIF DateTimeOriginal (+ SubSecTimeOriginal), else XMP exif:DateTimeOriginal.
      {
        Value ref_t = ref_value(e, {"Composite:SubSecDateTimeOriginal", "ExifIFD:DateTimeOriginal", "XMP-exif:DateTimeOriginal"});
        Value ours_t, ref_off, ours_off;
        if (const auto* s = std::get_if<std::string>(&ref_t)) {
          const auto rt = parse_ref_time(*s);
          ASSERT_TRUE(rt) << name << " " << *s;
          ref_t = double(rt->ns) / 1e9;
          if (rt->offset_min) ref_off = double(*rt->offset_min);
        }
        if (const auto off = ref_value(e, {"ExifIFD:OffsetTimeOriginal"}); std::holds_alternative<std::string>(off)) {
          int oh = 0, om = 0;
          const std::string& s = std::get<std::string>(off);
          if (std::sscanf(s.c_str() + 1, "%2d:%2d", &oh, &om) == 2) ref_off = (s[0] == '-' ? -1.0 : 1.0) * (oh * 60 + om);
        }
        if (m.capture_time) {
          ours_t = double(m.capture_time->local_ns) / 1e9;
          ours_off = v(m.capture_time->utc_offset_min);
        }
        c.add(name, "datetime_original", ours_t, ref_t);
        const bool from_xmp_copy = std::holds_alternative<std::monostate>(ref_off) && e.contains("XMP-exif:DateTimeOriginal") &&
                                   e.contains("ExifIFD:DateTimeOriginal");
        c.add(name, "utc_offset_min", ours_off, ref_off,
              from_xmp_copy ? "exiftool keeps EXIF and XMP apart; we take the zone of XMP exif:DateTimeOriginal when "
                              "its wall time is the same second as EXIF DateTimeOriginal's"
                            : nullptr);
      }
      // Pose hints.
      {
        const Value yaw = ref_value(e, {"XMP-drone-dji:GimbalYawDegree", "XMP-GPano:PoseHeadingDegrees", "XMP-drone-dji:FlightYawDegree"});
        const Value pitch = ref_value(e, {"XMP-drone-dji:GimbalPitchDegree", "XMP-GPano:PosePitchDegrees", "XMP-drone-dji:FlightPitchDegree"});
        c.add(name, "pose_yaw", m.pose_hint ? v(m.pose_hint->yaw_deg) : Value{}, yaw);
        c.add(name, "pose_pitch", m.pose_hint ? v(m.pose_hint->pitch_deg) : Value{}, pitch);
      }
      // Intrinsics against exiftool's derivations: Composite:FocalLength35efl is the focal length
      // scaled by its idea of the sensor; ours is fx back through the diagonal rule. Where exiftool has no
      // sensor it prints FocalLength35efl = FocalLength (ScaleFactor35efl absent): not a derivation.
      {
        Value ref = e.contains("Composite:ScaleFactor35efl") ? ref_value(e, {"Composite:FocalLength35efl"}) : Value{};
        Value ours;
        if (m.intrinsics) {
          const auto& k = *m.intrinsics;
          ours = std::max(k.fx_px, k.fy_px) * diag35 / std::hypot(k.width_px, k.height_px);
        }
        c.add(name, "focal_length_35efl", ours, ref);
        // exiftool's FOV = 2 atan(18 / f35): the horizontal angle of a 36 mm WIDE frame. Our
        // horizontal FOV uses the diagonal rule, so the two must differ exactly by that: check
        // our FOV against the one the diagonal rule predicts from exiftool's own f35.
        if (m.intrinsics && e.contains("Composite:ScaleFactor35efl") && as_number(ref_value(e, {"Composite:FOV"})) &&
            as_number(ref_value(e, {"Composite:FocalLength35efl"}))) {
          const auto& k = *m.intrinsics;
          const double f35 = *as_number(ref_value(e, {"Composite:FocalLength35efl"}));
          const double long_px = std::max(k.width_px, k.height_px);
          const double ours_hfov = 2 * std::atan(long_px / 2 / std::max(k.fx_px, k.fy_px)) * 180 / M_PI;
          const double expected_hfov = 2 * std::atan(long_px / std::hypot(k.width_px, k.height_px) * diag35 / 2 / f35) * 180 / M_PI;
          const double exiftool_fov = *as_number(ref_value(e, {"Composite:FOV"}));
          const bool three_two = std::abs(long_px / std::min(k.width_px, k.height_px) - 1.5) < 1e-3;
          const bool predicted = std::abs(ours_hfov - expected_hfov) < 1e-6;
          c.add(name, "fov_long_side_deg", ours_hfov, exiftool_fov,
                !three_two && predicted ? "exiftool's FOV assumes the 36 mm width; we use the CIPA diagonal rule, and our "
                                          "value is exactly what that rule predicts from exiftool's FocalLength35efl"
                                        : nullptr);
        }
      }
    }
  }

  std::string table = fmt::format("\n{:<24}{:>7}{:>10}{:>12}{:>13}\n", "field", "agree", "disagree", "(explained)", "absent-both");
  int agree = 0, disagree = 0;
  for (const auto& [field, r] : c.rows) {
    table += fmt::format("{:<24}{:>7}{:>10}{:>12}{:>13}\n", field, r.agree, r.disagree, r.explained, r.absent_both);
    agree += r.agree;
    disagree += r.disagree;
  }
  table += fmt::format("{} files ({} unreadable), {} agreeing values, {} disagreeing\n", files, errors, agree, disagree);
  for (const auto& l : c.explained_lines) table += "  explained: " + l + "\n";
  for (const auto& l : c.unexplained) table += "  UNEXPLAINED: " + l + "\n";
  std::printf("%s", table.c_str());
  EXPECT_GE(files, 59);
  EXPECT_TRUE(c.unexplained.empty()) << c.unexplained.size() << " unexplained disagreements (see table)";
}

}  // namespace

namespace {

// Every malformed file in the corpus gives a per-file error or a partial result, quickly.
TEST(PhotoCorpus, MalformedFilesGiveErrorsOrWarningsAndNeverHang) {
  const char* malformed[] = {
      "exif-samples/corrupted.jpg", "exif-samples/invalid_image01137.jpg", "exif-samples/invalid_image01551.jpg",
      "exif-samples/invalid_image02206.jpg", "exif-samples/tests_30-type_error.jpg", "exif-samples/tests_45-gps_ifd.jpg",
      "exif-samples/tests_67-0_length_string.jpg", "exif-samples/xmp_no_exif.jpg", "exifr/noexif.jpg",
      "exifr/RangeError_Invalid_typed_array_length.jpg", "exifr/RangeError_Offset_outside_bounds.jpg",
      "exifr/issue-exifr-41-Error_Segment_Unreachable.jpg", "exifr/broken1.jpg", "immich-test-assets/empty_gps.jpg",
      "mapillary_tools/corrupt_exif.jpg", "mapillary_tools/corrupt_exif_2.jpg",
      "mapillary_tools/corrupt_exif_large_thumbnail.jpg", "mapillary_tools/corrupt_exif_trusted_wrong_type.jpg",
      "mapillary_tools/corrupt_exif_wrong_type.jpg", "mapillary_tools/empty_exif.jpg"};
  int seen = 0;
  for (const char* rel : malformed) {
    const auto path = ave::test::shared_file(std::string("data/photos/exif-corpus/") + rel);
    if (!path) continue;
    ++seen;
    const auto t0 = std::chrono::steady_clock::now();
    std::string outcome;
    try {
      const auto m = ave::perception::photo::read_photo_metadata(*path);
      outcome = fmt::format("partial, {} warning(s){}", m.warnings.size(),
                            m.warnings.empty() ? "" : ": " + fmt::format("{}", fmt::join(m.warnings, " | ")));
      // The result is still well formed.
      const auto j = ave::perception::photo::to_exif_json(m);
      EXPECT_TRUE(j["error"].is_null());
      EXPECT_GE(m.orientation, 1);
      EXPECT_LE(m.orientation, 8);
    } catch (const ave::base::core::InputError& e) {
      outcome = std::string("error: ") + e.what();
      EXPECT_NE(std::string(e.what()).find(path->filename().string()), std::string::npos) << "error must name the file";
    }
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    std::printf("  %-52s %7.1f ms  %s\n", rel, ms, outcome.c_str());
    EXPECT_LT(ms, 5000.0) << rel;  // bounded work: even under ASan a file takes milliseconds
  }
  if (seen == 0) GTEST_SKIP() << "../shared/data/photos/exif-corpus is absent";
  // Truncations of a real file at every 1/64th must never crash or hang either.
  AVE_REQUIRE_SHARED_FILE(phone, "data/photos/exif-corpus/exif-samples/hdr_iphone_hdr_YES.jpg");
  std::ifstream in(phone, std::ios::binary);
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  bytes.resize(std::min<std::size_t>(bytes.size(), 64 * 1024));  // the metadata is in the first 64 KiB
  int read = 0, rejected = 0;
  for (std::size_t n = 1; n <= 64; ++n) {
    const std::size_t len = bytes.size() * n / 64;
    try {
      (void)ave::perception::photo::read_photo_metadata(std::span<const std::uint8_t>(bytes.data(), len), "truncated.jpg");
      ++read;
    } catch (const ave::base::core::InputError&) {
      ++rejected;
    }
  }
  EXPECT_EQ(read + rejected, 64);
}

// OpenSfM self-calibrated this iPhone 4S from the three photos (focal 0.8697 x 3264 px): the EXIF
// camera model must be the right camera, to the accuracy a 35 mm equivalent rounded to whole mm
// and an uncalibrated lens allow.
TEST(PhotoCorpus, IntrinsicsMatchOpenSfmCalibration) {
  AVE_REQUIRE_SHARED_FILE(recon, "data/photos/posed/opensfm-berlin/reconstruction_example.json");
  std::ifstream in(recon);
  const auto r = nlohmann::json::parse(in);
  const auto& cam = r.at(0).at("cameras").begin().value();
  const double f_sfm_px = cam.at("focal").get<double>() * std::max(cam.at("width").get<double>(), cam.at("height").get<double>());
  for (const char* name : {"01.jpg", "02.jpg", "03.jpg"}) {
    const auto m = ave::perception::photo::read_photo_metadata(recon.parent_path() / "images" / name);
    ASSERT_TRUE(m.intrinsics) << name;
    EXPECT_EQ(m.intrinsics->width_px, 3264);
    EXPECT_EQ(m.intrinsics->height_px, 2448);
    const double ratio = m.intrinsics->fx_px / f_sfm_px;
    std::printf("  %s: fx %.1f px (%s), OpenSfM %.1f px, ratio %.3f\n", name, m.intrinsics->fx_px,
                ave::perception::photo::to_string(m.intrinsics->source), f_sfm_px, ratio);
    // The diagonal rule gives 3300 px, 16 % above OpenSfM's 2839 px (which absorbs the strong
    // k1 = +0.089 radial term); the width rule would give 3173 px. 20 % bounds both.
    EXPECT_NEAR(ratio, 1.0, 0.20) << name;
    ASSERT_TRUE(m.gps);
    EXPECT_NEAR(m.gps->lat_deg, 52.5189, 1e-3);
    EXPECT_NEAR(m.gps->lon_deg, 13.4003, 1e-3);
  }
}

}  // namespace
