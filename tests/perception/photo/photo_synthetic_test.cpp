// read_photo_metadata on fixtures written in memory with Exiv2 (a blank JPEG plus chosen tags),
// so every rule (signs, refs, time zones, orientation, each intrinsics source) is checked
// against values known exactly.
#include "ave/base/core/error.hpp"
#include "photo_reference.hpp"
#include "ave/perception/photo/photo_metadata.hpp"

#include <gtest/gtest.h>

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wold-style-cast"
#pragma GCC diagnostic ignored "-Woverloaded-virtual"
#include <exiv2/exiv2.hpp>
#pragma GCC diagnostic pop

#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace {

using ave::perception::photo::test::diag35;

using ave::perception::photo::read_photo_metadata;

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
// A blank JPEG from Exiv2 with the tags `fill` sets.
std::vector<std::uint8_t> make_jpeg(const std::function<void(Exiv2::ExifData&, Exiv2::XmpData&)>& fill) {
  Exiv2::MemIo::AutoPtr io(new Exiv2::MemIo);
  Exiv2::BasicIo::AutoPtr bio(io.release());
  Exiv2::Image::AutoPtr img = Exiv2::ImageFactory::create(Exiv2::ImageType::jpeg, bio);
  Exiv2::ExifData ed;
  Exiv2::XmpData xd;
  fill(ed, xd);
  img->setExifData(ed);
  img->setXmpData(xd);
  img->writeMetadata();
  Exiv2::BasicIo& out = img->io();
  out.seek(0, Exiv2::BasicIo::beg);
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(out.size()));
  out.read(bytes.data(), static_cast<long>(bytes.size()));
  return bytes;
}
#pragma GCC diagnostic pop

ave::perception::photo::PhotoMetadata read(const std::vector<std::uint8_t>& b) {
  return read_photo_metadata(std::span<const std::uint8_t>(b), "synthetic.jpg");
}


TEST(PhotoSynthetic, GpsSignsAltitudeAndDirections) {
  const auto m = read(make_jpeg([](Exiv2::ExifData& e, Exiv2::XmpData&) {
    e["Exif.GPSInfo.GPSLatitudeRef"] = "S";
    e["Exif.GPSInfo.GPSLatitude"] = "33/1 51/1 3000/100";  // 33 deg 51' 30"
    e["Exif.GPSInfo.GPSLongitudeRef"] = "W";
    e["Exif.GPSInfo.GPSLongitude"] = "70/1 3/2 0/1";  // 70 deg 1.5'
    e["Exif.GPSInfo.GPSAltitudeRef"] = Exiv2::byte(1);
    e["Exif.GPSInfo.GPSAltitude"] = "4123/10";
    e["Exif.GPSInfo.GPSDateStamp"] = "2021:03:04";
    e["Exif.GPSInfo.GPSTimeStamp"] = "5/1 6/1 785/100";
    e["Exif.GPSInfo.GPSImgDirectionRef"] = "M";
    e["Exif.GPSInfo.GPSImgDirection"] = "2701/10";
    e["Exif.GPSInfo.GPSDestBearingRef"] = "T";
    e["Exif.GPSInfo.GPSDestBearing"] = "90/1";
    e["Exif.GPSInfo.GPSDOP"] = "5/2";
    e["Exif.GPSInfo.GPSHPositioningError"] = "7/2";
  }));
  ASSERT_TRUE(m.gps) << (m.warnings.empty() ? "" : m.warnings.front());
  EXPECT_DOUBLE_EQ(m.gps->lat_deg, -(33 + 51 / 60.0 + 30 / 3600.0));
  EXPECT_DOUBLE_EQ(m.gps->lon_deg, -(70 + 1.5 / 60.0));
  ASSERT_TRUE(m.gps->alt_m);
  EXPECT_DOUBLE_EQ(*m.gps->alt_m, -412.3);
  EXPECT_EQ(m.gps->alt_ref, ave::perception::photo::AltitudeRef::below_sea_level);
  // 2021-03-04T05:06:07.85Z
  EXPECT_EQ(m.gps->gps_time_utc_ns, 1614834367850000000LL);
  EXPECT_DOUBLE_EQ(m.gps->img_direction_deg.value_or(-1), 270.1);
  EXPECT_EQ(m.gps->img_direction_ref, ave::perception::photo::DirectionRef::magnetic_north);
  EXPECT_DOUBLE_EQ(m.gps->dest_bearing_deg.value_or(-1), 90.0);
  EXPECT_EQ(m.gps->dest_bearing_ref, ave::perception::photo::DirectionRef::true_north);
  EXPECT_DOUBLE_EQ(m.gps->dop.value_or(-1), 2.5);
  EXPECT_DOUBLE_EQ(m.gps->hpos_error_m.value_or(-1), 3.5);
  const auto j = ave::perception::photo::to_exif_json(m);
  EXPECT_EQ(j["gps"]["gps_time_utc"], "2021-03-04T05:06:07.85Z");
  EXPECT_EQ(j["gps"]["img_direction_ref"], "M");
  EXPECT_TRUE(j["error"].is_null());
}

