#pragma once
// USB devices emulated at the usbdevfs boundary with umockdev: sysfs entries (descriptors,
// busnum, devnum) that libusb enumerates, uevents that libusb's udev hot-plug monitor sees, and
// the /dev/bus/usb/BBB/DDD ioctls (SUBMITURB, REAPURB[NDELAY], DISCARDURB, CLAIMINTERFACE, ...)
// answered by a programmable handler (umockdev_testbed_attach_ioctl + "handle-ioctl"), the way
// the kernel would. Needs the process to run with libumockdev-preload.so in LD_PRELOAD.
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

typedef struct _UMockdevTestbed UMockdevTestbed;
typedef struct _UMockdevIoctlBase UMockdevIoctlBase;
typedef struct _UMockdevIoctlClient UMockdevIoctlClient;
typedef struct _UMockdevIoctlData UMockdevIoctlData;

namespace ave::test::usb {

struct ControlSetup {
  std::uint8_t request_type = 0;
  std::uint8_t request = 0;
  std::uint16_t value = 0;
  std::uint16_t index = 0;
  std::uint16_t length = 0;
};

// One control transfer as the device saw it: the 8 setup bytes and, for OUT, the data stage.
struct ControlRecord {
  ControlSetup setup;
  std::vector<std::uint8_t> setup_bytes;  // exactly as on the wire
  std::vector<std::uint8_t> data;         // OUT data stage (empty for IN)
};

// How the device answers one control transfer.
struct ControlReply {
  enum class Action { complete, stall, never_complete, disconnect };
  Action action = Action::complete;
  std::vector<std::uint8_t> data;  // IN data stage (cut to wLength)
  static ControlReply ok(std::vector<std::uint8_t> d = {}) { return {Action::complete, std::move(d)}; }
  static ControlReply stall() { return {Action::stall, {}}; }
  static ControlReply never() { return {Action::never_complete, {}}; }
  static ControlReply unplug() { return {Action::disconnect, {}}; }
};

// Answers non-standard control transfers (standard GET_DESCRIPTOR(string) is answered from
// DeviceSpec::strings). Runs on umockdev's worker thread.
using ControlHandler = std::function<ControlReply(const ControlRecord&)>;

struct DeviceSpec {
  std::string sysname = "1-4";  // sysfs name under the root hub usb<bus>; gives bus path usb:1-4
  int bus = 1;
  int devnum = 5;
  std::vector<std::uint8_t> descriptors;  // device descriptor followed by the config descriptor
  std::map<std::uint8_t, std::string> strings;  // string descriptor index -> ASCII text
};

class EmulatedDevice {
public:
  explicit EmulatedDevice(DeviceSpec spec);
  ~EmulatedDevice();
  EmulatedDevice(const EmulatedDevice&) = delete;
  EmulatedDevice& operator=(const EmulatedDevice&) = delete;

  const DeviceSpec& spec() const { return spec_; }
  std::string devnode() const;  // /dev/bus/usb/BBB/DDD
  std::string syspath() const;  // /sys/devices/usb<bus>/<sysname>

  void set_control_handler(ControlHandler handler);
  // Queues one bulk IN packet run for the next bulk IN URB (split if longer than the URB).
  void push_bulk_in(std::vector<std::uint8_t> bytes);
  // The kernel's view of an unplug: pending URBs complete with -ESHUTDOWN, then every ioctl
  // fails with ENODEV.
  void disconnect();
  // A kernel that never gives URBs back: DISCARDURB fails with EINVAL and nothing completes.
  void set_ignore_discard(bool ignore);

  std::vector<ControlRecord> controls() const;
  std::vector<std::vector<std::uint8_t>> bulk_out() const;   // OUT URB payloads, in order
  std::size_t bulk_in_queued() const;       // bytes pushed but not yet delivered
  std::size_t max_bulk_in_pending() const;  // most bulk IN URBs in flight at once
  std::vector<int> bulk_in_lengths() const; // buffer_length of each bulk IN URB submitted
  std::vector<std::uint8_t> bulk_in_endpoints() const;  // endpoint of each bulk IN URB
  std::vector<int> claimed() const;         // interfaces claimed (CLAIMINTERFACE), in order

  UMockdevIoctlBase* handler() const { return handler_; }

private:
  struct Urb {
    UMockdevIoctlData* urb = nullptr;  // owned reference
    UMockdevIoctlData* buffer = nullptr;  // owned reference
  };
  static int handle_ioctl_cb(UMockdevIoctlBase*, UMockdevIoctlClient* client, void* self);
  bool handle_ioctl(UMockdevIoctlClient* client);
  bool submit(UMockdevIoctlClient* client, UMockdevIoctlData* arg);
  bool reap(UMockdevIoctlClient* client, UMockdevIoctlData* arg);
  bool discard(UMockdevIoctlClient* client, UMockdevIoctlData* arg);
  ControlReply answer_control(const ControlRecord& rec);
  static void release(Urb& u);

  DeviceSpec spec_;
  UMockdevIoctlBase* handler_ = nullptr;
  mutable std::mutex mu_;
  ControlHandler control_;
  bool disconnected_ = false;
  bool ignore_discard_ = false;
  std::deque<Urb> reapable_;
  std::deque<Urb> in_pending_;
  std::deque<Urb> control_pending_;
  std::deque<Urb> discarded_;
  std::deque<std::vector<std::uint8_t>> in_data_;
  std::vector<ControlRecord> controls_;
  std::vector<std::vector<std::uint8_t>> bulk_out_;
  std::size_t max_in_pending_ = 0;
  std::vector<int> in_lengths_;
  std::vector<std::uint8_t> in_endpoints_;
  std::vector<int> claimed_;
};

// One umockdev testbed with a root hub on bus 1. Devices are added and removed with the uevents
// libusb's hot-plug monitor listens for.
class UsbTestbed {
public:
  UsbTestbed();
  ~UsbTestbed();
  UsbTestbed(const UsbTestbed&) = delete;
  UsbTestbed& operator=(const UsbTestbed&) = delete;

  // True when this process runs under libumockdev-preload (else nothing here works).
  static bool preload_active();

  EmulatedDevice& add(DeviceSpec spec);
  // Unplug: the device's URBs die (unless kill_urbs is false: they stay pending until discarded),
  // then the "remove" uevent and the sysfs entry go.
  void remove(EmulatedDevice& device, bool kill_urbs = true);

private:
  UMockdevTestbed* testbed_ = nullptr;
  std::vector<std::unique_ptr<EmulatedDevice>> devices_;
};

// ---- descriptors ----
struct EndpointSpec {
  std::uint8_t address;
  std::uint8_t attributes = 0x02;  // bulk
  std::uint16_t max_packet = 512;
};
struct InterfaceSpec {
  std::uint8_t number;
  std::uint8_t cls, subclass, protocol;
  std::vector<EndpointSpec> endpoints;
  std::uint8_t alt = 0;
};
// Device descriptor (iManufacturer 1, iProduct 2, iSerialNumber `serial_index`) + one config.
std::vector<std::uint8_t> make_descriptors(std::uint16_t vid, std::uint16_t pid, std::uint8_t serial_index,
                                           const std::vector<InterfaceSpec>& interfaces);

} // namespace ave::test::usb
