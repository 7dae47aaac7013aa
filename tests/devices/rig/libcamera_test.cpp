// libcamera on a machine without a camera: the real manager, the real "no such camera" path.
#include "ave/base/core/error.hpp"
#include "devices/rig/libcamera_camera.hpp"

#include <gtest/gtest.h>

namespace ave::devices {
namespace {

TEST(Libcamera, ManagerStartsAndNamesAMissingCamera) {
  rig::LibcameraManager manager;
  EXPECT_FALSE(rig::LibcameraManager::version().empty());
  const auto cams = manager.cameras();
  for (const auto& c : cams) std::cout << "libcamera camera: " << c.id << " " << c.model << "\n";
  rig::LibcameraCameraConfig cfg;
  cfg.camera_id = "/base/ave/no-such-camera";
  try {
    rig::LibcameraCamera cam(manager, cfg);
    FAIL() << "opened a camera that does not exist";
  } catch (const base::core::InputError& e) {
    EXPECT_EQ(e.input(), cfg.camera_id);
    const std::string what = e.what();
    EXPECT_NE(what.find("no such libcamera camera"), std::string::npos) << what;
    EXPECT_NE(what.find(std::to_string(cams.size()) + " camera(s)"), std::string::npos) << what;
  }
  if (!cams.empty()) GTEST_SKIP() << "this machine has cameras; the zero-camera listing is not shown";
}

TEST(Libcamera, OneManagerPerProcess) {
  rig::LibcameraManager first;
  EXPECT_THROW(rig::LibcameraManager second, std::logic_error);
}

TEST(Libcamera, ConfigIsChecked) {
  rig::LibcameraManager manager;
  rig::LibcameraCameraConfig cfg;
  cfg.camera_id = "x";
  cfg.buffer_count = 1;
  EXPECT_THROW(rig::LibcameraCamera(manager, cfg), std::invalid_argument);
}

} // namespace
} // namespace ave::devices
