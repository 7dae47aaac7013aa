#include "usb_emulator.hpp"

#include <umockdev.h>

#include <linux/ioctl.h>
#include <linux/usbdevice_fs.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include <fmt/format.h>

namespace ave::test::usb {

namespace {

// usbdevfs request codes, taken once here: the _IOR/_IOWR macros expand to C casts.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wold-style-cast"
const unsigned long kGetCapabilities = USBDEVFS_GET_CAPABILITIES;
const unsigned long kSubmitUrb = USBDEVFS_SUBMITURB;
const unsigned long kReapUrb = USBDEVFS_REAPURB;
const unsigned long kReapUrbNdelay = USBDEVFS_REAPURBNDELAY;
const unsigned long kDiscardUrb = USBDEVFS_DISCARDURB;
const unsigned long kClaimInterface = USBDEVFS_CLAIMINTERFACE;
const unsigned long kReleaseInterface = USBDEVFS_RELEASEINTERFACE;
const unsigned long kSetInterface = USBDEVFS_SETINTERFACE;
const unsigned long kClearHalt = USBDEVFS_CLEAR_HALT;
const unsigned long kReset = USBDEVFS_RESET;
const unsigned long kResetEp = USBDEVFS_RESETEP;
#pragma GCC diagnostic pop

constexpr std::uint32_t kCapabilities = USBDEVFS_CAP_BULK_CONTINUATION | USBDEVFS_CAP_NO_PACKET_SIZE_LIM |
                                        USBDEVFS_CAP_REAP_AFTER_DISCONNECT | USBDEVFS_CAP_ZERO_PACKET;

usbdevfs_urb* as_urb(UMockdevIoctlData* d) { return reinterpret_cast<usbdevfs_urb*>(d->data); }

std::string hex(const std::vector<std::uint8_t>& bytes) {
  std::string out;
  for (std::uint8_t b : bytes) out += fmt::format("{:02x}", b);
  return out;
}

std::string umockdev_record(const std::string& sysname, int bus, int devnum, const std::vector<std::uint8_t>& desc) {
  const std::string parent = fmt::format("/devices/usb{}", bus);
  const std::string path = sysname.rfind("usb", 0) == 0 ? parent : parent + "/" + sysname;
  return fmt::format(
      "P: {}\nN: bus/usb/{:03d}/{:03d}\nE: SUBSYSTEM=usb\nE: DEVTYPE=usb_device\nE: DRIVER=usb\n"
      "E: BUSNUM={:03d}\nE: DEVNUM={:03d}\nE: DEVNAME=/dev/bus/usb/{:03d}/{:03d}\n"
      "A: busnum={}\\n\nA: devnum={}\\n\nA: speed=480\\n\nA: bConfigurationValue=1\\n\nH: descriptors={}\n",
      path, bus, devnum, bus, devnum, bus, devnum, bus, devnum, hex(desc));
}

} // namespace

std::vector<std::uint8_t> make_descriptors(std::uint16_t vid, std::uint16_t pid, std::uint8_t serial_index,
                                           const std::vector<InterfaceSpec>& interfaces) {
  const auto lo = [](std::uint16_t v) { return static_cast<std::uint8_t>(v & 0xFF); };
  const auto hi = [](std::uint16_t v) { return static_cast<std::uint8_t>(v >> 8); };
  std::vector<std::uint8_t> d{18, 1, 0x00, 0x02, 0, 0, 0, 64, lo(vid), hi(vid), lo(pid), hi(pid),
                              0x00, 0x01, 1, 2, serial_index, 1};
  std::vector<std::uint8_t> body;
  std::uint8_t count = 0;
  for (const InterfaceSpec& i : interfaces) {
    if (i.alt == 0) ++count;
    body.insert(body.end(), {9, 4, i.number, i.alt, static_cast<std::uint8_t>(i.endpoints.size()), i.cls,
                             i.subclass, i.protocol, 0});
    for (const EndpointSpec& e : i.endpoints)
      body.insert(body.end(), {7, 5, e.address, e.attributes, lo(e.max_packet), hi(e.max_packet), 0});
  }
  const auto total = static_cast<std::uint16_t>(9 + body.size());
  d.insert(d.end(), {9, 2, lo(total), hi(total), count, 1, 0, 0x80, 0xFA});
  d.insert(d.end(), body.begin(), body.end());
  return d;
}

EmulatedDevice::EmulatedDevice(DeviceSpec spec) : spec_(std::move(spec)) {
  handler_ = umockdev_ioctl_base_new();
  g_signal_connect(handler_, "handle-ioctl", G_CALLBACK(&EmulatedDevice::handle_ioctl_cb), this);
}

EmulatedDevice::~EmulatedDevice() {
  for (auto* q : {&reapable_, &in_pending_, &control_pending_, &discarded_})
    for (Urb& u : *q) release(u);
  g_object_unref(handler_);
}

std::string EmulatedDevice::devnode() const { return fmt::format("/dev/bus/usb/{:03d}/{:03d}", spec_.bus, spec_.devnum); }
std::string EmulatedDevice::syspath() const { return fmt::format("/sys/devices/usb{}/{}", spec_.bus, spec_.sysname); }

void EmulatedDevice::set_control_handler(ControlHandler handler) {
  std::lock_guard lock(mu_);
  control_ = std::move(handler);
}

void EmulatedDevice::push_bulk_in(std::vector<std::uint8_t> bytes) {
  std::lock_guard lock(mu_);
  in_data_.push_back(std::move(bytes));
}

void EmulatedDevice::disconnect() {
  std::lock_guard lock(mu_);
  disconnected_ = true;
}

void EmulatedDevice::set_ignore_discard(bool ignore) {
  std::lock_guard lock(mu_);
  ignore_discard_ = ignore;
}

std::vector<ControlRecord> EmulatedDevice::controls() const {
  std::lock_guard lock(mu_);
  return controls_;
}
std::vector<std::vector<std::uint8_t>> EmulatedDevice::bulk_out() const {
  std::lock_guard lock(mu_);
  return bulk_out_;
}
std::size_t EmulatedDevice::bulk_in_queued() const {
  std::lock_guard lock(mu_);
  std::size_t n = 0;
  for (const auto& c : in_data_) n += c.size();
  return n;
}
std::size_t EmulatedDevice::max_bulk_in_pending() const {
  std::lock_guard lock(mu_);
  return max_in_pending_;
}
std::vector<int> EmulatedDevice::bulk_in_lengths() const {
  std::lock_guard lock(mu_);
  return in_lengths_;
}
std::vector<std::uint8_t> EmulatedDevice::bulk_in_endpoints() const {
  std::lock_guard lock(mu_);
  return in_endpoints_;
}
std::vector<int> EmulatedDevice::claimed() const {
  std::lock_guard lock(mu_);
  return claimed_;
}

void EmulatedDevice::release(Urb& u) {
  if (u.buffer != nullptr) g_object_unref(u.buffer);
  if (u.urb != nullptr) g_object_unref(u.urb);
  u = Urb{};
}

int EmulatedDevice::handle_ioctl_cb(UMockdevIoctlBase*, UMockdevIoctlClient* client, void* self) {
  return static_cast<EmulatedDevice*>(self)->handle_ioctl(client) ? TRUE : FALSE;
}

bool EmulatedDevice::handle_ioctl(UMockdevIoctlClient* client) {
  const unsigned long request = umockdev_ioctl_client_get_request(client);
  UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(client);
  std::lock_guard lock(mu_);
  if (request == kReapUrb || request == kReapUrbNdelay) return reap(client, arg);
  if (disconnected_) {
    umockdev_ioctl_client_complete(client, -1, ENODEV);
    return true;
  }
  if (request == kGetCapabilities) {
    UMockdevIoctlData* d = umockdev_ioctl_data_resolve(arg, 0, sizeof(std::uint32_t), nullptr);
    std::memcpy(d->data, &kCapabilities, sizeof kCapabilities);
    g_object_unref(d);
    umockdev_ioctl_client_complete(client, 0, 0);
    return true;
  }
  if (request == kClaimInterface) {
    UMockdevIoctlData* d = umockdev_ioctl_data_resolve(arg, 0, sizeof(unsigned int), nullptr);
    unsigned int itf = 0;
    std::memcpy(&itf, d->data, sizeof itf);
    g_object_unref(d);
    claimed_.push_back(static_cast<int>(itf));
    umockdev_ioctl_client_complete(client, 0, 0);
    return true;
  }
  if (request == kReleaseInterface || request == kSetInterface || request == kClearHalt || request == kReset ||
      request == kResetEp) {
    umockdev_ioctl_client_complete(client, 0, 0);
    return true;
  }
  if (request == kSubmitUrb) return submit(client, arg);
  if (request == kDiscardUrb) return discard(client, arg);
  umockdev_ioctl_client_complete(client, -1, ENOTTY);
  return true;
}

ControlReply EmulatedDevice::answer_control(const ControlRecord& rec) {
  const ControlSetup& s = rec.setup;
  if (s.request_type == 0x80 && s.request == 6 && (s.value >> 8) == 3) {  // GET_DESCRIPTOR(string)
    const auto index = static_cast<std::uint8_t>(s.value & 0xFF);
    if (index == 0) return ControlReply::ok({4, 3, 0x09, 0x04});
    auto it = spec_.strings.find(index);
    if (it == spec_.strings.end()) return ControlReply::stall();
    std::vector<std::uint8_t> d{static_cast<std::uint8_t>(2 + 2 * it->second.size()), 3};
    for (char c : it->second) d.insert(d.end(), {static_cast<std::uint8_t>(c), 0});
    return ControlReply::ok(std::move(d));
  }
  if (control_) return control_(rec);
  return ControlReply::stall();
}

bool EmulatedDevice::submit(UMockdevIoctlClient* client, UMockdevIoctlData* arg) {
  Urb u;
  u.urb = umockdev_ioctl_data_resolve(arg, 0, sizeof(usbdevfs_urb), nullptr);
  usbdevfs_urb* urb = as_urb(u.urb);
  u.buffer = umockdev_ioctl_data_resolve(u.urb, offsetof(usbdevfs_urb, buffer),
                                         static_cast<std::size_t>(urb->buffer_length), nullptr);
  std::uint8_t* buf = u.buffer != nullptr ? u.buffer->data : nullptr;
  const int length = urb->buffer_length;

  if (urb->type == USBDEVFS_URB_TYPE_CONTROL) {
    if (length < 8 || buf == nullptr) {
      release(u);
      umockdev_ioctl_client_complete(client, -1, EINVAL);
      return true;
    }
    ControlRecord rec;
    rec.setup_bytes.assign(buf, buf + 8);
    rec.setup.request_type = buf[0];
    rec.setup.request = buf[1];
    rec.setup.value = static_cast<std::uint16_t>(buf[2] | (buf[3] << 8));
    rec.setup.index = static_cast<std::uint16_t>(buf[4] | (buf[5] << 8));
    rec.setup.length = static_cast<std::uint16_t>(buf[6] | (buf[7] << 8));
    const bool in = (rec.setup.request_type & 0x80) != 0;
    if (!in) rec.data.assign(buf + 8, buf + 8 + std::min<int>(rec.setup.length, length - 8));
    controls_.push_back(rec);
    const ControlReply reply = answer_control(rec);
    switch (reply.action) {
      case ControlReply::Action::never_complete:
        control_pending_.push_back(u);
        break;
      case ControlReply::Action::disconnect:
        disconnected_ = true;
        release(u);
        umockdev_ioctl_client_complete(client, -1, ENODEV);
        return true;
      case ControlReply::Action::stall:
        urb->status = -EPIPE;
        urb->actual_length = 0;
        reapable_.push_back(u);
        break;
      case ControlReply::Action::complete: {
        urb->status = 0;
        if (in) {
          const auto n = std::min<std::size_t>({reply.data.size(), rec.setup.length, static_cast<std::size_t>(length - 8)});
          std::copy_n(reply.data.begin(), n, buf + 8);
          urb->actual_length = static_cast<int>(n);
        } else {
          urb->actual_length = static_cast<int>(rec.data.size());
        }
        reapable_.push_back(u);
        break;
      }
    }
    umockdev_ioctl_client_complete(client, 0, 0);
    return true;
  }
  if (urb->type == USBDEVFS_URB_TYPE_BULK) {
    if ((urb->endpoint & 0x80) != 0) {
      in_lengths_.push_back(length);
      in_endpoints_.push_back(urb->endpoint);
      in_pending_.push_back(u);
      max_in_pending_ = std::max(max_in_pending_, in_pending_.size());
    } else {
      bulk_out_.emplace_back(buf, buf + length);
      urb->status = 0;
      urb->actual_length = length;
      reapable_.push_back(u);
    }
    umockdev_ioctl_client_complete(client, 0, 0);
    return true;
  }
  release(u);
  umockdev_ioctl_client_complete(client, -1, EINVAL);
  return true;
}

bool EmulatedDevice::reap(UMockdevIoctlClient* client, UMockdevIoctlData* arg) {
  std::optional<Urb> done;
  const auto take = [&](std::deque<Urb>& q) {
    done = q.front();
    q.pop_front();
  };
  if (!discarded_.empty()) {
    take(discarded_);
    as_urb(done->urb)->status = -ENOENT;
    as_urb(done->urb)->actual_length = 0;
  } else if (!reapable_.empty()) {
    take(reapable_);
  } else if (!in_pending_.empty() && !in_data_.empty() && !disconnected_) {
    take(in_pending_);
    usbdevfs_urb* urb = as_urb(done->urb);
    std::vector<std::uint8_t>& chunk = in_data_.front();
    const std::size_t n = std::min<std::size_t>(chunk.size(), static_cast<std::size_t>(urb->buffer_length));
    std::copy_n(chunk.begin(), n, done->buffer->data);
    chunk.erase(chunk.begin(), chunk.begin() + static_cast<std::ptrdiff_t>(n));
    if (chunk.empty()) in_data_.pop_front();
    urb->status = 0;
    urb->actual_length = static_cast<int>(n);
  } else if (disconnected_ && (!in_pending_.empty() || !control_pending_.empty())) {
    take(!in_pending_.empty() ? in_pending_ : control_pending_);
    as_urb(done->urb)->status = -ESHUTDOWN;
    as_urb(done->urb)->actual_length = 0;
  }
  if (!done) {
    umockdev_ioctl_client_complete(client, -1, disconnected_ ? ENODEV : EAGAIN);
    return true;
  }
  UMockdevIoctlData* ptr = umockdev_ioctl_data_resolve(arg, 0, sizeof(void*), nullptr);
  umockdev_ioctl_data_set_ptr(ptr, 0, done->urb);
  g_object_unref(ptr);
  release(*done);
  umockdev_ioctl_client_complete(client, 0, 0);
  return true;
}

bool EmulatedDevice::discard(UMockdevIoctlClient* client, UMockdevIoctlData* arg) {
  // The argument is the URB's client address itself.
  unsigned long addr = 0;
  std::memcpy(&addr, arg->data, sizeof addr);
  if (ignore_discard_) {
    umockdev_ioctl_client_complete(client, -1, EINVAL);
    return true;
  }
  for (auto* q : {&in_pending_, &control_pending_}) {
    for (auto it = q->begin(); it != q->end(); ++it) {
      if (it->urb->client_addr == addr) {
        discarded_.push_back(*it);
        q->erase(it);
        umockdev_ioctl_client_complete(client, 0, 0);
        return true;
      }
    }
  }
  umockdev_ioctl_client_complete(client, -1, EINVAL);
  return true;
}

bool UsbTestbed::preload_active() {
  const char* preload = std::getenv("LD_PRELOAD");
  return preload != nullptr && std::strstr(preload, "libumockdev-preload") != nullptr;
}

UsbTestbed::UsbTestbed() {
  if (!preload_active()) throw std::runtime_error("UsbTestbed needs libumockdev-preload in LD_PRELOAD");
  testbed_ = umockdev_testbed_new();
  // The root hub: libusb links devices to their parent to compute port numbers.
  const std::vector<std::uint8_t> hub{18, 1, 0x00, 0x02, 9, 0, 1, 64, 0x6b, 0x1d, 0x02, 0x00, 0x00, 0x01, 3, 2, 1, 1,
                                      9, 2, 25, 0, 1, 1, 0, 0xE0, 0, 9, 4, 0, 0, 1, 9, 0, 0, 0,
                                      7, 5, 0x81, 3, 4, 0, 12};
  GError* error = nullptr;
  if (!umockdev_testbed_add_from_string(testbed_, umockdev_record("usb1", 1, 1, hub).c_str(), &error)) {
    std::string what = error != nullptr ? error->message : "unknown";
    g_clear_error(&error);
    throw std::runtime_error("adding the root hub failed: " + what);
  }
  umockdev_testbed_uevent(testbed_, "/sys/devices/usb1", "add");
}

UsbTestbed::~UsbTestbed() {
  g_object_unref(testbed_);  // stops umockdev's worker before the handlers' devices go
  devices_.clear();
}

EmulatedDevice& UsbTestbed::add(DeviceSpec spec) {
  auto dev = std::make_unique<EmulatedDevice>(std::move(spec));
  GError* error = nullptr;
  // The handler must be in place before the node appears, so libusb can open it at once.
  if (!umockdev_testbed_attach_ioctl(testbed_, dev->devnode().c_str(), dev->handler(), &error)) {
    std::string what = error != nullptr ? error->message : "unknown";
    g_clear_error(&error);
    throw std::runtime_error("attach_ioctl " + dev->devnode() + ": " + what);
  }
  const DeviceSpec& s = dev->spec();
  if (!umockdev_testbed_add_from_string(testbed_, umockdev_record(s.sysname, s.bus, s.devnum, s.descriptors).c_str(),
                                        &error)) {
    std::string what = error != nullptr ? error->message : "unknown";
    g_clear_error(&error);
    throw std::runtime_error("adding " + dev->syspath() + " failed: " + what);
  }
  umockdev_testbed_uevent(testbed_, dev->syspath().c_str(), "add");
  devices_.push_back(std::move(dev));
  return *devices_.back();
}

void UsbTestbed::remove(EmulatedDevice& device, bool kill_urbs) {
  if (kill_urbs) device.disconnect();
  umockdev_testbed_uevent(testbed_, device.syspath().c_str(), "remove");
  umockdev_testbed_remove_device(testbed_, device.syspath().c_str());
}

} // namespace ave::test::usb
