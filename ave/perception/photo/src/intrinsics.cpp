// Pinhole intrinsics from EXIF focal fields.
//
// FocalLengthIn35mmFilm: Exif 2.3 (CIPA DC-008) only calls it "the equivalent focal length assuming
// a 35mm film camera"; the equivalence CIPA and camera makers use (CIPA DCG-001, and the Japanese
// camera industry's JCIA rule before it) is by the *diagonal*: f35 = f * 43.27 / sensor diagonal,
// i.e. the same diagonal angle of view as a 36x24 mm frame. So
//     f_px = f35 * diagonal_px / 43.2666
// This is what we use. exiftool's Composite:FOV instead assumes the 36 mm *width* (FOV =
// 2 atan(18 / f35)); the two agree for 3:2 images and differ by up to 8 % for 4:3 and 16:9 (the
// agreement test checks the exact expected difference, it is not a tolerance).
#include "ave/perception/photo/photo_metadata.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace ave::perception::photo {
namespace {

constexpr double full_frame_diagonal_mm = 43.266615305567875;  // hypot(36, 24)

struct SensorEntry {
  std::string_view make;   // EXIF Make as written, compared case-insensitively
  std::string_view model;  // EXIF Model as written, compared case-insensitively
  double width_mm, height_mm;
  // Source of each entry: the manufacturer's published specification of the sensor's effective
  // area (not the "1/2.3-inch" type name, which is not a size).
};
// Kept small on purpose: only bodies that have no usable FocalLengthIn35mmFilm or focal-plane
// resolution in files we have seen, plus a few with both so the table itself is tested
// (tests/perception/photo check each against FocalLengthIn35mmFilm where a file has both).
constexpr std::array<SensorEntry, 7> sensor_table{{
    {"Canon", "Canon EOS 40D", 22.2, 14.8},        // Canon EOS 40D specifications, "approx. 22.2 x 14.8 mm"
    {"Canon", "Canon EOS 30D", 22.5, 15.0},        // Canon EOS 30D specifications, "22.5 x 15.0 mm"
    {"Canon", "Canon EOS 600D", 22.3, 14.9},       // Canon EOS 600D / Rebel T3i specifications, "approx. 22.3 x 14.9 mm"
    {"NIKON CORPORATION", "NIKON D70s", 23.7, 15.6},   // Nikon D70s specifications, "23.7 x 15.6 mm"
    {"NIKON CORPORATION", "NIKON D3100", 23.1, 15.4},  // Nikon D3100 specifications, "23.1 x 15.4 mm"
    {"Hasselblad", "L1D-20c", 13.2, 8.8},          // DJI Mavic 2 Pro specifications, 1-inch CMOS, 13.2 x 8.8 mm
    {"OLYMPUS IMAGING CORP.", "u1020,S1020", 6.17, 4.55},  // Olympus mju 1020 specifications, 1/2.33" CCD, 6.17 x 4.55 mm
}};

bool iequals(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) == std::tolower(static_cast<unsigned char>(y));
         });
}

const SensorEntry* find_sensor(const std::string& make, const std::string& model) {
  for (const auto& e : sensor_table)
    if (iequals(e.make, make) && iequals(e.model, model)) return &e;
  return nullptr;
}

// Millimetres per EXIF FocalPlaneResolutionUnit (1 = none, 2 = inch, 3 = cm, 4 = mm, 5 = um).
std::optional<double> unit_mm(int unit) {
  switch (unit) {
    case 2: return 25.4;
    case 3: return 10.0;
    case 4: return 1.0;
    case 5: return 0.001;
    default: return std::nullopt;
  }
}

// Phone sensors start near 2 mm wide, medium format ends near 55 mm: outside this a sensor size
// implied by the metadata is wrong (typically a resized image whose EXIF kept the camera's
// focal-plane resolution but not its pixel count).
bool plausible_sensor_mm(double w) { return w >= 1.0 && w <= 60.0; }

void warn(std::vector<std::string>* w, std::string text) {
  if (w) w->push_back(std::move(text));
}

}  // namespace

