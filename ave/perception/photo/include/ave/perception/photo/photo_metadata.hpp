#pragma once
// Photo metadata: EXIF and XMP read into typed, unit-named fields and a pinhole camera model.
// Reads JPEG, TIFF, PNG, WebP and (where the build allows) HEIC/HEIF. Every field is optional:
// absent means the file did not say, or said something unsound (then `warnings` says which).
#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace ave::perception::photo {

// EXIF GPSAltitudeRef: 0 = above sea level, 1 = below.
enum class AltitudeRef { above_sea_level, below_sea_level };
// EXIF GPSImgDirectionRef / GPSDestBearingRef: "T" = true north, "M" = magnetic north.
enum class DirectionRef { true_north, magnetic_north };

struct GpsInfo {
  double lat_deg = 0.0;  // WGS84 latitude, degrees in [-90, 90], south negative (GPSLatitudeRef applied)
  double lon_deg = 0.0;  // WGS84 longitude, degrees in [-180, 180], west negative (GPSLongitudeRef applied)
  // GPSAltitude signed by GPSAltitudeRef (below sea level negative), metres. Phones and drones write
  // it above mean sea level (h_msl_m in CONVENTIONS.md); EXIF does not say which datum, so the
  // store must treat it as orthometric and never as ellipsoidal.
  std::optional<double> alt_m;
  std::optional<AltitudeRef> alt_ref;
  // GPSDateStamp + GPSTimeStamp (UTC by definition), ns since the Unix epoch.
  std::optional<std::int64_t> gps_time_utc_ns;
  std::optional<double> hpos_error_m;  // GPSHPositioningError, metres
  std::optional<double> dop;           // GPSDOP (dimensionless)
  std::optional<double> img_direction_deg;  // GPSImgDirection in [0, 360), the camera's heading
  std::optional<DirectionRef> img_direction_ref;
  std::optional<double> dest_bearing_deg;   // GPSDestBearing in [0, 360)
  std::optional<DirectionRef> dest_bearing_ref;
  // "exif" when read from the EXIF GPS IFD, "xmp" when taken from XMP exif:GPS* as a fallback.
  std::string source = "exif";
};

enum class TimeZoneState {
  utc_known,          // OffsetTimeOriginal (or a zone in XMP exif:DateTimeOriginal) fixes the offset
  local_zone_unknown  // only the camera's local wall clock is known
};

struct CaptureTime {
  // DateTimeOriginal + SubSecTimeOriginal exactly as written (the camera's local wall clock),
  // in ns since 1970-01-01T00:00:00 *of that clock* (i.e. as if the clock were UTC).
  std::int64_t local_ns = 0;
  // OffsetTimeOriginal (e.g. "+02:00" -> 120), minutes east of UTC.
  std::optional<int> utc_offset_min;
  TimeZoneState state = TimeZoneState::local_zone_unknown;
  // local_ns - offset, when the offset is known; nullopt in the local_zone_unknown state.
  std::optional<std::int64_t> utc_ns() const;
};

enum class IntrinsicsSource {
  focal_35mm_equivalent,   // FocalLengthIn35mmFilm, scaled by the image diagonal
  focal_plane_resolution,  // FocalLength x FocalPlaneX/YResolution
  sensor_database,         // FocalLength with a sensor width from the built-in make/model table
  xmp_calibration          // XMP camera calibration (e.g. DJI drone-dji:CalibratedFocalLength)
};

// Pinhole intrinsics in pixels for the image as displayed, i.e. after applying the EXIF
// Orientation (CONVENTIONS.md): origin at the top-left corner of the top-left pixel, x right, y down.
struct Intrinsics {
  double fx_px = 0.0, fy_px = 0.0, cx_px = 0.0, cy_px = 0.0;
  IntrinsicsSource source = IntrinsicsSource::focal_35mm_equivalent;
  int width_px = 0, height_px = 0;  // the image size after applying Orientation
};

