#pragma once
// The libusb layer of AOA: the handshake on an open device handle, finding the accessory
// interface in a configuration descriptor, and naming a device by its bus path. AoaManager uses
// these; they are public so that tools and tests can drive one device directly.
#include "devices/aoa/aoa.hpp"

#include <libusb.h>

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

namespace ave::devices::aoa {

// The accessory interface and its two bulk endpoints, as the descriptor gives them.
struct AoaEndpoints {
  std::uint8_t interface_number = 0;
  std::uint8_t alt_setting = 0;
  std::uint8_t in_address = 0;   // bulk IN, bit 7 set
  std::uint8_t out_address = 0;  // bulk OUT, bit 7 clear
  std::uint16_t in_max_packet = 0;
  std::uint16_t out_max_packet = 0;
};

// Finds the accessory interface: the first alt setting of class/subclass/protocol FF/FF/00 with
// one bulk IN and one bulk OUT endpoint; failing that, the first vendor-class (FF) interface that
// is not adb (FF/42/01) and has both. nullopt when there is none.
std::optional<AoaEndpoints> find_accessory_endpoints(const libusb_config_descriptor& config);

// "usb:<bus>-<port>.<port>..." from libusb's bus number and port chain; "usb:<bus>-0" for a root
// hub. Stable across re-enumeration on the same physical port.
std::string usb_bus_path(libusb_device* device);

// Maps a libusb error code (negative) to the AOA error kind it means during a handshake.
AoaErrorKind aoa_error_kind(int libusb_error) noexcept;

struct AoaHandshakeResult {
  bool ok = false;
  int protocol = 0;  // the version GET_PROTOCOL answered (0 when it failed)
  AoaErrorKind kind = AoaErrorKind::io_error;  // meaningful when !ok
  std::string message;                          // which step failed and libusb's error name
};

// Validates the identification strings: each at most kAoaMaxStringLength bytes, no NUL inside.
// Returns the first problem ("model: 300 bytes, at most 255"), or nullopt.
std::optional<std::string> check_identification(const AoaIdentification& id);

// GET_PROTOCOL (request 51, IN, 2 bytes). Returns the protocol version (>= 0), or a negative
// libusb error; a reply shorter than 2 bytes gives LIBUSB_ERROR_IO.
int aoa_get_protocol(libusb_device_handle* handle, std::chrono::milliseconds timeout);

// The full handshake on a device in normal mode: GET_PROTOCOL (must be >= 1), the six strings
// (request 52, index 0..5, each NUL-terminated), START (request 53). Synchronous; must not run on
// the libusb event thread. The device re-enumerates afterwards; `handle` is then stale.
AoaHandshakeResult aoa_handshake(libusb_device_handle* handle, const AoaIdentification& id,
                                 std::chrono::milliseconds timeout);

} // namespace ave::devices::aoa