TEST(PhotoSynthetic, MissingHemisphereRefDropsPositionWithWarning) {
  const auto m = read(make_jpeg([](Exiv2::ExifData& e, Exiv2::XmpData&) {
    e["Exif.GPSInfo.GPSLatitude"] = "10/1 0/1 0/1";
    e["Exif.GPSInfo.GPSLongitude"] = "20/1 0/1 0/1";
  }));
  EXPECT_FALSE(m.gps);
  ASSERT_FALSE(m.warnings.empty());
  EXPECT_NE(m.warnings.front().find("GPSLatitudeRef"), std::string::npos);
}

TEST(PhotoSynthetic, CaptureTimeWithOffsetAndSubseconds) {
  const auto m = read(make_jpeg([](Exiv2::ExifData& e, Exiv2::XmpData&) {
    e["Exif.Photo.DateTimeOriginal"] = "2022:07:16 16:27:30";
    e["Exif.Photo.SubSecTimeOriginal"] = "05";
    e["Exif.Photo.OffsetTimeOriginal"] = "+02:00";
  }));
  ASSERT_TRUE(m.capture_time);
  EXPECT_EQ(m.capture_time->state, ave::perception::photo::TimeZoneState::utc_known);
  EXPECT_EQ(m.capture_time->utc_offset_min, 120);
  // 2022-07-16T16:27:30.05 local = 14:27:30.05Z = 1657981650.05 s
  EXPECT_EQ(m.capture_time->local_ns, 1657988850050000000LL);
  EXPECT_EQ(m.capture_time->utc_ns(), 1657981650050000000LL);
  EXPECT_EQ(ave::perception::photo::to_exif_json(m)["datetime_original_utc"], "2022-07-16T14:27:30.05Z");
}

TEST(PhotoSynthetic, LocalTimeWithoutZoneIsUnknownNotUtc) {
  const auto m = read(make_jpeg([](Exiv2::ExifData& e, Exiv2::XmpData&) {
    e["Exif.Photo.DateTimeOriginal"] = "2015:04:10 20:12:23";
  }));
  ASSERT_TRUE(m.capture_time);
  EXPECT_EQ(m.capture_time->state, ave::perception::photo::TimeZoneState::local_zone_unknown);
  EXPECT_FALSE(m.capture_time->utc_ns());
  const auto j = ave::perception::photo::to_exif_json(m);
  EXPECT_TRUE(j["datetime_original_utc"].is_null());
  EXPECT_EQ(j["datetime_original"], "2015-04-10T20:12:23");
}

TEST(PhotoSynthetic, PlaceholderDateIsRejectedWithWarning) {
  const auto m = read(make_jpeg([](Exiv2::ExifData& e, Exiv2::XmpData&) {
    e["Exif.Photo.DateTimeOriginal"] = "0000:00:00 00:00:00";
  }));
  EXPECT_FALSE(m.capture_time);
  ASSERT_EQ(m.warnings.size(), 1u);
  EXPECT_NE(m.warnings[0].find("DateTimeOriginal"), std::string::npos);
}

// Intrinsics rules on metadata built directly (derive_intrinsics is what the reader applies).
ave::perception::photo::PhotoMetadata camera(int w, int h, int orientation) {
  ave::perception::photo::PhotoMetadata m;
  m.image_width_px = m.stored_width_px = w;
  m.image_height_px = m.stored_height_px = h;
  m.orientation = orientation;
  return m;
}