namespace detail {
std::optional<Intrinsics> derive_intrinsics(const PhotoMetadata& m, std::vector<std::string>* warnings) {
  // The frame the camera's numbers refer to: EXIF pixel dimensions, else the stored size.
  const int ref_w = m.image_width_px.value_or(m.stored_width_px.value_or(0));
  const int ref_h = m.image_height_px.value_or(m.stored_height_px.value_or(0));
  if (ref_w <= 0 || ref_h <= 0) return std::nullopt;

  double fx = 0, fy = 0;
  IntrinsicsSource source{};
  bool found = false;
  if (m.focal_length_35mm_mm && *m.focal_length_35mm_mm > 0) {
    fx = fy = *m.focal_length_35mm_mm * std::hypot(ref_w, ref_h) / full_frame_diagonal_mm;
    source = IntrinsicsSource::focal_35mm_equivalent;
    found = true;
  }
  const bool have_f = m.focal_length_mm && *m.focal_length_mm > 0;
  if (!found && have_f && m.focal_plane_x_resolution && m.focal_plane_resolution_unit) {
    const auto mm = unit_mm(*m.focal_plane_resolution_unit);
    const double xres_px_per_mm = mm ? *m.focal_plane_x_resolution / *mm : 0.0;
    if (!(xres_px_per_mm > 0 && plausible_sensor_mm(ref_w / xres_px_per_mm)))
      warn(warnings, fmt::format("FocalPlaneXResolution {} (unit {}) implies a sensor {:.3g} mm wide for {} px; "
                                 "not used for intrinsics", *m.focal_plane_x_resolution,
                                 *m.focal_plane_resolution_unit, xres_px_per_mm > 0 ? ref_w / xres_px_per_mm : 0.0, ref_w));
    else {
      fx = fy = *m.focal_length_mm * xres_px_per_mm;
      // Pixels are square on every sensor we know of; a Y resolution that disagrees is a writer
      // bug (Canon bodies of the 2000s write it for a different crop), so it only overrides X when
      // the two agree to 2 %.
      if (m.focal_plane_y_resolution) {
        const double yres_px_per_mm = *m.focal_plane_y_resolution / *mm;
        if (std::abs(yres_px_per_mm / xres_px_per_mm - 1.0) <= 0.02)
          fy = *m.focal_length_mm * yres_px_per_mm;
        else
          warn(warnings, fmt::format("FocalPlaneYResolution {} disagrees with FocalPlaneXResolution {} "
                                     "(non-square pixels); using X for both axes",
                                     *m.focal_plane_y_resolution, *m.focal_plane_x_resolution));
      }
      source = IntrinsicsSource::focal_plane_resolution;
      found = true;
    }
  }
  if (!found && have_f) {
    if (const SensorEntry* s = find_sensor(m.make, m.model)) {
      // The sensor's long side is the image's long side (before Orientation).
      const double long_mm = std::max(s->width_mm, s->height_mm);
      fx = fy = *m.focal_length_mm / long_mm * std::max(ref_w, ref_h);
      source = IntrinsicsSource::sensor_database;
      found = true;
    }
  }
  if (!found) return std::nullopt;

  // Map the reference frame to the stored pixels (software may have resized them).
  int w = ref_w, h = ref_h;
  if (m.stored_width_px && m.stored_height_px && *m.stored_width_px > 0 && *m.stored_height_px > 0 &&
      (*m.stored_width_px != ref_w || *m.stored_height_px != ref_h)) {
    const double sw = *m.stored_width_px, sh = *m.stored_height_px;
    const double same = std::abs((sw / sh) / (double(ref_w) / ref_h) - 1.0);
    // 1 %: JPEG encoders round resized dimensions to whole pixels, so small images drift a little.
    if (same > 0.01 + 2.0 / std::min(sw, sh)) {  // cropped or rotated: EXIF focal data no longer applies
      warn(warnings, fmt::format("stored pixels {}x{} do not have the aspect of the EXIF size {}x{} "
                                 "(cropped or rotated by software); intrinsics unknown",
                                 *m.stored_width_px, *m.stored_height_px, ref_w, ref_h));
      return std::nullopt;
    }
    fx *= sw / ref_w;
    fy *= sh / ref_h;
    w = *m.stored_width_px;
    h = *m.stored_height_px;
  }
  Intrinsics k;
  k.source = source;
  // Orientation 5..8 transpose the image: display width is the stored height.
  if (m.orientation >= 5 && m.orientation <= 8) {
    std::swap(w, h);
    std::swap(fx, fy);
  }
  k.fx_px = fx;
  k.fy_px = fy;
  k.width_px = w;
  k.height_px = h;
  // Pixel centres sit at i + 0.5, so the centre of the image is exactly W/2, H/2.
  k.cx_px = w / 2.0;
  k.cy_px = h / 2.0;
  return k;
}
}  // namespace detail

std::optional<Intrinsics> derive_intrinsics(const PhotoMetadata& m) { return detail::derive_intrinsics(m, nullptr); }

const char* to_string(IntrinsicsSource s) {
  switch (s) {
    case IntrinsicsSource::focal_35mm_equivalent: return "focal_35mm_equivalent";
    case IntrinsicsSource::focal_plane_resolution: return "focal_plane_resolution";
    case IntrinsicsSource::sensor_database: return "sensor_database";
    case IntrinsicsSource::xmp_calibration: return "xmp_calibration";
  }
  return "unknown";
}
const char* to_string(AltitudeRef r) {
  return r == AltitudeRef::above_sea_level ? "above_sea_level" : "below_sea_level";
}
const char* to_string(DirectionRef r) { return r == DirectionRef::true_north ? "T" : "M"; }

}  // namespace ave::perception::photo
