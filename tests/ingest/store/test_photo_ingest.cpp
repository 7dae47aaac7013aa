// Photos into the store: listing order and filters, frames with intrinsics and time, 'exif' geo
// poses, "already present" on re-ingest, bad files counted and named while the rest continue.
#include "ingest/store/photos/photo_ingest.hpp"
#include "ingest/store/sha256.hpp"
#include "ingest/store/store.hpp"

#include "jpeg_fixture.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <fstream>

namespace {

namespace fs = std::filesystem;
using namespace ave;

ave::test::JpegSpec gps_spec(int i) {
  ave::test::JpegSpec s;
  s.comment = std::string("photo ") + std::to_string(i);
  s.datetime_original = std::string("2023:06:01 12:00:0") + std::to_string(i % 10);
  s.offset_time = "+02:00";
  s.lat_deg = 48.137154 + 0.001 * i;
  s.lon_deg = -11.576124;
  s.alt_m = 519.25;
  s.img_direction_deg = 123.5;
  return s;
}

TEST(PhotoListing, RecursiveCaseInsensitiveSortedAndNamedErrors) {
  ave::test::ScratchDir dir;
  for (const char* name : {"b/z.JPG", "a.jpeg", "b/c/d.HeIc", "x.tiff", "y.tif", "p.png", "q.heif", "note.txt", "raw.dng"})
    ave::test::write_file(dir / name, {1, 2, 3});
  const auto listing = ingest::store::photos::list_photo_files({dir.path(), dir / "note.txt", dir / "missing"});
  std::vector<std::string> names;
  for (const auto& f : listing.files) names.push_back(f.lexically_relative(dir.path()).string());
  EXPECT_EQ(names, (std::vector<std::string>{"a.jpeg", "b/c/d.HeIc", "b/z.JPG", "note.txt", "p.png", "q.heif", "x.tiff", "y.tif"}));
  ASSERT_EQ(listing.errors.size(), 1u);
  EXPECT_EQ(listing.errors[0].first, (dir / "missing").string());
}

TEST(PhotoIngest, FramesGeoPosesAndDeduplication) {
  ave::test::ScratchDir dir;
  std::vector<fs::path> files;
  for (int i = 0; i < 3; ++i) {
    files.push_back(dir / (std::string("in/p") + std::to_string(i) + ".jpg"));
    ave::test::write_file(files.back(), ave::test::make_jpeg(gps_spec(i)));
  }
  ave::test::JpegSpec no_gps;
  no_gps.comment = "no gps";
  files.push_back(dir / "in/q.JPEG");
  ave::test::write_file(files.back(), ave::test::make_jpeg(no_gps));

  ingest::store::Store st = ingest::store::Store::open(dir / "ave.db");
  std::vector<ingest::store::photos::PhotoItemResult> items;
  const auto summary = ingest::store::photos::ingest_photos(st, files, {"first"},
                                             [&](const ingest::store::photos::PhotoItemResult& r, std::size_t, std::size_t) { items.push_back(r); });
  EXPECT_EQ(summary.stored, 4u) << summary.to_json().dump(2);
  EXPECT_EQ(summary.failed, 0u);
  EXPECT_EQ(summary.with_gps, 3u);
  ASSERT_EQ(items.size(), 4u);

  const auto f0 = st.frame_by_image(ingest::store::sha256_file_hex(files[0]));
  ASSERT_TRUE(f0);
  EXPECT_EQ(f0->source, ingest::store::FrameSource::photo);
  EXPECT_TRUE(f0->device_id);
  ASSERT_TRUE(f0->local_ns);
  ASSERT_TRUE(f0->utc_ns);
  EXPECT_EQ(*f0->local_ns - *f0->utc_ns, 120LL * 60 * 1'000'000'000);  // +02:00
  EXPECT_EQ(f0->utc_offset_min, 120);
  EXPECT_EQ(f0->image_ext, "jpg");
  ASSERT_TRUE(f0->intrinsics) << f0->meta.dump(2);
  EXPECT_GT(f0->intrinsics->fx_px, 0);
  EXPECT_EQ(f0->meta["make"], "AVE");
  const auto geo = st.geo_poses_of_frame(f0->id);
  ASSERT_EQ(geo.size(), 1u);
  EXPECT_EQ(geo[0].source, ingest::store::GeoPoseSource::exif);
  EXPECT_NEAR(geo[0].lat_deg, 48.137154, 1e-6);
  EXPECT_NEAR(geo[0].lon_deg, -11.576124, 1e-6);
  ASSERT_TRUE(geo[0].h_msl_m);
  EXPECT_NEAR(*geo[0].h_msl_m, 519.25, 1e-9);
  EXPECT_FALSE(geo[0].h_ellipsoid_m);
  EXPECT_EQ(geo[0].heading_deg, 123.5);
  EXPECT_EQ(geo[0].heading_true_north, true);
  const auto fq = st.frame_by_image(ingest::store::sha256_file_hex(files[3]));
  ASSERT_TRUE(fq);
  EXPECT_TRUE(st.geo_poses_of_frame(fq->id).empty());
  EXPECT_FALSE(fq->utc_ns);  // no offset: only the local clock is known
  EXPECT_TRUE(fq->local_ns);

  // Again, plus a copy of one photo under another name: nothing new.
  fs::copy_file(files[1], dir / "in/copy.jpg");
  files.push_back(dir / "in/copy.jpg");
  const auto again = ingest::store::photos::ingest_photos(st, files);
  EXPECT_EQ(again.stored, 0u);
  EXPECT_EQ(again.already_present, 5u);
  const auto info = st.info(true);
  EXPECT_TRUE(info.ok()) << info.to_json().dump(2);
  EXPECT_EQ(info.counts[2].table, "frames");
  EXPECT_EQ(info.counts[2].rows, 4);
  EXPECT_EQ(info.orphan_images, 0);
  EXPECT_EQ(info.sessions.size(), 2u);
}

TEST(PhotoIngest, BadFilesAreCountedAndNamedAndTheRestContinue) {
  ave::test::ScratchDir dir;
  std::vector<fs::path> files{dir / "a.jpg", dir / "broken.jpg", dir / "c.jpg", dir / "gone.jpg"};
  ave::test::write_file(files[0], ave::test::make_jpeg(gps_spec(1)));
  ave::test::write_file(files[1], {'n', 'o', 't', ' ', 'a', ' ', 'j', 'p', 'e', 'g'});
  ave::test::write_file(files[2], ave::test::make_jpeg(gps_spec(2)));
  ingest::store::Store st = ingest::store::Store::open(dir / "ave.db");
  const auto summary = ingest::store::photos::ingest_photos(st, files);
  EXPECT_EQ(summary.stored, 2u);
  EXPECT_EQ(summary.failed, 2u);
  ASSERT_EQ(summary.errors.size(), 2u);
  EXPECT_EQ(summary.errors[0].first, files[1].string());
  EXPECT_NE(summary.errors[0].second.find("broken.jpg"), std::string::npos) << summary.errors[0].second;
  EXPECT_EQ(summary.errors[1].first, files[3].string());
  EXPECT_FALSE(summary.fatal_error);
  const auto info = st.info(true);
  EXPECT_TRUE(info.ok());
  EXPECT_EQ(info.orphan_images, 0);  // a bad file never reaches the image store
  EXPECT_EQ(summary.to_json()["failed"], 2);
}

} // namespace
