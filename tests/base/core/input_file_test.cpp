// What base::core checks of inputs before anything reads them: regular files (never a FIFO
// waited on) and encoded images read far enough to know they are whole and of their size.
#include "ave/base/core/error.hpp"
#include "ave/base/core/image_header.hpp"
#include "ave/base/core/regular_file.hpp"
#include "ave/base/core/temp_dir.hpp"
#include "ave/base/core/terminal_text.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace ave::base::core {
namespace {

namespace fs = std::filesystem;

std::string refusal(const fs::path& p) {
  try {
    require_regular_file(p);
  } catch (const InputError& e) {
    EXPECT_EQ(e.input(), p.string());
    return e.what();
  }
  return "";
}

TEST(RegularFile, FifosDevicesFoldersAndLoopsAreRefusedWithoutBlocking) {
  const fs::path dir = make_temporary_directory("ave-regular-");
  ASSERT_EQ(::mkfifo((dir / "fifo").c_str(), 0600), 0);
  fs::create_symlink(dir / "loop", dir / "loop");
  std::ofstream(dir / "file") << "x";
  EXPECT_NE(refusal(dir / "fifo").find("a FIFO"), std::string::npos);
  EXPECT_NE(refusal("/dev/zero").find("a character device"), std::string::npos);
  EXPECT_NE(refusal(dir).find("a directory"), std::string::npos);
  EXPECT_NE(refusal(dir / "loop").find("cannot read"), std::string::npos);
  EXPECT_NE(refusal(dir / "absent").find("no such file"), std::string::npos);
  EXPECT_EQ(refusal(dir / "file"), "");
  // Opening: a FIFO with no writer would block a plain open(); this returns at once.
  EXPECT_THROW(open_regular_file(dir / "fifo"), InputError);
  const int fd = open_regular_file(dir / "file");
  EXPECT_GE(fd, 0);
  char c = 0;
  EXPECT_EQ(::read(fd, &c, 1), 1);  // a blocking read of a regular file works as ever
  ::close(fd);
  fs::remove_all(dir);
}

std::vector<std::uint8_t> encoded(const char* ext, int w, int h) {
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(40, 90, 200));
  cv::circle(img, {w / 2, h / 2}, std::min(w, h) / 3, cv::Scalar(250, 250, 250), -1);
  std::vector<std::uint8_t> out;
  EXPECT_TRUE(cv::imencode(ext, img, out));
  return out;
}

TEST(ImageHeader, WholeImagesGiveTheirSizeAndDamagedOnesAreNamed) {
  const auto jpeg = encoded(".jpg", 100, 60);
  const auto h = read_image_header(jpeg, ImageFormat::jpeg);
  ASSERT_TRUE(h) << h.problem;
  EXPECT_EQ(h.width_px, 100u);
  EXPECT_EQ(h.height_px, 60u);
  auto padded = jpeg;  // as a camera driver hands it over: zeros to the end of its buffer
  padded.resize(jpeg.size() + 4096, 0x00);
  EXPECT_TRUE(read_image_header(padded, ImageFormat::jpeg)) << read_image_header(padded, ImageFormat::jpeg).problem;
  const auto png = encoded(".png", 33, 17);
  const auto p = read_image_header(png, ImageFormat::png);
  ASSERT_TRUE(p) << p.problem;
  EXPECT_EQ(p.width_px, 33u);
  EXPECT_EQ(p.height_px, 17u);

  std::vector<std::uint8_t> noise(5000);
  for (std::size_t i = 0; i < noise.size(); ++i) noise[i] = static_cast<std::uint8_t>(i * 2654435761U >> 11);
  noise[0] = 0xFF, noise[1] = 0xD8, noise[2] = 0xFF;
  EXPECT_FALSE(read_image_header(noise, ImageFormat::jpeg));
  const std::vector<std::uint8_t> cut(jpeg.begin(), jpeg.begin() + static_cast<std::ptrdiff_t>(jpeg.size() / 2));
  EXPECT_NE(read_image_header(cut, ImageFormat::jpeg).problem.find("truncated"), std::string::npos);
  const std::vector<std::uint8_t> head_only(jpeg.begin(), jpeg.begin() + 20);
  EXPECT_FALSE(read_image_header(head_only, ImageFormat::jpeg));
  const std::vector<std::uint8_t> png_cut(png.begin(), png.end() - 5);
  EXPECT_NE(read_image_header(png_cut, ImageFormat::png).problem.find("truncated"), std::string::npos);
  auto png_bad_crc = png;
  png_bad_crc[18] ^= 0x01;  // the width, under IHDR's CRC
  EXPECT_NE(read_image_header(png_bad_crc, ImageFormat::png).problem.find("CRC"), std::string::npos);
  EXPECT_FALSE(read_image_header(png, ImageFormat::jpeg));
  EXPECT_FALSE(read_image_header(jpeg, ImageFormat::png));
  EXPECT_FALSE(read_image_header({}, ImageFormat::jpeg));
  EXPECT_FALSE(read_image_header({}, ImageFormat::png));
}

TEST(TerminalText, ControlsAndBrokenUtf8AreEscapedPrintableTextIsKept) {
  EXPECT_EQ(terminal_safe("Pixel 8 \xc3\xa9t\xc3\xa9\n\tok"), "Pixel 8 \xc3\xa9t\xc3\xa9\n\tok");  // UTF-8, newline, tab
  EXPECT_EQ(terminal_safe("a\x1b[2Jb"), "a\\x1b[2Jb");
  EXPECT_EQ(terminal_safe("\x07\x7f\r"), "\\x07\\x7f\\x0d");
  EXPECT_EQ(terminal_safe("\xc2\x9b" "31m"), "\\xc2\\x9b31m");  // C1 CSI as UTF-8
  EXPECT_EQ(terminal_safe("\xff\xc3"), "\\xff\\xc3");             // not UTF-8
  EXPECT_EQ(terminal_safe("\xed\xa0\x80"), "\\xed\\xa0\\x80");     // a surrogate
}

} // namespace
} // namespace ave::base::core
