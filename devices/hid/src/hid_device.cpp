#include "devices/hid/hid_device.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>
#include <hidapi/hidapi.h>
#include <spdlog/spdlog.h>

#include <fcntl.h>
#include <linux/hidraw.h>
#include <sys/ioctl.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <type_traits>
#include <variant>

namespace ave::devices::hid {

std::int64_t monotonic_now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

namespace {

// hidapi strings are wchar_t (UTF-32 on Linux); AVE's are UTF-8, bounded.
std::string to_utf8(const wchar_t* w) {
  std::string out;
  if (!w) return out;
  for (; *w && out.size() < base::core::max_device_text_bytes; ++w) {
    auto c = static_cast<std::uint32_t>(*w);
    if (c > 0x10FFFF || (c >= 0xD800 && c <= 0xDFFF)) c = 0xFFFD;
    if (c < 0x80) {
      out += static_cast<char>(c);
    } else if (c < 0x800) {
      out += static_cast<char>(0xC0 | (c >> 6));
      out += static_cast<char>(0x80 | (c & 0x3F));
    } else if (c < 0x10000) {
      out += static_cast<char>(0xE0 | (c >> 12));
      out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (c & 0x3F));
    } else {
      out += static_cast<char>(0xF0 | (c >> 18));
      out += static_cast<char>(0x80 | ((c >> 12) & 0x3F));
      out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (c & 0x3F));
    }
  }
  return out;
}

std::string bus_name(hid_bus_type bus) {
  switch (bus) {
    case HID_API_BUS_USB: return "usb";
    case HID_API_BUS_BLUETOOTH: return "bluetooth";
    case HID_API_BUS_I2C: return "i2c";
    case HID_API_BUS_SPI: return "spi";
    default: return "unknown";
  }
}

HidDeviceInfo info_from(const hid_device_info& d) {
  HidDeviceInfo info;
  info.path = d.path ? d.path : "";
  info.vendor_id = d.vendor_id;
  info.product_id = d.product_id;
  info.serial = to_utf8(d.serial_number);
  info.manufacturer = to_utf8(d.manufacturer_string);
  info.product = to_utf8(d.product_string);
  info.bus = bus_name(d.bus_type);
  info.interface_number = d.interface_number;
  return info;
}

void ensure_hidapi() {
  if (hid_init() != 0) throw base::core::InputError("hidapi", "hid_init failed");
}

std::string hid_error_text(hid_device* dev) {
  const wchar_t* e = hid_error(dev);
  std::string s = to_utf8(e);
  return s.empty() ? "unknown error" : s;
}

// HIDIOCGRDESC wraps _IOR; the macro expands to C casts, so keep it out of our -Wold-style-cast code.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wold-style-cast"
constexpr unsigned long ioctl_get_desc_size = HIDIOCGRDESCSIZE;
constexpr unsigned long ioctl_get_desc = HIDIOCGRDESC;
#pragma GCC diagnostic pop

std::optional<std::vector<std::uint8_t>> read_capped(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return std::nullopt;
  // Read at most the parser's limit + 1, so an overlong file is seen as such without reading it all.
  const std::size_t cap = DescriptorLimits{}.max_descriptor_bytes + 1;
  std::vector<std::uint8_t> bytes(cap);
  in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(cap));
  bytes.resize(static_cast<std::size_t>(in.gcount()));
  if (bytes.empty()) return std::nullopt;
  return bytes;
}

std::optional<std::vector<std::uint8_t>> descriptor_from_sysfs(const std::string& path) {
  const std::string node = std::filesystem::path(path).filename().string();
  if (node.rfind("hidraw", 0) != 0) return std::nullopt;
  const std::filesystem::path cls = std::filesystem::path("/sys/class/hidraw") / node;
  // The kernel links <hidraw>/device to the HID device; sysfs trees without that link (umockdev's)
  // still have the hidraw directory under <hid device>/hidraw/, so look two levels up too.
  if (auto b = read_capped(cls / "device" / "report_descriptor")) return b;
  std::error_code ec;
  const auto real = std::filesystem::canonical(cls, ec);
  if (ec) return std::nullopt;
  if (auto b = read_capped(real.parent_path().parent_path() / "report_descriptor")) return b;
  return std::nullopt;
}

