// AoaManager end to end through libusb against phones emulated with umockdev: hot-plug
// arrivals, the handshake, re-enumeration into accessory mode, the bulk IN stream through the
// callback, writes to bulk OUT, unplug and replug, handshake errors and bounded retries.
#include "devices/aoa/aoa.hpp"
#include "usb_emulator.hpp"

#include <gtest/gtest.h>

#include <time.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace {

using namespace ave::devices;
using namespace std::chrono_literals;
namespace usb = ave::test::usb;

std::int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

struct Event {
  enum class Kind { attach, data, detach, error };
  Kind kind = Kind::attach;
  aoa::AoaDeviceIdentity id;
  std::vector<std::uint8_t> bytes;
  std::int64_t host_ns = 0;
  aoa::AoaDetachReason reason = aoa::AoaDetachReason::stopped;
  aoa::AoaError error;
  static Event make(Kind k, const aoa::AoaDeviceIdentity& who) {
    Event e;
    e.kind = k;
    e.id = who;
    return e;
  }
};

class Recorder {
public:
  aoa::AoaCallbacks callbacks() {
    aoa::AoaCallbacks cb;
    cb.on_attach = [this](const aoa::AoaDeviceIdentity& id) { push(Event::make(Event::Kind::attach, id)); };
    cb.on_data = [this](const aoa::AoaDeviceIdentity& id, std::span<const std::uint8_t> b, std::int64_t t) {
      Event e = Event::make(Event::Kind::data, id);
      e.bytes.assign(b.begin(), b.end());
      e.host_ns = t;
      push(std::move(e));
    };
    cb.on_detach = [this](const aoa::AoaDeviceIdentity& id, aoa::AoaDetachReason r) {
      Event e = Event::make(Event::Kind::detach, id);
      e.reason = r;
      push(std::move(e));
    };
    cb.on_error = [this](const aoa::AoaError& err) {
      Event e = Event::make(Event::Kind::error, {});
      e.error = err;
      push(std::move(e));
    };
    return cb;
  }
  bool wait(const std::function<bool(const std::vector<Event>&)>& pred, std::chrono::milliseconds timeout = 5s) {
    std::unique_lock lock(mu_);
    return cv_.wait_for(lock, timeout, [&] { return pred(events_); });
  }
  std::vector<Event> events() const {
    std::lock_guard lock(mu_);
    return events_;
  }
  static std::size_t count(const std::vector<Event>& ev, Event::Kind k) {
    return static_cast<std::size_t>(std::count_if(ev.begin(), ev.end(), [&](const Event& e) { return e.kind == k; }));
  }
  static std::size_t data_bytes(const std::vector<Event>& ev) {
    std::size_t n = 0;
    for (const Event& e : ev)
      if (e.kind == Event::Kind::data) n += e.bytes.size();
    return n;
  }
  std::vector<aoa::AoaError> errors() const {
    std::vector<aoa::AoaError> out;
    for (const Event& e : events())
      if (e.kind == Event::Kind::error) out.push_back(e.error);
    return out;
  }

private:
  void push(Event e) {
    {
      std::lock_guard lock(mu_);
      events_.push_back(std::move(e));
    }
    cv_.notify_all();
  }
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<Event> events_;
};

bool eventually(const std::function<bool()>& pred, std::chrono::milliseconds timeout = 5s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return pred();
}

usb::DeviceSpec phone(std::uint16_t vid, std::uint16_t pid, int devnum, const std::string& serial = "ABC123") {
  usb::DeviceSpec s;
  s.devnum = devnum;
  s.descriptors = usb::make_descriptors(vid, pid, serial.empty() ? 0 : 3, {{0, 0x06, 0x01, 0x01, {{0x81}, {0x02}, {0x83, 0x03, 28}}}});
  s.strings = {{1, "Google"}, {2, "Pixel 7"}};
  if (!serial.empty()) s.strings[3] = serial;
  return s;
}

