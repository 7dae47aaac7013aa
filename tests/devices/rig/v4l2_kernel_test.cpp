// V4l2Camera at the real kernel boundary, as far as this machine allows.
#include "ave/base/core/error.hpp"
#include "devices/rig/v4l2_camera.hpp"

#include <gtest/gtest.h>

#include <filesystem>

namespace ave::devices {
namespace {

TEST(V4l2Kernel, DevNullIsNotAV4l2Device) {
  rig::V4l2CameraConfig c;
  c.path = "/dev/null";
  try {
    rig::V4l2Camera cam(c);
    FAIL() << "/dev/null opened as a camera";
  } catch (const base::core::InputError& e) {
    EXPECT_EQ(e.input(), "/dev/null");
    const std::string what = e.what();
    EXPECT_NE(what.find("/dev/null"), std::string::npos) << what;
    EXPECT_NE(what.find("not a V4L2 device"), std::string::npos) << what;
  }
}

TEST(V4l2Kernel, MissingPathNamesIt) {
  rig::V4l2CameraConfig c;
  c.path = "/dev/video-ave-does-not-exist";
  try {
    rig::V4l2Camera cam(c);
    FAIL() << "a missing path opened";
  } catch (const base::core::InputError& e) {
    EXPECT_EQ(e.input(), c.path);
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos) << e.what();
  }
}

TEST(V4l2Kernel, EnumeratesVideoNodes) {
  bool any = false;
  for (const auto& entry : std::filesystem::directory_iterator("/dev")) {
    if (entry.path().filename().string().rfind("video", 0) == 0) any = true;
  }
  if (!any) GTEST_SKIP() << "no /dev/video* on this machine";
  const auto devices = rig::list_v4l2_devices();
  for (const auto& d : devices) {
    EXPECT_EQ(d.path.rfind("/dev/video", 0), 0u);
    EXPECT_FALSE(d.card.empty()) << d.path;
    std::cout << d.path << ": " << d.card << " (" << d.bus_info << "), " << d.formats.size() << " formats\n";
  }
}

} // namespace
} // namespace ave::devices