std::optional<std::vector<std::uint8_t>> descriptor_from_ioctl(const std::string& path, std::string& why) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    why = fmt::format("open: {}", std::strerror(errno));
    return std::nullopt;
  }
  int size = 0;
  std::optional<std::vector<std::uint8_t>> out;
  if (ioctl(fd, ioctl_get_desc_size, &size) < 0) {
    why = fmt::format("HIDIOCGRDESCSIZE: {}", std::strerror(errno));
  } else if (size <= 0 || size > HID_MAX_DESCRIPTOR_SIZE) {
    why = fmt::format("HIDIOCGRDESCSIZE gave {} bytes", size);
  } else {
    hidraw_report_descriptor desc{};
    desc.size = static_cast<std::uint32_t>(size);
    if (ioctl(fd, ioctl_get_desc, &desc) < 0) {
      why = fmt::format("HIDIOCGRDESC: {}", std::strerror(errno));
    } else {
      out.emplace(desc.value, desc.value + desc.size);
    }
  }
  ::close(fd);
  return out;
}

// hidapi 0.13.1's hid_open_path frees an uninitialised pointer when the node refuses
// HIDIOCGRDESCSIZE (any non-hidraw node: seen crashing under umockdev's pty-backed node), so
// the node is checked here first and refused with an error instead.
bool answers_hidraw_ioctl(const std::string& path, std::string& why) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    why = fmt::format("open: {}", std::strerror(errno));
    return false;
  }
  int size = 0;
  const bool ok = ioctl(fd, ioctl_get_desc_size, &size) == 0;
  if (!ok) why = fmt::format("HIDIOCGRDESCSIZE: {}", std::strerror(errno));
  ::close(fd);
  return ok;
}

} // namespace

std::vector<std::uint8_t> read_report_descriptor(const std::string& hidraw_path) {
  if (auto s = descriptor_from_sysfs(hidraw_path)) return std::move(*s);
  std::string why;
  if (auto s = descriptor_from_ioctl(hidraw_path, why)) return std::move(*s);
  throw base::core::InputError(hidraw_path, "cannot read the HID report descriptor (sysfs report_descriptor absent; " + why + ")");
}

std::vector<SensorHubEntry> enumerate_sensor_hubs() {
  ensure_hidapi();
  std::vector<SensorHubEntry> out;
  hid_device_info* list = hid_enumerate(0, 0);
  for (const hid_device_info* d = list; d; d = d->next) {
    if (!d->path) continue;
    HidDeviceInfo info = info_from(*d);
    try {
      const auto bytes = read_report_descriptor(info.path);
      SensorHub hub = SensorHub::from_descriptor(bytes, info.path);
      if (!hub.has_sensors()) continue;
      for (const auto& w : hub.warnings()) spdlog::warn("hid: {}", w);
      out.push_back(SensorHubEntry{std::move(info), std::move(hub)});
    } catch (const base::core::InputError& e) {
      spdlog::warn("hid: skipping {}: {}", info.path, e.what());
    }
  }
  hid_free_enumeration(list);
  return out;
}

struct HidSensorDevice::Handle {
  hid_device* dev = nullptr;
  ~Handle() {
    if (dev) hid_close(dev);
  }
};

HidSensorDevice::HidSensorDevice(std::unique_ptr<Handle> handle, HidDeviceInfo info, SensorHub hub)
    : handle_(std::move(handle)), info_(std::move(info)), hub_(std::move(hub)) {
  std::size_t longest = 1;
  for (const auto& r : hub_.descriptor().reports) {
    if (r.type == ReportType::input) longest = std::max(longest, hub_.descriptor().wire_bytes(r));
  }
  // One spare byte so that a report longer than the descriptor says is seen as such.
  buffer_.resize(longest + 1);
}

