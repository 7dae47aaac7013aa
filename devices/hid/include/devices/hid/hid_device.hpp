#pragma once
// HID sensor hubs through hidapi (hidraw backend, Linux): enumerate the ones whose report
// descriptor declares HID sensors, open one by path, read its input reports and deliver them as
// ave::base::core::DeviceMessage, set sensor properties through feature reports.
//
// hidapi 0.13.1 has no hid_get_report_descriptor, so the descriptor is read from sysfs
// (/sys/class/hidraw/<node>/device/report_descriptor), falling back to the HIDIOCGRDESC ioctl
// on the node. hid_init() is called as needed (it is idempotent); hid_exit() is never called,
// because it would pull the library from under other open devices in the process.
#include "ave/base/core/device_messages.hpp"
#include "devices/hid/hid_sensors.hpp"

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <stop_token>
#include <string>
#include <vector>

namespace ave::devices::hid {

struct HidDeviceInfo {
  std::string path;           // hidapi path: /dev/hidrawN
  std::uint16_t vendor_id = 0;
  std::uint16_t product_id = 0;
  std::string serial;         // UTF-8, empty when the device has none
  std::string manufacturer;
  std::string product;
  std::string bus;            // "usb", "bluetooth", "i2c", "spi", "unknown"
  int interface_number = -1;
  // The device's identity in DeviceMessage::device: its serial when it has one, else its path.
  std::string identity() const { return serial.empty() ? path : serial; }
};

// Reads the report descriptor of a hidraw node (path /dev/hidrawN): sysfs first, then the
// HIDIOCGRDESC ioctl. Throws ave::base::core::InputError naming the path when neither works.
std::vector<std::uint8_t> read_report_descriptor(const std::string& hidraw_path);

struct SensorHubEntry {
  HidDeviceInfo info;
  SensorHub hub;
};

// All hidraw devices whose descriptor declares HID sensors (inputs or properties). Devices whose
// descriptor cannot be read or parsed are skipped with a logged warning.
std::vector<SensorHubEntry> enumerate_sensor_hubs();

struct HidRunStats {
  std::uint64_t reports = 0;        // input reports read
  std::uint64_t samples = 0;        // DeviceMessages delivered (hello excluded)
  std::uint64_t other_readings = 0; // orientation/inclination readings delivered to on_reading
  std::uint64_t decode_errors = 0;  // reports that did not decode (too short ...)
  std::uint64_t read_errors = 0;    // read failures (the device went away): end the loop
};

class HidSensorDevice {
public:
  // Opens `path` (/dev/hidrawN) and reads and maps its descriptor. Throws ave::base::core::InputError when
  // it cannot be opened, its descriptor cannot be read or parsed, or it declares no sensors.
  static HidSensorDevice open(const std::string& path);

  HidSensorDevice(HidSensorDevice&&) noexcept;
  HidSensorDevice& operator=(HidSensorDevice&&) noexcept;
  ~HidSensorDevice();

  const HidDeviceInfo& info() const { return info_; }
  const SensorHub& hub() const { return hub_; }

  // One input report as the device sent it (ID byte first when the descriptor uses IDs), or
  // nullopt when none came within `timeout`. Throws ave::base::core::InputError when the read fails.
  std::optional<std::vector<std::uint8_t>> read_report(std::chrono::milliseconds timeout);

  // A feature report in SensorHub's wire format (ID byte only when the descriptor uses IDs).
  // Throws ave::base::core::InputError on failure or an unknown report ID.
  std::vector<std::uint8_t> get_feature_report(std::uint8_t report_id);
  void send_feature_report(std::span<const std::uint8_t> report);

  // Reads the sensor's property report(s), sets `wanted` leaving every other field as read
  // (get-modify-set), writes them back. Throws as SensorHub::write_properties and on I/O errors.
  void set_properties(const SensorProperties& sensor, const PropertySettings& wanted);
  PropertySettings get_properties(const SensorProperties& sensor);

  // A DeviceHello describing this device (kind "imu", platform "windows": the HID sensor axes).
  base::core::DeviceHello hello(std::int64_t host_ns) const;

  // Reads reports until `stop` is requested or a read fails (the device disappeared): first a
  // DeviceHello, then every accel/gyro/mag/GNSS sample as a DeviceMessage (device =
  // info().identity(), host_ns = CLOCK_MONOTONIC when the read returned). Orientation and
  // inclination readings, which DeviceMessage has no payload for, go to `on_reading` when given.
  // A report that does not decode is counted and logged (rate-limited) and skipped. A read
  // failure is logged, counted, and ends the loop; it is never thrown. `poll` bounds how long a
  // stop request waits.
  HidRunStats run(const std::function<void(base::core::DeviceMessage)>& on_message, std::stop_token stop,
                  const std::function<void(const SensorReading&)>& on_reading = {},
                  std::chrono::milliseconds poll = std::chrono::milliseconds(100));

private:
  struct Handle;
  HidSensorDevice(std::unique_ptr<Handle> handle, HidDeviceInfo info, SensorHub hub);
  std::unique_ptr<Handle> handle_;
  HidDeviceInfo info_;
  SensorHub hub_;
  std::vector<std::uint8_t> buffer_;
};

// host CLOCK_MONOTONIC in ns.
std::int64_t monotonic_now_ns();

} // namespace ave::devices::hid
