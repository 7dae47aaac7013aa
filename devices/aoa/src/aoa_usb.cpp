#include "devices/aoa/aoa_usb.hpp"

#include <fmt/format.h>

#include <array>
#include <string_view>

namespace ave::devices::aoa {

namespace {

// bmRequestType: vendor request to the device (0x40 host-to-device, 0xC0 device-to-host).
constexpr std::uint8_t kVendorOut = 0x40;
constexpr std::uint8_t kVendorIn = 0xC0;

unsigned timeout_ms(std::chrono::milliseconds timeout) {
  // libusb treats 0 as "forever"; a handshake must never wait forever.
  const auto ms = timeout.count();
  if (ms < 1) return 1;
  if (ms > 3'600'000) return 3'600'000;
  return static_cast<unsigned>(ms);
}

struct BulkPair {
  std::optional<std::uint8_t> in, out;
  std::uint16_t in_packet = 0, out_packet = 0;
};

BulkPair bulk_endpoints(const libusb_interface_descriptor& alt) {
  BulkPair pair;
  for (int e = 0; e < alt.bNumEndpoints; ++e) {
    const libusb_endpoint_descriptor& ep = alt.endpoint[e];
    if ((ep.bmAttributes & LIBUSB_TRANSFER_TYPE_MASK) != LIBUSB_TRANSFER_TYPE_BULK) continue;
    if ((ep.bEndpointAddress & LIBUSB_ENDPOINT_DIR_MASK) == LIBUSB_ENDPOINT_IN) {
      if (!pair.in) {
        pair.in = ep.bEndpointAddress;
        pair.in_packet = ep.wMaxPacketSize;
      }
    } else if (!pair.out) {
      pair.out = ep.bEndpointAddress;
      pair.out_packet = ep.wMaxPacketSize;
    }
  }
  return pair;
}

std::optional<AoaEndpoints> to_endpoints(const libusb_interface_descriptor& alt) {
  const BulkPair pair = bulk_endpoints(alt);
  if (!pair.in || !pair.out) return std::nullopt;
  AoaEndpoints out;
  out.interface_number = alt.bInterfaceNumber;
  out.alt_setting = alt.bAlternateSetting;
  out.in_address = *pair.in;
  out.out_address = *pair.out;
  out.in_max_packet = pair.in_packet;
  out.out_max_packet = pair.out_packet;
  return out;
}

} // namespace

bool is_aoa_accessory(std::uint16_t vendor_id, std::uint16_t product_id) noexcept {
  if (vendor_id != kAoaVendorId) return false;
  return product_id == kAoaAccessoryPid || product_id == kAoaAccessoryAdbPid ||
         product_id == kAoaAccessoryAudioPid || product_id == kAoaAccessoryAudioAdbPid;
}

bool is_aoa_mode(std::uint16_t vendor_id, std::uint16_t product_id) noexcept {
  return vendor_id == kAoaVendorId && product_id >= kAoaAccessoryPid &&
         product_id <= kAoaAccessoryAudioAdbPid;
}

const char* to_string(AoaErrorKind kind) noexcept {
  switch (kind) {
    case AoaErrorKind::not_supported: return "not_supported";
    case AoaErrorKind::stalled: return "stalled";
    case AoaErrorKind::timed_out: return "timed_out";
    case AoaErrorKind::disconnected: return "disconnected";
    case AoaErrorKind::access_denied: return "access_denied";
    case AoaErrorKind::io_error: return "io_error";
    case AoaErrorKind::no_accessory_interface: return "no_accessory_interface";
    case AoaErrorKind::claim_failed: return "claim_failed";
    case AoaErrorKind::reenumeration_timeout: return "reenumeration_timeout";
    case AoaErrorKind::too_many_devices: return "too_many_devices";
  }
  return "unknown";
}

const char* to_string(AoaDetachReason reason) noexcept {
  switch (reason) {
    case AoaDetachReason::unplugged: return "unplugged";
    case AoaDetachReason::transfer_error: return "transfer_error";
    case AoaDetachReason::stopped: return "stopped";
  }
  return "unknown";
}

std::vector<std::uint16_t> default_android_vendor_ids() {
  return {
      0x18D1,  // Google
      0x04E8,  // Samsung
      0x2717,  // Xiaomi
      0x2A70,  // OnePlus
      0x22B8,  // Motorola
      0x1004,  // LG
      0x0FCE,  // Sony
      0x0BB4,  // HTC
      0x12D1,  // Huawei
      0x22D9,  // OPPO / realme
      0x2D95,  // vivo
      0x0B05,  // Asus
      0x17EF,  // Lenovo
      0x19D2,  // ZTE
      0x2E04,  // HMD (Nokia)
      0x2AE5,  // Fairphone
      0x2B0E,  // Nothing
  };
}

std::optional<AoaEndpoints> find_accessory_endpoints(const libusb_config_descriptor& config) {
  std::optional<AoaEndpoints> fallback;
  for (int i = 0; i < config.bNumInterfaces; ++i) {
    const libusb_interface& itf = config.interface[i];
    for (int a = 0; a < itf.num_altsetting; ++a) {
      const libusb_interface_descriptor& alt = itf.altsetting[a];
      if (alt.bInterfaceClass != LIBUSB_CLASS_VENDOR_SPEC) continue;
      const bool is_adb = alt.bInterfaceSubClass == 0x42 && alt.bInterfaceProtocol == 0x01;
      if (is_adb) continue;
      auto eps = to_endpoints(alt);
      if (!eps) continue;
      if (alt.bInterfaceSubClass == 0xFF && alt.bInterfaceProtocol == 0x00) return eps;
      if (!fallback) fallback = eps;
    }
  }
  return fallback;
}

std::string usb_bus_path(libusb_device* device) {
  std::array<std::uint8_t, 8> ports{};  // USB 3 allows at most 7 tiers below the root
  const int n = libusb_get_port_numbers(device, ports.data(), static_cast<int>(ports.size()));
  std::string path = fmt::format("usb:{}-", libusb_get_bus_number(device));
  if (n <= 0) return path + "0";
  for (int i = 0; i < n; ++i) {
    if (i > 0) path += '.';
    path += std::to_string(ports[static_cast<std::size_t>(i)]);
  }
  return path;
}

AoaErrorKind aoa_error_kind(int libusb_error) noexcept {
  switch (libusb_error) {
    case LIBUSB_ERROR_PIPE: return AoaErrorKind::stalled;
    case LIBUSB_ERROR_TIMEOUT: return AoaErrorKind::timed_out;
    case LIBUSB_ERROR_NO_DEVICE: return AoaErrorKind::disconnected;
    case LIBUSB_ERROR_ACCESS: return AoaErrorKind::access_denied;
    default: return AoaErrorKind::io_error;
  }
}

std::optional<std::string> check_identification(const AoaIdentification& id) {
  const std::array<std::pair<std::string_view, const std::string*>, 6> fields{{
      {"manufacturer", &id.manufacturer},
      {"model", &id.model},
      {"description", &id.description},
      {"version", &id.version},
      {"uri", &id.uri},
      {"serial", &id.serial},
  }};
  for (const auto& [name, value] : fields) {
    if (value->size() > kAoaMaxStringLength)
      return fmt::format("{}: {} bytes, at most {}", name, value->size(), kAoaMaxStringLength);
    if (value->find('\0') != std::string::npos) return fmt::format("{}: contains a NUL byte", name);
  }
  return std::nullopt;
}

int aoa_get_protocol(libusb_device_handle* handle, std::chrono::milliseconds timeout) {
  std::array<unsigned char, 2> reply{};
  const int r = libusb_control_transfer(handle, kVendorIn, kAoaGetProtocol, 0, 0, reply.data(),
                                        static_cast<std::uint16_t>(reply.size()), timeout_ms(timeout));
  if (r < 0) return r;
  if (r < 2) return LIBUSB_ERROR_IO;
  return reply[0] | (reply[1] << 8);
}

AoaHandshakeResult aoa_handshake(libusb_device_handle* handle, const AoaIdentification& id,
                                 std::chrono::milliseconds timeout) {
  AoaHandshakeResult result;
  if (auto bad = check_identification(id)) {
    result.kind = AoaErrorKind::io_error;
    result.message = "identification string " + *bad;
    return result;
  }
  const int protocol = aoa_get_protocol(handle, timeout);
  if (protocol < 0) {
    // A phone without AOA stalls the unknown vendor request; that is "not supported", not a
    // transient stall worth retrying.
    result.kind = protocol == LIBUSB_ERROR_PIPE || protocol == LIBUSB_ERROR_IO
                      ? AoaErrorKind::not_supported
                      : aoa_error_kind(protocol);
    result.message = fmt::format("GET_PROTOCOL failed: {}", libusb_error_name(protocol));
    return result;
  }
  result.protocol = protocol;
  if (protocol < 1) {
    result.kind = AoaErrorKind::not_supported;
    result.message = fmt::format("GET_PROTOCOL answered protocol {} (AOA needs >= 1)", protocol);
    return result;
  }
  const std::array<const std::string*, 6> strings{&id.manufacturer, &id.model, &id.description,
                                                  &id.version, &id.uri, &id.serial};
  for (std::size_t index = 0; index < strings.size(); ++index) {
    // The phone keeps each string up to its NUL; send it with the terminator.
    std::string payload = *strings[index];
    payload.push_back('\0');
    const int r = libusb_control_transfer(
        handle, kVendorOut, kAoaSendString, 0, static_cast<std::uint16_t>(index),
        reinterpret_cast<unsigned char*>(payload.data()), static_cast<std::uint16_t>(payload.size()),
        timeout_ms(timeout));
    if (r < 0 || static_cast<std::size_t>(r) != payload.size()) {
      const int err = r < 0 ? r : LIBUSB_ERROR_IO;
      result.kind = aoa_error_kind(err);
      result.message = fmt::format("SEND_STRING index {} failed: {}", index,
                                   r < 0 ? libusb_error_name(r) : "short write");
      return result;
    }
  }
  const int r = libusb_control_transfer(handle, kVendorOut, kAoaStart, 0, 0, nullptr, 0, timeout_ms(timeout));
  if (r < 0) {
    result.kind = aoa_error_kind(r);
    result.message = fmt::format("START failed: {}", libusb_error_name(r));
    return result;
  }
  result.ok = true;
  return result;
}

} // namespace ave::devices::aoa