// An accessory + adb phone; adb comes first and the accessory endpoints are 0x83/0x02, so
// nothing works unless the endpoints are read from the descriptor.
usb::DeviceSpec accessory(int devnum, const std::string& serial = "ABC123", bool with_accessory_interface = true) {
  usb::DeviceSpec s;
  s.devnum = devnum;
  std::vector<usb::InterfaceSpec> itfs{{0, 0xFF, 0x42, 0x01, {{0x81}, {0x01}}}};
  if (with_accessory_interface) itfs.push_back({1, 0xFF, 0xFF, 0x00, {{0x83}, {0x02}}});
  s.descriptors = usb::make_descriptors(aoa::kAoaVendorId, aoa::kAoaAccessoryAdbPid, serial.empty() ? 0 : 3, itfs);
  s.strings = {{1, "Google"}, {2, "Pixel 7"}};
  if (!serial.empty()) s.strings[3] = serial;
  return s;
}

usb::ControlHandler aoa_phone(int protocol = 2) {
  return [protocol](const usb::ControlRecord& r) {
    if (r.setup.request == aoa::kAoaGetProtocol)
      return usb::ControlReply::ok({static_cast<std::uint8_t>(protocol), 0});
    return usb::ControlReply::ok();
  };
}

bool saw_start(const usb::EmulatedDevice& d) {
  for (const auto& c : d.controls()) {
    if (c.setup.request == aoa::kAoaStart) return true;
  }
  return false;
}

std::vector<std::uint8_t> pattern(std::size_t n, std::uint32_t seed) {
  std::vector<std::uint8_t> v(n);
  for (std::size_t i = 0; i < n; ++i) {
    seed = seed * 1664525u + 1013904223u;
    v[i] = static_cast<std::uint8_t>(seed >> 24);
  }
  return v;
}

class AoaManagerUsb : public ::testing::Test {
protected:
  void SetUp() override {
    if (!usb::UsbTestbed::preload_active()) GTEST_SKIP() << "libumockdev-preload.so not loaded (umockdev absent)";
    bed = std::make_unique<usb::UsbTestbed>();
    options.transfer_size = 4096;
    options.transfers_per_device = 3;
    options.retry_delay = 50ms;
    options.control_timeout = 300ms;
  }
  void TearDown() override {
    manager.reset();  // before the testbed: libusb must be done with the emulated nodes
    bed.reset();
  }
  aoa::AoaManager& start() {
    manager = std::make_unique<aoa::AoaManager>(options, rec.callbacks());
    manager->start();
    return *manager;
  }
  std::unique_ptr<usb::UsbTestbed> bed;
  aoa::AoaManagerOptions options;
  Recorder rec;
  std::unique_ptr<aoa::AoaManager> manager;
};