TEST(PhotoIntrinsics, Focal35EquivalentUsesDiagonalAndOrientationSwaps) {
  for (const int orientation : {1, 3, 5, 6, 7, 8}) {
    auto m = camera(4000, 3000, orientation);
    m.focal_length_mm = 4.15;
    m.focal_length_35mm_mm = 29;
    const auto k = ave::perception::photo::derive_intrinsics(m);
    ASSERT_TRUE(k);
    EXPECT_EQ(k->source, ave::perception::photo::IntrinsicsSource::focal_35mm_equivalent);
    const bool swapped = orientation >= 5;
    EXPECT_EQ(k->width_px, swapped ? 3000 : 4000);
    EXPECT_EQ(k->height_px, swapped ? 4000 : 3000);
    EXPECT_NEAR(k->fx_px, 29.0 * 5000.0 / diag35, 1e-9);
    EXPECT_NEAR(k->fy_px, 29.0 * 5000.0 / diag35, 1e-9);
    EXPECT_DOUBLE_EQ(k->cx_px, k->width_px / 2.0);
    EXPECT_DOUBLE_EQ(k->cy_px, k->height_px / 2.0);
  }
}

TEST(PhotoIntrinsics, FocalPlaneResolutionUnitsAndResizedImage) {
  auto m = camera(3000, 2000, 1);
  m.focal_length_mm = 50;
  m.focal_plane_x_resolution = 1000;  // px per cm -> 100 px/mm, sensor 30 mm wide
  m.focal_plane_y_resolution = 1000;
  m.focal_plane_resolution_unit = 3;
  auto k = ave::perception::photo::derive_intrinsics(m);
  ASSERT_TRUE(k);
  EXPECT_EQ(k->source, ave::perception::photo::IntrinsicsSource::focal_plane_resolution);
  EXPECT_DOUBLE_EQ(k->fx_px, 5000.0);
  // The same camera data on pixels resized to 1500x1000 by software.
  m.stored_width_px = 1500;
  m.stored_height_px = 1000;
  k = ave::perception::photo::derive_intrinsics(m);
  ASSERT_TRUE(k);
  EXPECT_DOUBLE_EQ(k->fx_px, 2500.0);
  EXPECT_EQ(k->width_px, 1500);
  // Cropped to another aspect: the EXIF focal data no longer describes these pixels.
  m.stored_width_px = 1000;
  EXPECT_FALSE(ave::perception::photo::derive_intrinsics(m));
  // A resolution implying a 0.3 mm sensor is rejected rather than used.
  m = camera(3000, 2000, 1);
  m.focal_length_mm = 50;
  m.focal_plane_x_resolution = 100000;
  m.focal_plane_resolution_unit = 3;
  EXPECT_FALSE(ave::perception::photo::derive_intrinsics(m));
}

TEST(PhotoIntrinsics, SensorTableAgreesWithThe35mmEquivalentItReplaces) {
  // Files that carry both: the table's sensor must reproduce the camera's own f35 to 5 % (f35 is
  // rounded to whole mm, and makers quote sensor sizes as "approx.").
  struct Case { const char* make; const char* model; double f_mm, f35_mm; int w, h; };
  for (const Case& c : {Case{"NIKON CORPORATION", "NIKON D3100", 85, 127, 4608, 3072},
                        Case{"NIKON CORPORATION", "NIKON D70s", 60, 90, 3008, 2000},
                        Case{"Hasselblad", "L1D-20c", 10.26, 28, 5472, 3648}}) {
    auto m = camera(c.w, c.h, 1);
    m.make = c.make;
    m.model = c.model;
    m.focal_length_mm = c.f_mm;
    const auto k = ave::perception::photo::derive_intrinsics(m);
    ASSERT_TRUE(k) << c.model;
    EXPECT_EQ(k->source, ave::perception::photo::IntrinsicsSource::sensor_database);
    const double f35_from_table = k->fx_px * diag35 / std::hypot(c.w, c.h);
    EXPECT_NEAR(f35_from_table / c.f35_mm, 1.0, 0.05) << c.model;
  }
  auto unknown = camera(4000, 3000, 1);
  unknown.make = "Nobody";
  unknown.focal_length_mm = 5;
  EXPECT_FALSE(ave::perception::photo::derive_intrinsics(unknown)) << "unknown stays unknown, never a default";
}

