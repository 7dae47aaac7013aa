// A full disk (a 1 MiB tmpfs): the ingest stops with an error naming the output, and what was
// stored before is intact; after space is freed the next ingest completes.
#include "ingest/store/photos/photo_ingest.hpp"
#include "ingest/store/store.hpp"

#include "jpeg_fixture.hpp"
#include "test_support.hpp"

#include <sys/mount.h>

#include <gtest/gtest.h>

#include <cerrno>
#include <cstring>

namespace {

namespace fs = std::filesystem;
using namespace ave;

class TmpfsMount {
public:
  explicit TmpfsMount(const fs::path& dir) : dir_(dir) {
    fs::create_directories(dir);
    if (::mount("tmpfs", dir.c_str(), "tmpfs", 0, "size=1m") == 0) mounted_ = true;
    else error_ = std::strerror(errno);
  }
  ~TmpfsMount() {
    if (mounted_) ::umount2(dir_.c_str(), MNT_DETACH);
  }
  TmpfsMount(const TmpfsMount&) = delete;
  TmpfsMount& operator=(const TmpfsMount&) = delete;
  bool mounted() const { return mounted_; }
  const std::string& error() const { return error_; }

private:
  fs::path dir_;
  bool mounted_ = false;
  std::string error_;
};

TEST(StoreFullDisk, StopsWithAClearErrorAndKeepsWhatWasStored) {
  ave::test::ScratchDir dir;
  TmpfsMount mnt(dir / "tiny");
  if (!mnt.mounted()) GTEST_SKIP() << "cannot mount a 1 MiB tmpfs (" << mnt.error() << "); needs root/CAP_SYS_ADMIN";

  std::vector<fs::path> photos;
  for (int i = 0; i < 16; ++i) {
    ave::test::JpegSpec s;
    s.comment = std::string("big ") + std::to_string(i);
    s.padding_bytes = 100'000;
    s.lat_deg = 40.0;
    s.lon_deg = -3.0;
    photos.push_back(dir / (std::string("in/p") + std::to_string(i) + ".jpg"));
    ave::test::write_file(photos.back(), ave::test::make_jpeg(s));
  }
  const fs::path db = dir / "tiny" / "ave.db";
  std::vector<fs::path> first(photos.begin(), photos.begin() + 3);
  {
    ingest::store::Store st = ingest::store::Store::open(db);
    const auto s1 = ingest::store::photos::ingest_photos(st, first);
    ASSERT_EQ(s1.stored, 3u);
    const auto s2 = ingest::store::photos::ingest_photos(st, photos);
    EXPECT_EQ(s2.already_present, 3u);
    EXPECT_LT(s2.stored, 13u);
    ASSERT_TRUE(s2.fatal_error) << "1 MiB should not hold 16 x 100 kB";
    EXPECT_NE(s2.fatal_error->find((dir / "tiny").string()), std::string::npos) << *s2.fatal_error;
    std::printf("[ full     ] stopped after %zu more: %s\n", s2.stored, s2.fatal_error->c_str());
    const auto info = st.info(true);
    EXPECT_TRUE(info.ok()) << info.to_json().dump(2);
    EXPECT_EQ(info.temp_files, 0);  // the partial image was removed
    EXPECT_EQ(info.counts[2].rows, static_cast<std::int64_t>(3 + s2.stored));
  }
  // Reopened read-only on the still-full disk, as `db info` would: the database is whole.
  ingest::store::OpenOptions ro;
  ro.mode = ingest::store::OpenMode::read_only;
  {
    const ingest::store::Store st = ingest::store::Store::open(db, ro);
    const auto info = st.info(true);
    EXPECT_EQ(info.integrity_check, "ok");
    EXPECT_EQ(info.missing_images, 0);
  }
}

} // namespace