TEST_F(AoaManagerUsb, HandshakeReenumerationStreamWriteUnplugReplug) {
  auto& normal = bed->add(phone(0x18D1, 0x4EE7, 5));
  normal.set_control_handler(aoa_phone(2));
  aoa::AoaManager& m = start();
  EXPECT_TRUE(m.uses_hotplug());

  // (a) the handshake, byte-exact with AVE's default identification.
  ASSERT_TRUE(eventually([&] { return saw_start(normal); }));
  const auto controls = normal.controls();
  ASSERT_EQ(controls.size(), 8u);
  EXPECT_EQ(controls[0].setup_bytes, (std::vector<std::uint8_t>{0xC0, 51, 0, 0, 0, 0, 2, 0}));
  const aoa::AoaIdentification id;
  const std::array<std::string, 6> strings{id.manufacturer, id.model, id.description, id.version, id.uri, id.serial};
  for (std::size_t i = 0; i < 6; ++i) {
    std::vector<std::uint8_t> expected(strings[i].begin(), strings[i].end());
    expected.push_back(0);
    EXPECT_EQ(controls[1 + i].setup.request_type, 0x40);
    EXPECT_EQ(controls[1 + i].setup.request, 52);
    EXPECT_EQ(controls[1 + i].setup.index, i);
    EXPECT_EQ(controls[1 + i].setup.length, expected.size());
    EXPECT_EQ(controls[1 + i].data, expected) << "string " << i;
  }
  EXPECT_EQ(controls[7].setup_bytes, (std::vector<std::uint8_t>{0x40, 53, 0, 0, 0, 0, 0, 0}));

  // (b) re-enumeration: the normal-mode device leaves, the accessory arrives on the same port.
  bed->remove(normal);
  auto& acc = bed->add(accessory(6));
  ASSERT_TRUE(rec.wait([](const auto& ev) { return Recorder::count(ev, Event::Kind::attach) == 1; }));
  aoa::AoaDeviceIdentity ident;
  for (const Event& e : rec.events())
    if (e.kind == Event::Kind::attach) ident = e.id;
  EXPECT_EQ(ident.id, "ABC123");
  EXPECT_EQ(ident.serial, "ABC123");
  EXPECT_EQ(ident.bus_path, "usb:1-4");
  EXPECT_EQ(ident.vendor_id, 0x18D1);
  EXPECT_EQ(ident.product_id, 0x2D01);
  EXPECT_EQ(acc.claimed(), std::vector<int>{1});
  ASSERT_EQ(m.attached().size(), 1u);

  // (c) bulk IN data delivered in order, each read stamped with CLOCK_MONOTONIC.
  std::vector<std::uint8_t> sent;
  const std::int64_t t_before = now_ns();
  for (std::uint32_t i = 0; i < 120; ++i) {
    auto chunk = pattern(1 + (i * 977u) % 9000u, i);  // up to 9000 B: some span several transfers
    sent.insert(sent.end(), chunk.begin(), chunk.end());
    acc.push_bulk_in(std::move(chunk));
  }
  ASSERT_TRUE(rec.wait([&](const auto& ev) { return Recorder::data_bytes(ev) == sent.size(); }, 20s))
      << Recorder::data_bytes(rec.events()) << " of " << sent.size();
  const std::int64_t t_after = now_ns();
  std::vector<std::uint8_t> got;
  std::int64_t last_ns = 0;
  for (const Event& e : rec.events()) {
    if (e.kind != Event::Kind::data) continue;
    EXPECT_EQ(e.id, ident);
    EXPECT_LE(e.bytes.size(), options.transfer_size);
    EXPECT_GE(e.host_ns, last_ns);
    EXPECT_GE(e.host_ns, t_before);
    EXPECT_LE(e.host_ns, t_after);
    last_ns = e.host_ns;
    got.insert(got.end(), e.bytes.begin(), e.bytes.end());
  }
  EXPECT_EQ(got, sent);
  // Bounded: never more than transfers_per_device reads in flight, each of transfer_size, all on
  // the descriptor's IN endpoint.
  EXPECT_LE(acc.max_bulk_in_pending(), options.transfers_per_device);
  for (int len : acc.bulk_in_lengths()) {
    EXPECT_EQ(len, 4096);
  }
  for (auto ep : acc.bulk_in_endpoints()) {
    EXPECT_EQ(ep, 0x83);
  }

  // Bulk OUT to the descriptor's OUT endpoint.
  const auto payload = pattern(3000, 99);
  const auto w = m.write("ABC123", payload, 1s);
  EXPECT_EQ(w.status, aoa::AoaWriteResult::Status::ok) << w.message;
  EXPECT_EQ(w.written, payload.size());
  ASSERT_EQ(acc.bulk_out().size(), 1u);
  EXPECT_EQ(acc.bulk_out()[0], payload);
  EXPECT_EQ(m.write("nobody", payload, 100ms).status, aoa::AoaWriteResult::Status::no_device);

  // (e) unplug mid-stream: a detach, no crash, everything delivered before stays delivered.
  acc.push_bulk_in(pattern(500, 7));
  ASSERT_TRUE(rec.wait([&](const auto& ev) { return Recorder::data_bytes(ev) == sent.size() + 500; }));
  bed->remove(acc);
  ASSERT_TRUE(rec.wait([](const auto& ev) { return Recorder::count(ev, Event::Kind::detach) == 1; }));
  {
    const auto ev = rec.events();
    EXPECT_EQ(ev.back().kind, Event::Kind::detach);
    EXPECT_EQ(ev.back().reason, aoa::AoaDetachReason::unplugged);
    EXPECT_EQ(ev.back().id, ident);
    EXPECT_EQ(Recorder::data_bytes(ev), sent.size() + 500);
  }
  EXPECT_TRUE(m.attached().empty());
  EXPECT_EQ(m.write("ABC123", payload, 100ms).status, aoa::AoaWriteResult::Status::no_device);

  // Replug: a new attach with the same identity, streaming again.
  auto& again = bed->add(accessory(7));
  ASSERT_TRUE(rec.wait([](const auto& ev) { return Recorder::count(ev, Event::Kind::attach) == 2; }));
  again.push_bulk_in(pattern(100, 3));
  ASSERT_TRUE(rec.wait([&](const auto& ev) { return Recorder::data_bytes(ev) == sent.size() + 600; }));
  m.stop();
  const auto ev = rec.events();
  ASSERT_EQ(Recorder::count(ev, Event::Kind::detach), 2u);
  EXPECT_EQ(ev.back().kind, Event::Kind::detach);
  EXPECT_EQ(ev.back().reason, aoa::AoaDetachReason::stopped);
  EXPECT_EQ(ev.back().id, ident);  // same identity after the replug
  EXPECT_EQ(Recorder::count(ev, Event::Kind::error), 0u);
  // Per session: attach, then data, then detach; nothing outside.
  int open = 0;
  for (const Event& e : ev) {
    if (e.kind == Event::Kind::attach) ++open;
    if (e.kind == Event::Kind::detach) --open;
    if (e.kind == Event::Kind::data) {
      EXPECT_EQ(open, 1);
    }
    EXPECT_GE(open, 0);
    EXPECT_LE(open, 1);
  }
}