TEST(PhotoSynthetic, EndToEndIntrinsicsScaleToStoredPixels) {
  // Exiv2's blank JPEG is 1x1 px; EXIF says 1000x1000 (same aspect): scaled by 1/1000.
  const auto m = read(make_jpeg([](Exiv2::ExifData& e, Exiv2::XmpData&) {
    e["Exif.Photo.FocalLength"] = "26/1";
    e["Exif.Photo.FocalLengthIn35mmFilm"] = std::uint16_t(26);
    e["Exif.Photo.PixelXDimension"] = std::uint32_t(1000);
    e["Exif.Photo.PixelYDimension"] = std::uint32_t(1000);
  }));
  ASSERT_EQ(m.stored_width_px, 1);
  ASSERT_TRUE(m.intrinsics);
  EXPECT_NEAR(m.intrinsics->fx_px, 26.0 * std::hypot(1000, 1000) / diag35 / 1000.0, 1e-12);
}

TEST(PhotoSynthetic, WrongTypesAndXmpFallbacks) {
  const auto m = read(make_jpeg([](Exiv2::ExifData& e, Exiv2::XmpData& x) {
    e["Exif.Image.Make"] = std::uint16_t(7);  // ASCII tag stored as SHORT
    e["Exif.Image.Orientation"] = std::uint16_t(9);
    x["Xmp.exif.GPSLatitude"] = "0,4.216010S";
    x["Xmp.exif.GPSLongitude"] = "34,22.916110E";
    x["Xmp.exif.GPSAltitude"] = "136169/100";
    x["Xmp.exif.GPSAltitudeRef"] = "0";
    x["Xmp.exif.GPSImgDirection"] = "1763/10";
    x["Xmp.exif.GPSImgDirectionRef"] = "T";
  }));
  EXPECT_TRUE(m.make.empty());
  EXPECT_EQ(m.orientation, 1);
  EXPECT_GE(m.warnings.size(), 2u);
  ASSERT_TRUE(m.gps);
  EXPECT_EQ(m.gps->source, "xmp");
  EXPECT_NEAR(m.gps->lat_deg, -4.216010 / 60.0, 1e-12);
  EXPECT_NEAR(m.gps->lon_deg, 34 + 22.916110 / 60.0, 1e-12);
  EXPECT_DOUBLE_EQ(m.gps->alt_m.value_or(0), 1361.69);
  EXPECT_DOUBLE_EQ(m.gps->img_direction_deg.value_or(0), 176.3);
}

TEST(PhotoErrors, NotAnImageAndEmptyInputThrowInputErrorNamingTheFile) {
  const std::vector<std::uint8_t> junk = {'h', 'e', 'l', 'l', 'o', ' ', 'w', 'o', 'r', 'l', 'd', '\n'};
  try {
    read_photo_metadata(std::span<const std::uint8_t>(junk), "junk.bin");
    FAIL() << "junk accepted";
  } catch (const ave::base::core::InputError& e) {
    EXPECT_EQ(e.input(), "junk.bin");
  }
  EXPECT_THROW(read_photo_metadata(std::span<const std::uint8_t>(), "empty.jpg"), ave::base::core::InputError);
  EXPECT_THROW(read_photo_metadata(std::filesystem::path("/nonexistent/x.jpg")), ave::base::core::InputError);
  const auto j = ave::perception::photo::exif_error_json("x.jpg", "bad");
  EXPECT_EQ(j["error"], "bad");
  EXPECT_TRUE(j["gps"].is_null());
  EXPECT_TRUE(j.contains("intrinsics"));
}

TEST(PhotoSynthetic, DjiGimbalPoseFromXmp) {
  Exiv2::XmpProperties::registerNs("http://www.dji.com/drone-dji/1.0/", "drone-dji");
  const auto m = read(make_jpeg([](Exiv2::ExifData&, Exiv2::XmpData& x) {
    x["Xmp.drone-dji.GimbalYawDegree"] = "-127.1";
    x["Xmp.drone-dji.GimbalPitchDegree"] = "+1.00";
    x["Xmp.drone-dji.GimbalRollDegree"] = "+0.00";
    x["Xmp.drone-dji.FlightYawDegree"] = "-97.0";
  }));
  ASSERT_TRUE(m.pose_hint);
  EXPECT_EQ(m.pose_hint->source, "xmp:drone-dji:Gimbal");
  EXPECT_DOUBLE_EQ(m.pose_hint->yaw_deg.value_or(0), -127.1);
  EXPECT_DOUBLE_EQ(m.pose_hint->pitch_deg.value_or(0), 1.0);
}

}  // namespace