HidSensorDevice::HidSensorDevice(HidSensorDevice&&) noexcept = default;
HidSensorDevice& HidSensorDevice::operator=(HidSensorDevice&&) noexcept = default;
HidSensorDevice::~HidSensorDevice() = default;

HidSensorDevice HidSensorDevice::open(const std::string& path) {
  ensure_hidapi();
  auto bytes = read_report_descriptor(path);
  SensorHub hub = SensorHub::from_descriptor(bytes, path);
  if (!hub.has_sensors()) throw base::core::InputError(path, "the HID report descriptor declares no HID sensors");
  for (const auto& w : hub.warnings()) spdlog::warn("hid: {}", w);
  std::string why;
  if (!answers_hidraw_ioctl(path, why)) throw base::core::InputError(path, "not a hidraw device node (" + why + ")");
  auto handle = std::make_unique<Handle>();
  handle->dev = hid_open_path(path.c_str());
  if (!handle->dev) throw base::core::InputError(path, "hid_open_path failed: " + hid_error_text(nullptr));
  HidDeviceInfo info;
  if (const hid_device_info* d = hid_get_device_info(handle->dev)) {
    info = info_from(*d);
  }
  info.path = path;
  spdlog::info("hid: opened {} ({:04x}:{:04x} {} {}, serial '{}'): {} sensor input(s), {} with properties", path,
               info.vendor_id, info.product_id, info.manufacturer, info.product, info.serial, hub.inputs().size(),
               hub.properties().size());
  return HidSensorDevice(std::move(handle), std::move(info), std::move(hub));
}