TEST_F(AoaManagerUsb, ProtocolZeroReportedOnceWithBusPath) {
  auto& dev = bed->add(phone(0x04E8, 0x6860, 5));
  dev.set_control_handler(aoa_phone(0));
  start();
  ASSERT_TRUE(rec.wait([](const auto& ev) { return Recorder::count(ev, Event::Kind::error) == 1; }));
  std::this_thread::sleep_for(300ms);  // no retry follows
  const auto errors = rec.errors();
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].kind, aoa::AoaErrorKind::not_supported);
  EXPECT_EQ(errors[0].bus_path, "usb:1-4");
  EXPECT_EQ(errors[0].vendor_id, 0x04E8);
  EXPECT_EQ(errors[0].product_id, 0x6860);
  EXPECT_TRUE(errors[0].final);
  EXPECT_EQ(dev.controls().size(), 1u);
  EXPECT_EQ(Recorder::count(rec.events(), Event::Kind::attach), 0u);
}

TEST_F(AoaManagerUsb, StallRetriedBoundedTimes) {
  auto& dev = bed->add(phone(0x18D1, 0x4EE7, 5));
  dev.set_control_handler([](const usb::ControlRecord& r) {
    if (r.setup.request == aoa::kAoaGetProtocol) return usb::ControlReply::ok({2, 0});
    if (r.setup.request == aoa::kAoaSendString && r.setup.index == 2) return usb::ControlReply::stall();
    return usb::ControlReply::ok();
  });
  options.max_handshake_attempts = 3;
  start();
  ASSERT_TRUE(rec.wait([](const auto& ev) { return Recorder::count(ev, Event::Kind::error) == 3; }));
  std::this_thread::sleep_for(300ms);
  const auto errors = rec.errors();
  ASSERT_EQ(errors.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(errors[static_cast<std::size_t>(i)].kind, aoa::AoaErrorKind::stalled);
    EXPECT_EQ(errors[static_cast<std::size_t>(i)].attempt, i + 1);
    EXPECT_EQ(errors[static_cast<std::size_t>(i)].final, i == 2);
    EXPECT_EQ(errors[static_cast<std::size_t>(i)].bus_path, "usb:1-4");
  }
  EXPECT_EQ(dev.controls().size(), 12u);  // 3 x (protocol + strings 0..2)
}

