#include "ave/base/core/error.hpp"
#include "devices/rig/rig_common.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

namespace ave::devices {
namespace {

TEST(RigJpeg, CompletenessCheck) {
  const std::vector<std::uint8_t> ok{0xFF, 0xD8, 0x01, 0x02, 0xFF, 0xD9};
  EXPECT_TRUE(rig::jpeg_is_complete(ok));
  auto padded = ok;
  padded.resize(64, 0);
  EXPECT_TRUE(rig::jpeg_is_complete(padded));
  EXPECT_FALSE(rig::jpeg_is_complete(std::vector<std::uint8_t>{0xFF, 0xD8, 0x01, 0x02}));
  EXPECT_FALSE(rig::jpeg_is_complete(std::vector<std::uint8_t>{0x00, 0xD8, 0xFF, 0xD9}));
  EXPECT_FALSE(rig::jpeg_is_complete(std::vector<std::uint8_t>{}));
  EXPECT_FALSE(rig::jpeg_is_complete(std::vector<std::uint8_t>(100, 0)));
}

TEST(RigJpeg, EncoderChecksTheImageBeforeReading) {
  std::vector<std::uint8_t> data(100);
  rig::RawImage img{rig::RawPixelFormat::yuyv, 64, 48, 128, data};
  EXPECT_THROW(rig::encode_raw_to_jpeg(img), base::core::InputError);  // 100 bytes for 6144
  img.stride_bytes = 10;                                // shorter than a row
  EXPECT_THROW(rig::encode_raw_to_jpeg(img), base::core::InputError);
  img = rig::RawImage{rig::RawPixelFormat::yuyv, 0, 48, 0, data};
  EXPECT_THROW(rig::encode_raw_to_jpeg(img), base::core::InputError);
  EXPECT_THROW(rig::make_jpeg_encoder(0), std::invalid_argument);
  EXPECT_EQ(rig::raw_image_bytes(rig::RawPixelFormat::nv12, 64, 48, 64), 64u * 48 * 3 / 2);
  EXPECT_EQ(rig::raw_image_bytes(rig::RawPixelFormat::yuyv, 100000, 48, 200000), 0u);
}

TEST(RigJpeg, Nv12EncodesToTheRightColour) {
  // Mid-grey luma with neutral chroma is grey in any BT.601 variant.
  std::vector<std::uint8_t> nv12(64 * 48 * 3 / 2, 128);
  std::fill(nv12.begin(), nv12.begin() + 64 * 48, std::uint8_t{120});
  const auto jpeg = rig::encode_raw_to_jpeg(rig::RawImage{rig::RawPixelFormat::nv12, 64, 48, 64, nv12}, 95);
  const cv::Mat img = cv::imdecode(jpeg, cv::IMREAD_COLOR);
  ASSERT_EQ(img.cols, 64);
  const cv::Scalar m = cv::mean(img);
  for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(m[ch], 120 * 255.0 / 219 - 16 * 255.0 / 219, 3.0) << ch;
}

TEST(RigIds, DeviceIdsAreBounded) {
  EXPECT_EQ(rig::bounded_device_id("abc"), "abc");
  EXPECT_EQ(rig::bounded_device_id(std::string(300, 'x')).size(), base::core::max_device_id_bytes);
  std::string utf8(127, 'a');
  utf8 += "\xC3\xA9";  // 'é' straddles the limit
  EXPECT_EQ(rig::bounded_device_id(utf8), std::string(127, 'a'));
}

} // namespace
} // namespace ave::devices
