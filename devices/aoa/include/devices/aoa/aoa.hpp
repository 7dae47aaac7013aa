#pragma once
// Android phones over USB with the Android Open Accessory (AOA) protocol, through libusb.
//
// A phone plugged in normal mode (any VID:PID, e.g. 18D1:4EE7 or Samsung 04E8:6860) is asked to
// switch to accessory mode (GET_PROTOCOL, six identification strings, START); it then
// re-enumerates as 18D1:2D00 (accessory) or 18D1:2D01 (accessory + adb). AoaManager finds the
// accessory interface's bulk endpoints, claims it, and streams what the phone writes to its
// accessory as raw bytes through a callback. It does not decode AVE's framing (devices/framing
// does); the caller connects the two and may write bytes back to the phone's bulk OUT endpoint.
//
// Threads: one libusb event thread (bulk IN completions, hot-plug notifications) and one device
// thread (handshakes, opening, claiming, enumeration fallback, retries). Callbacks run on those
// threads; see AoaCallbacks.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace ave::devices::aoa {

// AOA control requests (vendor requests on endpoint 0), from the AOA specification.
inline constexpr std::uint8_t kAoaGetProtocol = 51;  // device-to-host, 2 bytes, LE protocol version
inline constexpr std::uint8_t kAoaSendString = 52;   // host-to-device, wIndex = string index
inline constexpr std::uint8_t kAoaStart = 53;        // host-to-device, no data

// USB ids of a phone in accessory mode (Google's VID, whatever the phone's maker).
inline constexpr std::uint16_t kAoaVendorId = 0x18D1;
inline constexpr std::uint16_t kAoaAccessoryPid = 0x2D00;       // accessory
inline constexpr std::uint16_t kAoaAccessoryAdbPid = 0x2D01;    // accessory + adb
inline constexpr std::uint16_t kAoaAudioPid = 0x2D02;           // audio only (no accessory interface)
inline constexpr std::uint16_t kAoaAudioAdbPid = 0x2D03;        // audio + adb (no accessory interface)
inline constexpr std::uint16_t kAoaAccessoryAudioPid = 0x2D04;  // accessory + audio
inline constexpr std::uint16_t kAoaAccessoryAudioAdbPid = 0x2D05;  // accessory + audio + adb

// True for the VID:PIDs that carry an accessory interface (2D00, 2D01, 2D04, 2D05).
bool is_aoa_accessory(std::uint16_t vendor_id, std::uint16_t product_id) noexcept;
// True for any VID:PID a phone takes in AOA mode (2D00..2D05).
bool is_aoa_mode(std::uint16_t vendor_id, std::uint16_t product_id) noexcept;

// The six identification strings sent with request 52, index 0..5. The phone matches an app by
// manufacturer + model (+ version) and shows description and URI when none is installed.
// Each string is sent NUL-terminated and must be at most kAoaMaxStringLength bytes, without NULs.
struct AoaIdentification {
  std::string manufacturer = "AVE";
  std::string model = "AVE Sensor Link";
  std::string description = "AVE augmented virtual environment: phone camera, IMU and GNSS stream";
  std::string version = "1";
  std::string uri;  // AVE has no public download page yet; set it to the app's page
  std::string serial = "AVE-HOST";
};
inline constexpr std::size_t kAoaMaxStringLength = 255;  // Android's f_accessory keeps 256 with NUL

// What identifies one phone across replugs.
struct AoaDeviceIdentity {
  std::string id;        // the USB serial number if the phone reports one, else bus_path
  std::string bus_path;  // "usb:<bus>-<port>.<port>...", e.g. "usb:1-2.3" (stable per physical port)
  std::string serial;    // USB iSerialNumber string, empty when absent or unreadable
  std::uint16_t vendor_id = 0;   // in accessory mode: 0x18D1
  std::uint16_t product_id = 0;  // 0x2D00, 0x2D01, 0x2D04 or 0x2D05
  bool operator==(const AoaDeviceIdentity&) const = default;
};

// A USB device in normal mode that could be asked to switch to accessory mode.
struct AoaCandidate {
  std::string bus_path;
  std::uint16_t vendor_id = 0;
  std::uint16_t product_id = 0;
};

enum class AoaErrorKind {
  not_supported,          // GET_PROTOCOL answered 0, a short reply, or a stall: no AOA support
  stalled,                // a string or START request was stalled (EPIPE)
  timed_out,              // a control transfer timed out (ETIMEDOUT)
  disconnected,           // the device went away during the handshake
  access_denied,          // the device node cannot be opened (udev rules / permissions)
  io_error,               // any other libusb error
  no_accessory_interface, // an accessory-mode device without a bulk IN/OUT accessory interface
  claim_failed,           // the accessory interface could not be claimed
  reenumeration_timeout,  // START was accepted, but no accessory appeared on that port in time
  too_many_devices,       // AoaManagerOptions::max_devices accessories are already streaming
};
const char* to_string(AoaErrorKind kind) noexcept;