TEST_F(AoaManagerUsb, TimeoutRetriedBoundedTimes) {
  auto& dev = bed->add(phone(0x18D1, 0x4EE7, 5));
  dev.set_control_handler([](const usb::ControlRecord& r) {
    if (r.setup.request == aoa::kAoaGetProtocol) return usb::ControlReply::ok({2, 0});
    if (r.setup.request == aoa::kAoaStart) return usb::ControlReply::never();
    return usb::ControlReply::ok();
  });
  options.max_handshake_attempts = 2;
  options.control_timeout = 100ms;
  start();
  ASSERT_TRUE(rec.wait([](const auto& ev) { return Recorder::count(ev, Event::Kind::error) == 2; }));
  std::this_thread::sleep_for(300ms);
  const auto errors = rec.errors();
  ASSERT_EQ(errors.size(), 2u);
  EXPECT_EQ(errors[0].kind, aoa::AoaErrorKind::timed_out);
  EXPECT_FALSE(errors[0].final);
  EXPECT_EQ(errors[1].kind, aoa::AoaErrorKind::timed_out);
  EXPECT_TRUE(errors[1].final);
  EXPECT_NE(errors[1].message.find("START"), std::string::npos);
}

TEST_F(AoaManagerUsb, DisconnectMidHandshakeIsFinal) {
  auto& dev = bed->add(phone(0x18D1, 0x4EE7, 5));
  dev.set_control_handler([](const usb::ControlRecord& r) {
    if (r.setup.request == aoa::kAoaGetProtocol) return usb::ControlReply::ok({2, 0});
    if (r.setup.request == aoa::kAoaSendString && r.setup.index == 3) return usb::ControlReply::unplug();
    return usb::ControlReply::ok();
  });
  start();
  ASSERT_TRUE(rec.wait([](const auto& ev) { return Recorder::count(ev, Event::Kind::error) == 1; }));
  bed->remove(dev);
  std::this_thread::sleep_for(300ms);
  const auto errors = rec.errors();
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].kind, aoa::AoaErrorKind::disconnected);
  EXPECT_TRUE(errors[0].final);
  EXPECT_EQ(errors[0].bus_path, "usb:1-4");
}

TEST_F(AoaManagerUsb, NoReenumerationReported) {
  auto& dev = bed->add(phone(0x18D1, 0x4EE7, 5));
  dev.set_control_handler(aoa_phone(2));
  options.reenumeration_timeout = 200ms;
  start();
  ASSERT_TRUE(rec.wait([](const auto& ev) { return Recorder::count(ev, Event::Kind::error) == 1; }));
  const auto errors = rec.errors();
  EXPECT_EQ(errors[0].kind, aoa::AoaErrorKind::reenumeration_timeout);
  EXPECT_EQ(errors[0].bus_path, "usb:1-4");
}

TEST_F(AoaManagerUsb, AllowListAndCallerDecide) {
  auto& other = bed->add(phone(0x1234, 0x5678, 5));
  other.set_control_handler(aoa_phone(2));
  start();
  std::this_thread::sleep_for(400ms);
  EXPECT_TRUE(other.controls().empty()) << "a VID outside the allow-list got the handshake";
  manager.reset();

  Recorder rec2;
  aoa::AoaCallbacks cb = rec2.callbacks();
  std::vector<aoa::AoaCandidate> asked;
  std::mutex mu;
  cb.should_handshake = [&](const aoa::AoaCandidate& c) {
    std::lock_guard lock(mu);
    asked.push_back(c);
    return c.vendor_id == 0x1234;
  };
  aoa::AoaManager m(options, cb);
  m.start();
  ASSERT_TRUE(eventually([&] { return saw_start(other); }));
  m.stop();
  std::lock_guard lock(mu);
  ASSERT_FALSE(asked.empty());
  const auto it = std::find_if(asked.begin(), asked.end(), [](const aoa::AoaCandidate& c) { return c.vendor_id == 0x1234; });
  ASSERT_NE(it, asked.end());
  EXPECT_EQ(it->product_id, 0x5678);
  EXPECT_EQ(it->bus_path, "usb:1-4");
}

TEST_F(AoaManagerUsb, AccessoryWithoutAccessoryInterface) {
  bed->add(accessory(6, "ABC123", false));
  start();
  ASSERT_TRUE(rec.wait([](const auto& ev) { return Recorder::count(ev, Event::Kind::error) == 1; }));
  EXPECT_EQ(rec.errors()[0].kind, aoa::AoaErrorKind::no_accessory_interface);
  EXPECT_EQ(rec.errors()[0].bus_path, "usb:1-4");
  EXPECT_EQ(Recorder::count(rec.events(), Event::Kind::attach), 0u);
}

