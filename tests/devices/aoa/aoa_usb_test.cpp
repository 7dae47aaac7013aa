// The AOA handshake and descriptor logic: pure parts on hand-built descriptors, the handshake
// itself through libusb against a phone emulated at the usbdevfs boundary (umockdev).
#include "ave/base/core/error.hpp"
#include "devices/aoa/aoa.hpp"
#include "devices/aoa/aoa_usb.hpp"
#include "usb_emulator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <memory>
#include <string>
#include <vector>

namespace {

using namespace ave::devices;
namespace usb = ave::test::usb;

libusb_interface_descriptor alt(std::uint8_t number, std::uint8_t cls, std::uint8_t sub, std::uint8_t proto,
                                const libusb_endpoint_descriptor* eps, std::uint8_t n, std::uint8_t alt_setting = 0) {
  libusb_interface_descriptor d{};
  d.bLength = 9;
  d.bDescriptorType = LIBUSB_DT_INTERFACE;
  d.bInterfaceNumber = number;
  d.bAlternateSetting = alt_setting;
  d.bNumEndpoints = n;
  d.bInterfaceClass = cls;
  d.bInterfaceSubClass = sub;
  d.bInterfaceProtocol = proto;
  d.endpoint = eps;
  return d;
}

libusb_endpoint_descriptor ep(std::uint8_t address, std::uint8_t type, std::uint16_t packet = 512) {
  libusb_endpoint_descriptor e{};
  e.bLength = 7;
  e.bDescriptorType = LIBUSB_DT_ENDPOINT;
  e.bEndpointAddress = address;
  e.bmAttributes = type;
  e.wMaxPacketSize = packet;
  return e;
}

TEST(AoaDescriptor, FindsAccessoryInterfaceAfterAdb) {
  const std::array<libusb_endpoint_descriptor, 2> adb_eps{ep(0x81, LIBUSB_TRANSFER_TYPE_BULK),
                                                          ep(0x01, LIBUSB_TRANSFER_TYPE_BULK)};
  // Interrupt endpoint first, OUT before IN, and addresses that are not 0x81/0x01.
  const std::array<libusb_endpoint_descriptor, 3> acc_eps{ep(0x85, LIBUSB_TRANSFER_TYPE_INTERRUPT, 8),
                                                          ep(0x04, LIBUSB_TRANSFER_TYPE_BULK, 64),
                                                          ep(0x83, LIBUSB_TRANSFER_TYPE_BULK, 512)};
  const std::array<libusb_interface_descriptor, 1> adb{alt(0, 0xFF, 0x42, 0x01, adb_eps.data(), 2)};
  const std::array<libusb_interface_descriptor, 1> acc{alt(1, 0xFF, 0xFF, 0x00, acc_eps.data(), 3)};
  const std::array<libusb_interface, 2> itfs{libusb_interface{adb.data(), 1}, libusb_interface{acc.data(), 1}};
  libusb_config_descriptor config{};
  config.bNumInterfaces = 2;
  config.interface = itfs.data();
  const auto found = aoa::find_accessory_endpoints(config);
  ASSERT_TRUE(found);
  EXPECT_EQ(found->interface_number, 1);
  EXPECT_EQ(found->in_address, 0x83);
  EXPECT_EQ(found->out_address, 0x04);
  EXPECT_EQ(found->in_max_packet, 512);
  EXPECT_EQ(found->out_max_packet, 64);
}

TEST(AoaDescriptor, RejectsAdbOnlyAndIncompleteInterfaces) {
  const std::array<libusb_endpoint_descriptor, 2> adb_eps{ep(0x81, LIBUSB_TRANSFER_TYPE_BULK),
                                                          ep(0x01, LIBUSB_TRANSFER_TYPE_BULK)};
  const std::array<libusb_endpoint_descriptor, 1> in_only{ep(0x82, LIBUSB_TRANSFER_TYPE_BULK)};
  const std::array<libusb_interface_descriptor, 1> adb{alt(0, 0xFF, 0x42, 0x01, adb_eps.data(), 2)};
  const std::array<libusb_interface_descriptor, 1> half{alt(1, 0xFF, 0xFF, 0x00, in_only.data(), 1)};
  const std::array<libusb_interface, 2> itfs{libusb_interface{adb.data(), 1}, libusb_interface{half.data(), 1}};
  libusb_config_descriptor config{};
  config.bNumInterfaces = 2;
  config.interface = itfs.data();
  EXPECT_FALSE(aoa::find_accessory_endpoints(config));
}

TEST(AoaDescriptor, FallsBackToOtherVendorInterface) {
  const std::array<libusb_endpoint_descriptor, 2> eps{ep(0x02, LIBUSB_TRANSFER_TYPE_BULK),
                                                      ep(0x86, LIBUSB_TRANSFER_TYPE_BULK)};
  const std::array<libusb_endpoint_descriptor, 2> mtp_eps{ep(0x81, LIBUSB_TRANSFER_TYPE_BULK),
                                                          ep(0x01, LIBUSB_TRANSFER_TYPE_BULK)};
  const std::array<libusb_interface_descriptor, 1> mtp{alt(0, 0x06, 0x01, 0x01, mtp_eps.data(), 2)};
  const std::array<libusb_interface_descriptor, 1> vendor{alt(2, 0xFF, 0x00, 0x00, eps.data(), 2)};
  const std::array<libusb_interface, 2> itfs{libusb_interface{mtp.data(), 1}, libusb_interface{vendor.data(), 1}};
  libusb_config_descriptor config{};
  config.bNumInterfaces = 2;
  config.interface = itfs.data();
  const auto found = aoa::find_accessory_endpoints(config);
  ASSERT_TRUE(found);
  EXPECT_EQ(found->interface_number, 2);
  EXPECT_EQ(found->in_address, 0x86);
  EXPECT_EQ(found->out_address, 0x02);
}

TEST(AoaIds, AccessoryAndModePids) {
  EXPECT_TRUE(aoa::is_aoa_accessory(0x18D1, 0x2D00));
  EXPECT_TRUE(aoa::is_aoa_accessory(0x18D1, 0x2D01));
  EXPECT_TRUE(aoa::is_aoa_accessory(0x18D1, 0x2D04));
  EXPECT_TRUE(aoa::is_aoa_accessory(0x18D1, 0x2D05));
  EXPECT_FALSE(aoa::is_aoa_accessory(0x18D1, 0x2D02));
  EXPECT_FALSE(aoa::is_aoa_accessory(0x18D1, 0x4EE7));
  EXPECT_FALSE(aoa::is_aoa_accessory(0x04E8, 0x2D00));
  EXPECT_TRUE(aoa::is_aoa_mode(0x18D1, 0x2D03));
  EXPECT_FALSE(aoa::is_aoa_mode(0x18D1, 0x2D06));
  const auto vids = aoa::default_android_vendor_ids();
  EXPECT_NE(std::find(vids.begin(), vids.end(), 0x04E8), vids.end());
  EXPECT_NE(std::find(vids.begin(), vids.end(), 0x18D1), vids.end());
}

TEST(AoaIds, ErrorKindMapping) {
  EXPECT_EQ(aoa::aoa_error_kind(LIBUSB_ERROR_PIPE), aoa::AoaErrorKind::stalled);
  EXPECT_EQ(aoa::aoa_error_kind(LIBUSB_ERROR_TIMEOUT), aoa::AoaErrorKind::timed_out);
  EXPECT_EQ(aoa::aoa_error_kind(LIBUSB_ERROR_NO_DEVICE), aoa::AoaErrorKind::disconnected);
  EXPECT_EQ(aoa::aoa_error_kind(LIBUSB_ERROR_ACCESS), aoa::AoaErrorKind::access_denied);
  EXPECT_EQ(aoa::aoa_error_kind(LIBUSB_ERROR_OVERFLOW), aoa::AoaErrorKind::io_error);
}

TEST(AoaOptions, IdentificationLimits) {
  aoa::AoaIdentification id;
  EXPECT_FALSE(aoa::check_identification(id));
  id.model = std::string(255, 'm');
  EXPECT_FALSE(aoa::check_identification(id));
  id.model = std::string(256, 'm');
  ASSERT_TRUE(aoa::check_identification(id));
  EXPECT_NE(aoa::check_identification(id)->find("model"), std::string::npos);
  id.model = "ok";
  id.serial = std::string("a\0b", 3);
  ASSERT_TRUE(aoa::check_identification(id));
  EXPECT_NE(aoa::check_identification(id)->find("serial"), std::string::npos);
}

TEST(AoaOptions, ManagerRejectsBadOptions) {
  const auto expect_bad = [](aoa::AoaManagerOptions o, const std::string& field) {
    try {
      aoa::AoaManager m(std::move(o), {});
      ADD_FAILURE() << "accepted bad " << field;
    } catch (const ave::base::core::InputError& e) {
      EXPECT_EQ(e.input(), "aoa options");
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  aoa::AoaManagerOptions o;
  o.transfer_size = 16;
  expect_bad(o, "transfer_size");
  o = {};
  o.transfer_size = 2 * 1024 * 1024;
  expect_bad(o, "transfer_size");
  o = {};
  o.transfers_per_device = 0;
  expect_bad(o, "transfers_per_device");
  o = {};
  o.transfers_per_device = 33;
  expect_bad(o, "transfers_per_device");
  o = {};
  o.max_handshake_attempts = 0;
  expect_bad(o, "max_handshake_attempts");
  o = {};
  o.control_timeout = std::chrono::milliseconds(0);
  expect_bad(o, "control_timeout");
  o = {};
  o.identification.manufacturer = std::string(300, 'x');
  expect_bad(o, "manufacturer");
  o = {};
  o.max_devices = 0;
  expect_bad(o, "max_devices");
  EXPECT_NO_THROW(aoa::AoaManager(aoa::AoaManagerOptions{}, aoa::AoaCallbacks{}));
}

// ---- through libusb and umockdev ----

std::vector<std::uint8_t> phone_descriptors(std::uint16_t vid, std::uint16_t pid) {
  return usb::make_descriptors(vid, pid, 3, {{0, 0x06, 0x01, 0x01, {{0x81}, {0x02}, {0x83, 0x03, 28}}}});
}

std::vector<std::uint8_t> bytes_of(const std::string& s, bool nul) {
  std::vector<std::uint8_t> v(s.begin(), s.end());
  if (nul) v.push_back(0);
  return v;
}

class AoaHandshakeUsb : public ::testing::Test {
protected:
  void SetUp() override {
    if (!usb::UsbTestbed::preload_active()) GTEST_SKIP() << "libumockdev-preload.so not loaded (umockdev absent)";
    bed = std::make_unique<usb::UsbTestbed>();
    ASSERT_EQ(libusb_init(&ctx), 0);
  }
  void TearDown() override {
    if (handle != nullptr) libusb_close(handle);
    if (ctx != nullptr) libusb_exit(ctx);
    bed.reset();
  }
  usb::EmulatedDevice& add_phone(usb::ControlHandler h) {
    usb::DeviceSpec spec;
    spec.descriptors = phone_descriptors(0x04E8, 0x6860);
    spec.strings = {{1, "samsung"}, {2, "SM-G991B"}, {3, "R58N12345"}};
    auto& dev = bed->add(spec);
    dev.set_control_handler(std::move(h));
    handle = libusb_open_device_with_vid_pid(ctx, 0x04E8, 0x6860);
    return dev;
  }
  std::unique_ptr<usb::UsbTestbed> bed;
  libusb_context* ctx = nullptr;
  libusb_device_handle* handle = nullptr;
};

// A Samsung phone in normal mode answers protocol 2, takes the six strings and START.
TEST_F(AoaHandshakeUsb, SendsProtocolStringsAndStartByteExactly) {
  auto& dev = add_phone([](const usb::ControlRecord& r) {
    if (r.setup.request == 51) return usb::ControlReply::ok({2, 0});
    return usb::ControlReply::ok();
  });
  ASSERT_NE(handle, nullptr);
  aoa::AoaIdentification id;
  id.manufacturer = "AVE";
  id.model = "AVE Sensor Link";
  id.description = "desc";
  id.version = "1.2";
  id.uri = "";
  id.serial = "HOST-7";
  const auto result = aoa::aoa_handshake(handle, id, std::chrono::milliseconds(500));
  ASSERT_TRUE(result.ok) << result.message;
  EXPECT_EQ(result.protocol, 2);

  const auto controls = dev.controls();
  ASSERT_EQ(controls.size(), 8u);
  EXPECT_EQ(controls[0].setup_bytes, (std::vector<std::uint8_t>{0xC0, 51, 0, 0, 0, 0, 2, 0}));
  const std::array<std::string, 6> strings{id.manufacturer, id.model, id.description, id.version, id.uri, id.serial};
  for (std::size_t i = 0; i < 6; ++i) {
    const auto& c = controls[1 + i];
    const auto len = static_cast<std::uint8_t>(strings[i].size() + 1);
    EXPECT_EQ(c.setup_bytes, (std::vector<std::uint8_t>{0x40, 52, 0, 0, static_cast<std::uint8_t>(i), 0, len, 0}))
        << "string " << i;
    EXPECT_EQ(c.data, bytes_of(strings[i], true)) << "string " << i;
  }
  EXPECT_EQ(controls[7].setup_bytes, (std::vector<std::uint8_t>{0x40, 53, 0, 0, 0, 0, 0, 0}));
}

TEST_F(AoaHandshakeUsb, ProtocolZeroIsNotSupportedAndSendsNothingElse) {
  auto& dev = add_phone([](const usb::ControlRecord&) { return usb::ControlReply::ok({0, 0}); });
  ASSERT_NE(handle, nullptr);
  const auto result = aoa::aoa_handshake(handle, aoa::AoaIdentification{}, std::chrono::milliseconds(500));
  EXPECT_FALSE(result.ok);
  EXPECT_EQ(result.kind, aoa::AoaErrorKind::not_supported);
  EXPECT_EQ(dev.controls().size(), 1u);
}

TEST_F(AoaHandshakeUsb, StallOnGetProtocolIsNotSupported) {
  add_phone([](const usb::ControlRecord&) { return usb::ControlReply::stall(); });
  ASSERT_NE(handle, nullptr);
  EXPECT_EQ(aoa::aoa_get_protocol(handle, std::chrono::milliseconds(500)), LIBUSB_ERROR_PIPE);
  const auto result = aoa::aoa_handshake(handle, aoa::AoaIdentification{}, std::chrono::milliseconds(500));
  EXPECT_EQ(result.kind, aoa::AoaErrorKind::not_supported);
  EXPECT_NE(result.message.find("GET_PROTOCOL"), std::string::npos);
}

TEST_F(AoaHandshakeUsb, StallOnAStringIsStalled) {
  auto& dev = add_phone([](const usb::ControlRecord& r) {
    if (r.setup.request == 51) return usb::ControlReply::ok({1, 0});
    if (r.setup.request == 52 && r.setup.index == 2) return usb::ControlReply::stall();
    return usb::ControlReply::ok();
  });
  ASSERT_NE(handle, nullptr);
  const auto result = aoa::aoa_handshake(handle, aoa::AoaIdentification{}, std::chrono::milliseconds(500));
  EXPECT_EQ(result.kind, aoa::AoaErrorKind::stalled);
  EXPECT_NE(result.message.find("index 2"), std::string::npos) << result.message;
  EXPECT_EQ(dev.controls().size(), 4u);  // protocol + strings 0, 1, 2; no START
}

TEST_F(AoaHandshakeUsb, UnansweredStartTimesOut) {
  add_phone([](const usb::ControlRecord& r) {
    if (r.setup.request == 51) return usb::ControlReply::ok({2, 0});
    if (r.setup.request == 53) return usb::ControlReply::never();
    return usb::ControlReply::ok();
  });
  ASSERT_NE(handle, nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  const auto result = aoa::aoa_handshake(handle, aoa::AoaIdentification{}, std::chrono::milliseconds(150));
  const auto waited = std::chrono::steady_clock::now() - t0;
  EXPECT_EQ(result.kind, aoa::AoaErrorKind::timed_out);
  EXPECT_NE(result.message.find("START"), std::string::npos) << result.message;
  EXPECT_GE(waited, std::chrono::milliseconds(140));
  EXPECT_LT(waited, std::chrono::seconds(3));
}

TEST_F(AoaHandshakeUsb, DisconnectMidHandshake) {
  add_phone([](const usb::ControlRecord& r) {
    if (r.setup.request == 51) return usb::ControlReply::ok({2, 0});
    if (r.setup.request == 52 && r.setup.index == 3) return usb::ControlReply::unplug();
    return usb::ControlReply::ok();
  });
  ASSERT_NE(handle, nullptr);
  const auto result = aoa::aoa_handshake(handle, aoa::AoaIdentification{}, std::chrono::milliseconds(500));
  EXPECT_EQ(result.kind, aoa::AoaErrorKind::disconnected) << result.message;
}

TEST_F(AoaHandshakeUsb, BusPathFromPortChain) {
  add_phone([](const usb::ControlRecord&) { return usb::ControlReply::ok(); });
  ASSERT_NE(handle, nullptr);
  EXPECT_EQ(aoa::usb_bus_path(libusb_get_device(handle)), "usb:1-4");
}

} // namespace
