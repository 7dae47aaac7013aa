// libcamera on a machine without a camera: the real manager, the real "no such camera" path.
#include "ave/core/error.hpp"
#include "ave/devices/libcamera_camera.hpp"

#include <gtest/gtest.h>

namespace ave::devices {
namespace {

TEST(Libcamera, ManagerStartsAndNamesAMissingCamera) {
  LibcameraManager manager;
  EXPECT_FALSE(LibcameraManager::version().empty());
  const auto cams = manager.cameras();
  for (const auto& c : cams) std::cout << "libcamera camera: " << c.id << " " << c.model << "\n";
  LibcameraCameraConfig cfg;
  cfg.camera_id = "/base/ave/no-such-camera";
  try {
    LibcameraCamera cam(manager, cfg);
    FAIL() << "opened a camera that does not exist";
  } catch (const InputError& e) {
    EXPECT_EQ(e.input(), cfg.camera_id);
    const std::string what = e.what();
    EXPECT_NE(what.find("no such libcamera camera"), std::string::npos) << what;
    EXPECT_NE(what.find(std::to_string(cams.size()) + " camera(s)"), std::string::npos) << what;
  }
  if (!cams.empty()) GTEST_SKIP() << "this machine has cameras; the zero-camera listing is not shown";
}

TEST(Libcamera, OneManagerPerProcess) {
  LibcameraManager first;
  EXPECT_THROW(LibcameraManager second, std::logic_error);
}

TEST(Libcamera, ConfigIsChecked) {
  LibcameraManager manager;
  LibcameraCameraConfig cfg;
  cfg.camera_id = "x";
  cfg.buffer_count = 1;
  EXPECT_THROW(LibcameraCamera(manager, cfg), std::invalid_argument);
}

} // namespace
} // namespace ave::devices