TEST_F(AoaManagerUsb, EnumerationFallbackAndBusPathIdentity) {
  auto& acc = bed->add(accessory(6, ""));  // no serial number: identified by bus path
  options.use_hotplug = false;
  options.enumeration_interval = 50ms;
  aoa::AoaManager& m = start();
  EXPECT_FALSE(m.uses_hotplug());
  ASSERT_TRUE(rec.wait([](const auto& ev) { return Recorder::count(ev, Event::Kind::attach) == 1; }));
  EXPECT_EQ(rec.events()[0].id.id, "usb:1-4");
  EXPECT_TRUE(rec.events()[0].id.serial.empty());
  acc.push_bulk_in(pattern(10000, 5));
  ASSERT_TRUE(rec.wait([](const auto& ev) { return Recorder::data_bytes(ev) == 10000; }));
  bed->remove(acc);
  ASSERT_TRUE(rec.wait([](const auto& ev) { return Recorder::count(ev, Event::Kind::detach) == 1; }));
  EXPECT_EQ(rec.events().back().reason, aoa::AoaDetachReason::unplugged);
  auto& back = bed->add(accessory(8, ""));
  (void)back;
  ASSERT_TRUE(rec.wait([](const auto& ev) { return Recorder::count(ev, Event::Kind::attach) == 2; }));
  EXPECT_EQ(rec.events().back().id.id, "usb:1-4");
}

TEST_F(AoaManagerUsb, StopWhileStreamingJoins) {
  auto& acc = bed->add(accessory(6));
  start();
  ASSERT_TRUE(rec.wait([](const auto& ev) { return Recorder::count(ev, Event::Kind::attach) == 1; }));
  acc.push_bulk_in(pattern(20000, 1));
  const auto t0 = std::chrono::steady_clock::now();
  manager->stop();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 3s);
  manager->stop();  // idempotent
  const auto ev = rec.events();
  ASSERT_EQ(Recorder::count(ev, Event::Kind::detach), 1u);
  EXPECT_EQ(ev.back().kind, Event::Kind::detach);
  EXPECT_EQ(ev.back().reason, aoa::AoaDetachReason::stopped);
}

// The hot-plug LEFT comes first and the reads are still pending: they are cancelled, and the
// detach says unplugged.
TEST_F(AoaManagerUsb, HotplugLeftCancelsPendingReads) {
  auto& acc = bed->add(accessory(6));
  start();
  ASSERT_TRUE(rec.wait([](const auto& ev) { return Recorder::count(ev, Event::Kind::attach) == 1; }));
  acc.push_bulk_in(pattern(3000, 2));
  ASSERT_TRUE(rec.wait([](const auto& ev) { return Recorder::data_bytes(ev) == 3000; }));
  bed->remove(acc, /*kill_urbs=*/false);
  ASSERT_TRUE(rec.wait([](const auto& ev) { return Recorder::count(ev, Event::Kind::detach) == 1; }));
  EXPECT_EQ(rec.events().back().reason, aoa::AoaDetachReason::unplugged);
  EXPECT_EQ(Recorder::data_bytes(rec.events()), 3000u);
}

// Reads the kernel never returns after an unplug: ended after unplug_grace, not hung forever.
TEST_F(AoaManagerUsb, UnplugGraceEndsStuckReads) {
  auto& acc = bed->add(accessory(6));
  acc.set_ignore_discard(true);
  options.unplug_grace = 200ms;
  start();
  ASSERT_TRUE(rec.wait([](const auto& ev) { return Recorder::count(ev, Event::Kind::attach) == 1; }));
  const auto t0 = std::chrono::steady_clock::now();
  bed->remove(acc, /*kill_urbs=*/false);
  ASSERT_TRUE(rec.wait([](const auto& ev) { return Recorder::count(ev, Event::Kind::detach) == 1; }, 3s));
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 180ms);
  EXPECT_EQ(rec.events().back().reason, aoa::AoaDetachReason::unplugged);
  manager.reset();  // closing with stuck transfers must not crash
}

} // namespace
