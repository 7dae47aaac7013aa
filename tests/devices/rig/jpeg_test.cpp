#include "ave/core/error.hpp"
#include "ave/devices/rig_common.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

namespace ave::devices {
namespace {

TEST(RigJpeg, CompletenessCheck) {
  const std::vector<std::uint8_t> ok{0xFF, 0xD8, 0x01, 0x02, 0xFF, 0xD9};
  EXPECT_TRUE(jpeg_is_complete(ok));
  auto padded = ok;
  padded.resize(64, 0);
  EXPECT_TRUE(jpeg_is_complete(padded));
  EXPECT_FALSE(jpeg_is_complete(std::vector<std::uint8_t>{0xFF, 0xD8, 0x01, 0x02}));
  EXPECT_FALSE(jpeg_is_complete(std::vector<std::uint8_t>{0x00, 0xD8, 0xFF, 0xD9}));
  EXPECT_FALSE(jpeg_is_complete(std::vector<std::uint8_t>{}));
  EXPECT_FALSE(jpeg_is_complete(std::vector<std::uint8_t>(100, 0)));
}

TEST(RigJpeg, EncoderChecksTheImageBeforeReading) {
  std::vector<std::uint8_t> data(100);
  RawImage img{RawPixelFormat::yuyv, 64, 48, 128, data};
  EXPECT_THROW(encode_raw_to_jpeg(img), InputError);  // 100 bytes for 6144
  img.stride_bytes = 10;                                // shorter than a row
  EXPECT_THROW(encode_raw_to_jpeg(img), InputError);
  img = RawImage{RawPixelFormat::yuyv, 0, 48, 0, data};
  EXPECT_THROW(encode_raw_to_jpeg(img), InputError);
  EXPECT_THROW(make_jpeg_encoder(0), std::invalid_argument);
  EXPECT_EQ(raw_image_bytes(RawPixelFormat::nv12, 64, 48, 64), 64u * 48 * 3 / 2);
  EXPECT_EQ(raw_image_bytes(RawPixelFormat::yuyv, 100000, 48, 200000), 0u);
}

TEST(RigJpeg, Nv12EncodesToTheRightColour) {
  // Mid-grey luma with neutral chroma is grey in any BT.601 variant.
  std::vector<std::uint8_t> nv12(64 * 48 * 3 / 2, 128);
  std::fill(nv12.begin(), nv12.begin() + 64 * 48, std::uint8_t{120});
  const auto jpeg = encode_raw_to_jpeg(RawImage{RawPixelFormat::nv12, 64, 48, 64, nv12}, 95);
  const cv::Mat img = cv::imdecode(jpeg, cv::IMREAD_COLOR);
  ASSERT_EQ(img.cols, 64);
  const cv::Scalar m = cv::mean(img);
  for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(m[ch], 120 * 255.0 / 219 - 16 * 255.0 / 219, 3.0) << ch;
}

TEST(RigIds, DeviceIdsAreBounded) {
  EXPECT_EQ(bounded_device_id("abc"), "abc");
  EXPECT_EQ(bounded_device_id(std::string(300, 'x')).size(), max_device_id_bytes);
  std::string utf8(127, 'a');
  utf8 += "\xC3\xA9";  // 'é' straddles the limit
  EXPECT_EQ(bounded_device_id(utf8), std::string(127, 'a'));
}

} // namespace
} // namespace ave::devices