// A problem with one device; always names its bus path.
struct AoaError {
  std::string bus_path;
  std::uint16_t vendor_id = 0;
  std::uint16_t product_id = 0;
  AoaErrorKind kind = AoaErrorKind::io_error;
  std::string message;  // what failed, for people (also logged)
  int attempt = 1;      // 1-based handshake attempt this error ended
  bool final = true;    // false when another attempt is scheduled
};

enum class AoaDetachReason {
  unplugged,       // the phone left the bus (or libusb reported NO_DEVICE)
  transfer_error,  // the bulk IN endpoint failed (stall, overflow, I/O error)
  stopped,         // AoaManager::stop()
};
const char* to_string(AoaDetachReason reason) noexcept;

struct AoaCallbacks {
  // A phone in accessory mode was opened and its interface claimed; data follows. Device thread.
  std::function<void(const AoaDeviceIdentity&)> on_attach;
  // Bytes read from the accessory's bulk IN endpoint, in arrival order, with host_ns =
  // CLOCK_MONOTONIC (ns) taken when the transfer completed. The span is valid only during the
  // call: copy what you keep, return quickly. Event thread; never before on_attach or after
  // on_detach for that device.
  std::function<void(const AoaDeviceIdentity&, std::span<const std::uint8_t>, std::int64_t)> on_data;
  // Streaming ended; exactly once per on_attach. Device thread.
  std::function<void(const AoaDeviceIdentity&, AoaDetachReason)> on_detach;
  // A handshake or open failed. Device thread. Optional.
  std::function<void(const AoaError&)> on_error;
  // Decides whether a device in normal mode gets the handshake. When empty, the VID allow-list
  // in AoaManagerOptions decides. Device thread. Optional.
  std::function<bool(const AoaCandidate&)> should_handshake;
};

// USB vendor ids of common Android phone makers (Google, Samsung, Xiaomi, OnePlus, Motorola, LG,
// Sony, HTC, Huawei, OPPO/realme, vivo, Asus, Lenovo, ZTE, HMD/Nokia, Fairphone, Nothing).
std::vector<std::uint16_t> default_android_vendor_ids();

struct AoaManagerOptions {
  AoaIdentification identification;
  std::vector<std::uint16_t> vendor_allow_list = default_android_vendor_ids();
  std::size_t transfer_size = 16 * 1024;     // bytes per bulk IN transfer, [64, 1 MiB]
  std::size_t transfers_per_device = 4;      // bulk IN transfers kept in flight, [1, 32]
  std::chrono::milliseconds control_timeout{1000};       // per AOA control transfer, [1 ms, 60 s]
  int max_handshake_attempts = 3;                        // per plug-in, [1, 10]
  std::chrono::milliseconds retry_delay{500};            // between attempts, [0, 60 s]
  std::chrono::milliseconds reenumeration_timeout{5000}; // START -> accessory arrival, [1 ms, 60 s]
  std::chrono::milliseconds unplug_grace{2000};  // transfers still pending after a LEFT, [1 ms, 60 s]
  bool use_hotplug = true;  // false: periodic enumeration even where libusb has hot-plug
  std::chrono::milliseconds enumeration_interval{500};   // fallback period, [10 ms, 60 s]
  std::size_t max_devices = 16;                          // accessories streaming at once, [1, 64]
};

// The result of AoaManager::write.
struct AoaWriteResult {
  enum class Status { ok, no_device, timed_out, error };
  Status status = Status::error;
  std::size_t written = 0;  // bytes accepted by the phone (may be short on timeout)
  std::string message;      // empty when ok
};

class AoaManager {
public:
  // Validates the options (throws ave::base::core::InputError naming "aoa options" and the bad field). Does
  // not touch USB yet.
  AoaManager(AoaManagerOptions options, AoaCallbacks callbacks);
  ~AoaManager();  // stop()
  AoaManager(const AoaManager&) = delete;
  AoaManager& operator=(const AoaManager&) = delete;

  // Creates the libusb context, registers hot-plug (or starts the enumeration fallback) and the
  // threads. Devices already plugged in are handled as arrivals. Throws std::runtime_error if
  // libusb cannot be initialised or start() was already called.
  void start();
  // Ends every stream (on_detach with AoaDetachReason::stopped), joins the threads, closes the
  // context. Idempotent; safe to call from any thread except the callbacks'.
  void stop();

  // True after start() when libusb hot-plug notifications drive arrivals (false: enumeration).
  bool uses_hotplug() const noexcept;

  // Writes bytes to the bulk OUT endpoint of the attached device whose identity id is
  // `device_id`, blocking up to `timeout` (>= 1 ms). Thread-safe; not from on_data.
  AoaWriteResult write(const std::string& device_id, std::span<const std::uint8_t> bytes,
                       std::chrono::milliseconds timeout);

  // The devices attached now.
  std::vector<AoaDeviceIdentity> attached() const;

  struct Impl;

private:
  std::unique_ptr<Impl> impl_;
};

} // namespace ave::devices::aoa