// Camera attitude recorded by the device (people's convention, CONVENTIONS.md): yaw clockwise
// from north, pitch positive up, roll positive clockwise seen from behind, degrees.
struct CameraPoseHint {
  std::optional<double> yaw_deg, pitch_deg, roll_deg;
  std::string source;  // "xmp:drone-dji:Gimbal", "xmp:drone-dji:Flight", "xmp:GPano:Pose"
};

struct PhotoMetadata {
  std::string file;                // the name given to read_photo_metadata
  std::string format;              // "jpeg", "tiff", "png", "heif", "webp", ...
  std::string make, model;         // IFD0 Make/Model (XMP tiff:Make/Model as a fallback); empty when absent
  std::string lens;                // LensModel, else XMP aux:Lens / exifEX:LensModel; empty when absent
  std::string lens_make;           // LensMake; empty when absent
  std::optional<double> focal_length_mm;       // FocalLength (true focal length)
  std::optional<double> focal_length_35mm_mm;  // FocalLengthIn35mmFilm
  std::optional<double> focal_plane_x_resolution, focal_plane_y_resolution;  // pixels per unit
  std::optional<int> focal_plane_resolution_unit;  // EXIF unit code: 2 = inch, 3 = cm, 4 = mm, 5 = um
  // Pixel dimensions as encoded (before Orientation): PixelXDimension/PixelYDimension, else the
  // image's own size.
  std::optional<int> image_width_px, image_height_px;
  // The encoded image's own pixel size (JPEG frame header, PNG IHDR, ...), before Orientation.
  // Differs from image_width_px when software resized the pixels but kept the camera's EXIF.
  std::optional<int> stored_width_px, stored_height_px;
  int orientation = 1;  // EXIF Orientation 1..8; 1 when absent or invalid (with a warning if invalid)
  std::optional<GpsInfo> gps;
  std::optional<CaptureTime> capture_time;
  std::optional<Intrinsics> intrinsics;     // nullopt = unknown (a state, never a silent default)
  std::optional<CameraPoseHint> pose_hint;  // from XMP, when the device wrote one
  std::vector<std::string> warnings;        // fields that were present but unsound, one line each
};

// Largest input read_photo_metadata accepts (bytes); larger files throw InputError. Bounds the
// memory and time any one file may cost.
inline constexpr std::uintmax_t max_photo_file_bytes = 256ull * 1024 * 1024;

// Reads EXIF and XMP from an image file. Throws ave::base::core::InputError(file, why) when the file cannot
// be read at all or is not an image Exiv2 (or libheif) recognises; otherwise returns whatever is
// sound, with a warning for each field that was present but unusable. Thread-safe.
PhotoMetadata read_photo_metadata(const std::filesystem::path& file);
// The same for an image held in memory; `name` is used in errors and as PhotoMetadata::file.
PhotoMetadata read_photo_metadata(std::span<const std::uint8_t> bytes, std::string name);

// Computes intrinsics from the metadata's focal fields and pixel size (the same rules
// read_photo_metadata applies); nullopt when they do not determine a camera.
std::optional<Intrinsics> derive_intrinsics(const PhotoMetadata& meta);

// The `ave exif --json` object for one file: file, make, model, lens, datetime_original
// (local, ISO 8601), datetime_original_utc (ISO 8601 with Z, or null), gps {lat, lon, alt_m,
// alt_ref, gps_time_utc, img_direction_deg, img_direction_ref, dest_bearing_deg, dest_bearing_ref,
// hpos_error_m, dop} or null, focal_length_mm, focal_length_35mm, image_width, image_height,
// orientation, intrinsics {fx, fy, cx, cy, width, height, source} or null, pose_hint or null,
// warnings [...], error (null).
nlohmann::json to_exif_json(const PhotoMetadata& meta);
// The same object's shape for a file that could not be read: every field null, error = message.
nlohmann::json exif_error_json(const std::string& file, const std::string& error);

// Names used in JSON and reports.
const char* to_string(IntrinsicsSource source);
const char* to_string(AltitudeRef ref);
const char* to_string(DirectionRef ref);

}  // namespace ave::perception::photo