std::optional<std::vector<std::uint8_t>> HidSensorDevice::read_report(std::chrono::milliseconds timeout) {
  const int ms = static_cast<int>(std::clamp<std::chrono::milliseconds::rep>(timeout.count(), 0, 60'000));
  const int n = hid_read_timeout(handle_->dev, buffer_.data(), buffer_.size(), ms);
  if (n < 0) throw base::core::InputError(info_.path, "read failed: " + hid_error_text(handle_->dev));
  if (n == 0) return std::nullopt;
  return std::vector<std::uint8_t>(buffer_.begin(), buffer_.begin() + n);
}

std::vector<std::uint8_t> HidSensorDevice::get_feature_report(std::uint8_t report_id) {
  const auto& d = hub_.descriptor();
  const Report* r = d.find(ReportType::feature, report_id);
  if (!r) throw base::core::InputError(info_.path, fmt::format("no feature report {} in the descriptor", report_id));
  // hidapi always puts the report ID (0 without IDs) in byte 0.
  std::vector<std::uint8_t> buf(r->payload_bytes() + 1, 0);
  buf[0] = report_id;
  const int n = hid_get_feature_report(handle_->dev, buf.data(), buf.size());
  if (n < 0) throw base::core::InputError(info_.path, fmt::format("get feature report {}: {}", report_id, hid_error_text(handle_->dev)));
  buf.resize(static_cast<std::size_t>(n));
  if (n == 0) throw base::core::InputError(info_.path, fmt::format("get feature report {}: empty reply", report_id));
  // Without report IDs, byte 0 is hidapi's placeholder 0 (the kernel offsets the payload by one).
  if (!d.uses_report_ids) buf.erase(buf.begin());
  return buf;
}

void HidSensorDevice::send_feature_report(std::span<const std::uint8_t> report) {
  std::vector<std::uint8_t> buf;
  if (!hub_.descriptor().uses_report_ids) buf.push_back(0);
  buf.insert(buf.end(), report.begin(), report.end());
  if (hid_send_feature_report(handle_->dev, buf.data(), buf.size()) < 0) {
    throw base::core::InputError(info_.path, "send feature report: " + hid_error_text(handle_->dev));
  }
}

void HidSensorDevice::set_properties(const SensorProperties& sensor, const PropertySettings& wanted) {
  for (const std::uint8_t id : hub_.property_report_ids(sensor)) {
    PropertySettings here;
    if (wanted.report_interval_ms && sensor.report_interval && sensor.report_interval->report_id == id) here.report_interval_ms = wanted.report_interval_ms;
    if (wanted.reporting_state && sensor.reporting_state && sensor.reporting_state->report_id == id) here.reporting_state = wanted.reporting_state;
    if (wanted.power_state && sensor.power_state && sensor.power_state->report_id == id) here.power_state = wanted.power_state;
    if (!here.report_interval_ms && !here.reporting_state && !here.power_state) continue;
    const auto current = get_feature_report(id);
    send_feature_report(hub_.write_properties(sensor, current, here));
  }
}

PropertySettings HidSensorDevice::get_properties(const SensorProperties& sensor) {
  PropertySettings out;
  for (const std::uint8_t id : hub_.property_report_ids(sensor)) {
    const auto got = hub_.read_properties(sensor, get_feature_report(id));
    if (got.report_interval_ms) out.report_interval_ms = got.report_interval_ms;
    if (got.reporting_state) out.reporting_state = got.reporting_state;
    if (got.power_state) out.power_state = got.power_state;
  }
  return out;
}

base::core::DeviceHello HidSensorDevice::hello(std::int64_t host_ns) const {
  base::core::DeviceHello h;
  h.t.host_ns = host_ns;
  h.kind = "imu";
  h.make = info_.manufacturer;
  h.model = info_.product;
  h.serial = info_.serial;
  h.platform = "windows";
  h.config_json = fmt::format(R"({{"hid":{{"vendor_id":{},"product_id":{},"bus":"{}"}}}})", info_.vendor_id,
                              info_.product_id, info_.bus);
  return h;
}

HidRunStats HidSensorDevice::run(const std::function<void(base::core::DeviceMessage)>& on_message, std::stop_token stop,
                                 const std::function<void(const SensorReading&)>& on_reading,
                                 std::chrono::milliseconds poll) {
  HidRunStats stats;
  const std::string id = info_.identity().substr(0, base::core::max_device_id_bytes);
  on_message(base::core::DeviceMessage{id, hello(monotonic_now_ns())});
  while (!stop.stop_requested()) {
    std::optional<std::vector<std::uint8_t>> report;
    try {
      report = read_report(poll);
    } catch (const base::core::InputError& e) {
      ++stats.read_errors;
      spdlog::error("hid: {} ({}): {}; stopping this device", id, info_.path, e.what());
      break;
    }
    if (!report) continue;
    const std::int64_t host_ns = monotonic_now_ns();
    ++stats.reports;
    std::vector<SensorReading> readings;
    try {
      readings = hub_.decode(*report, host_ns);
    } catch (const base::core::InputError& e) {
      ++stats.decode_errors;
      // Rate-limited: the 1st, 10th, 100th ... bad report are logged.
      const auto n = stats.decode_errors;
      if (n == 1 || n == 10 || n == 100 || n % 1000 == 0) spdlog::warn("hid: {}: bad report #{}: {}", id, n, e.what());
      continue;
    }
    for (auto& r : readings) {
      std::visit(
          [&](auto& sample) {
            using T = std::decay_t<decltype(sample)>;
            if constexpr (std::is_same_v<T, OrientationSample> || std::is_same_v<T, InclinationSample>) {
              if (on_reading) {
                on_reading(SensorReading{sample});
                ++stats.other_readings;
              }
            } else {
              on_message(base::core::DeviceMessage{id, base::core::DevicePayload{sample}});
              ++stats.samples;
            }
          },
          r);
    }
  }
  return stats;
}

} // namespace ave::devices::hid
