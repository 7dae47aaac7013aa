#include "ave/base/core/error.hpp"
#include "devices/aoa/aoa.hpp"
#include "devices/aoa/aoa_usb.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <stdexcept>
#include <thread>
#include <time.h>

namespace ave::devices::aoa {

namespace {

using Clock = std::chrono::steady_clock;

std::int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

unsigned clamp_timeout_ms(std::chrono::milliseconds t) {
  return static_cast<unsigned>(std::clamp<std::int64_t>(t.count(), 1, 3'600'000));
}

// An owned libusb_device reference.
struct DeviceRef {
  libusb_device* dev = nullptr;
  DeviceRef() = default;
  explicit DeviceRef(libusb_device* d) : dev(d != nullptr ? libusb_ref_device(d) : nullptr) {}
  DeviceRef(const DeviceRef& o) : DeviceRef(o.dev) {}
  DeviceRef(DeviceRef&& o) noexcept : dev(o.dev) { o.dev = nullptr; }
  DeviceRef& operator=(DeviceRef o) noexcept {
    std::swap(dev, o.dev);
    return *this;
  }
  ~DeviceRef() {
    if (dev != nullptr) libusb_unref_device(dev);
  }
};

void check_option(bool ok, const std::string& what) {
  if (!ok) throw ave::base::core::InputError("aoa options", what);
}

void validate(const AoaManagerOptions& o) {
  if (auto bad = check_identification(o.identification)) check_option(false, "identification " + *bad);
  check_option(o.transfer_size >= 64 && o.transfer_size <= 1024 * 1024,
               fmt::format("transfer_size {} outside [64, 1048576]", o.transfer_size));
  check_option(o.transfers_per_device >= 1 && o.transfers_per_device <= 32,
               fmt::format("transfers_per_device {} outside [1, 32]", o.transfers_per_device));
  check_option(o.max_handshake_attempts >= 1 && o.max_handshake_attempts <= 10,
               fmt::format("max_handshake_attempts {} outside [1, 10]", o.max_handshake_attempts));
  check_option(o.max_devices >= 1 && o.max_devices <= 64,
               fmt::format("max_devices {} outside [1, 64]", o.max_devices));
  using std::chrono::milliseconds;
  const auto in = [](milliseconds v, milliseconds lo, milliseconds hi) { return v >= lo && v <= hi; };
  check_option(in(o.control_timeout, milliseconds(1), milliseconds(60'000)), "control_timeout outside [1 ms, 60 s]");
  check_option(in(o.retry_delay, milliseconds(0), milliseconds(60'000)), "retry_delay outside [0, 60 s]");
  check_option(in(o.reenumeration_timeout, milliseconds(1), milliseconds(60'000)),
               "reenumeration_timeout outside [1 ms, 60 s]");
  check_option(in(o.unplug_grace, milliseconds(1), milliseconds(60'000)), "unplug_grace outside [1 ms, 60 s]");
  check_option(in(o.enumeration_interval, milliseconds(10), milliseconds(60'000)),
               "enumeration_interval outside [10 ms, 60 s]");
}

// Keeps printable ASCII only: a serial number becomes part of file names and log lines.
std::string sanitize_serial(const unsigned char* data, int length) {
  std::string out;
  for (int i = 0; i < length; ++i) {
    const unsigned char c = data[i];
    if (std::isalnum(c) != 0 || c == '-' || c == '_' || c == '.' || c == ':') out.push_back(static_cast<char>(c));
  }
  return out;
}

const char* transfer_status_name(libusb_transfer_status status) {
  switch (status) {
    case LIBUSB_TRANSFER_COMPLETED: return "completed";
    case LIBUSB_TRANSFER_ERROR: return "error";
    case LIBUSB_TRANSFER_TIMED_OUT: return "timed out";
    case LIBUSB_TRANSFER_CANCELLED: return "cancelled";
    case LIBUSB_TRANSFER_STALL: return "stall";
    case LIBUSB_TRANSFER_NO_DEVICE: return "no device";
    case LIBUSB_TRANSFER_OVERFLOW: return "overflow";
  }
  return "unknown";
}

} // namespace

struct Session;

struct TransferSlot {
  Session* session = nullptr;
  libusb_transfer* transfer = nullptr;
  std::vector<std::uint8_t> buffer;
  bool active = false;  // touched under the event thread only once submitted
};

struct Session {
  AoaManager::Impl* impl = nullptr;
  std::uint64_t serial = 0;  // unique per manager: a posted notice never matches a later session
  AoaDeviceIdentity identity;
  DeviceRef device;
  libusb_device_handle* handle = nullptr;
  AoaEndpoints endpoints;
  bool claimed = false;
  std::vector<TransferSlot> slots;  // sized once; slots' addresses are transfer user data
  std::atomic<int> active{0};
  std::atomic<bool> closing{false};  // stop or unplug asked for: completions are not resubmitted
  std::atomic<int> failure{-1};      // an AoaDetachReason when the stream failed by itself
  // Device thread only:
  bool left = false;
  Clock::time_point left_at{};
  bool ended = false;

  Session() = default;
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
  ~Session() {
    // Closing first: libusb_close drops any transfer still in flight (only after a forced end),
    // so freeing the transfers afterwards cannot race a completion.
    if (handle != nullptr) {
      if (claimed && !left) libusb_release_interface(handle, endpoints.interface_number);
      libusb_close(handle);
    }
    for (TransferSlot& slot : slots)
      if (slot.transfer != nullptr) libusb_free_transfer(slot.transfer);
  }

  void cancel_all() {
    closing = true;
    for (TransferSlot& slot : slots)
      if (slot.transfer != nullptr) libusb_cancel_transfer(slot.transfer);  // not-found is fine
  }
};

struct AoaManager::Impl {
  enum class CommandKind { arrived, left, reader_ended, stop };
  struct Command {
    CommandKind kind;
    DeviceRef device;
    Session* session = nullptr;
    std::uint64_t session_serial = 0;
  };
  struct Retry {
    DeviceRef device;
    std::string bus_path;
    int attempt = 1;
    Clock::time_point due{};
  };

  AoaManagerOptions options;
  AoaCallbacks callbacks;

  libusb_context* ctx = nullptr;
  bool started = false;
  bool stopped = false;
  bool hotplug = false;
  libusb_hotplug_callback_handle hotplug_handle{};
  std::thread event_thread;
  std::thread device_thread;
  std::atomic<bool> stop_events{false};

  std::mutex queue_mu;
  std::condition_variable queue_cv;
  std::deque<Command> queue;

  mutable std::mutex sessions_mu;
  std::map<Session*, std::shared_ptr<Session>> sessions;
  std::condition_variable writers_cv;
  int writers = 0;
  bool accepting_writes = true;

  // Device thread only.
  std::map<libusb_device*, DeviceRef> present;
  std::vector<Retry> retries;
  std::map<std::string, Clock::time_point> awaiting_accessory;  // bus path -> deadline
  bool stopping = false;
  std::uint64_t last_session_serial = 0;
  Clock::time_point stop_deadline{};
  Clock::time_point next_enumeration{};

  Impl(AoaManagerOptions o, AoaCallbacks c) : options(std::move(o)), callbacks(std::move(c)) {}

  void post(Command c) {
    {
      std::lock_guard lock(queue_mu);
      queue.push_back(std::move(c));
    }
    queue_cv.notify_one();
  }

  // ---- callbacks into the caller; an exception must never unwind into libusb ----
  void emit_error(const AoaError& e) {
    if (e.final)
      spdlog::warn("aoa {}: {} ({}), attempt {}", e.bus_path, e.message, to_string(e.kind), e.attempt);
    else
      spdlog::info("aoa {}: {} ({}), attempt {}, will retry", e.bus_path, e.message, to_string(e.kind), e.attempt);
    if (!callbacks.on_error) return;
    try {
      callbacks.on_error(e);
    } catch (const std::exception& ex) {
      spdlog::error("aoa {}: on_error callback threw: {}", e.bus_path, ex.what());
    }
  }
  void emit_attach(const AoaDeviceIdentity& id) {
    spdlog::info("aoa {}: accessory {:04x}:{:04x} attached as '{}'", id.bus_path, id.vendor_id, id.product_id, id.id);
    if (!callbacks.on_attach) return;
    try {
      callbacks.on_attach(id);
    } catch (const std::exception& ex) {
      spdlog::error("aoa {}: on_attach callback threw: {}", id.bus_path, ex.what());
    }
  }
  void emit_detach(const AoaDeviceIdentity& id, AoaDetachReason reason) {
    spdlog::info("aoa {}: '{}' detached ({})", id.bus_path, id.id, to_string(reason));
    if (!callbacks.on_detach) return;
    try {
      callbacks.on_detach(id, reason);
    } catch (const std::exception& ex) {
      spdlog::error("aoa {}: on_detach callback threw: {}", id.bus_path, ex.what());
    }
  }

  // ---- event thread ----
  static void LIBUSB_CALL on_transfer(libusb_transfer* t) {
    const std::int64_t host_ns = monotonic_ns();
    auto* slot = static_cast<TransferSlot*>(t->user_data);
    Session& s = *slot->session;
    if (t->status == LIBUSB_TRANSFER_COMPLETED) {
      if (t->actual_length > 0 && s.impl->callbacks.on_data) {
        try {
          s.impl->callbacks.on_data(
              s.identity, std::span<const std::uint8_t>(t->buffer, static_cast<std::size_t>(t->actual_length)),
              host_ns);
        } catch (const std::exception& ex) {
          spdlog::error("aoa {}: on_data callback threw: {}", s.identity.bus_path, ex.what());
        }
      }
      if (!s.closing) {
        const int r = libusb_submit_transfer(t);
        if (r == 0) return;
        spdlog::warn("aoa {}: resubmitting bulk IN failed: {}", s.identity.bus_path, libusb_error_name(r));
        note_failure(s, r == LIBUSB_ERROR_NO_DEVICE ? AoaDetachReason::unplugged : AoaDetachReason::transfer_error);
      }
    } else if (t->status == LIBUSB_TRANSFER_NO_DEVICE) {
      note_failure(s, AoaDetachReason::unplugged);
    } else if (t->status != LIBUSB_TRANSFER_CANCELLED) {
      spdlog::warn("aoa {}: bulk IN transfer ended with status {}", s.identity.bus_path,
                   transfer_status_name(t->status));
      note_failure(s, AoaDetachReason::transfer_error);
    }
    slot->active = false;
    if (s.active.fetch_sub(1) == 1) s.impl->post(Command{CommandKind::reader_ended, DeviceRef(), &s, s.serial});
  }

  // The first failure decides the detach reason; the other transfers are cancelled so that the
  // stream ends as a whole.
  static void note_failure(Session& s, AoaDetachReason reason) {
    int expected = -1;
    s.failure.compare_exchange_strong(expected, static_cast<int>(reason));
    if (!s.closing.exchange(true)) s.cancel_all();
  }

  static int LIBUSB_CALL on_hotplug(libusb_context*, libusb_device* dev, libusb_hotplug_event event, void* user) {
    auto* self = static_cast<Impl*>(user);
    self->post(Command{event == LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED ? CommandKind::arrived : CommandKind::left,
                       DeviceRef(dev), nullptr, 0});
    return 0;  // stay registered
  }

  void event_loop() {
    while (!stop_events) {
      timeval tv{0, 200'000};
      const int r = libusb_handle_events_timeout_completed(ctx, &tv, nullptr);
      if (r < 0 && r != LIBUSB_ERROR_INTERRUPTED) {
        spdlog::error("aoa: libusb event handling failed: {}", libusb_error_name(r));
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    }
  }

  // ---- device thread ----
  void device_loop() {
    if (!hotplug) enumerate();
    while (true) {
      std::deque<Command> batch;
      {
        std::unique_lock lock(queue_mu);
        queue_cv.wait_until(lock, next_wakeup(), [&] { return !queue.empty(); });
        batch.swap(queue);
      }
      for (Command& c : batch) handle(c);
      run_timers();
      if (stopping && (sessions_empty() || Clock::now() >= stop_deadline)) break;
    }
    force_end_all(AoaDetachReason::stopped);
    retries.clear();
    present.clear();
  }

  bool sessions_empty() const {
    std::lock_guard lock(sessions_mu);
    return sessions.empty();
  }

  Clock::time_point next_wakeup() const {
    Clock::time_point t = Clock::now() + std::chrono::milliseconds(250);
    if (!hotplug) t = std::min(t, next_enumeration);
    for (const Retry& r : retries) t = std::min(t, r.due);
    for (const auto& [path, deadline] : awaiting_accessory) t = std::min(t, deadline);
    return t;
  }

  void handle(Command& c) {
    switch (c.kind) {
      case CommandKind::arrived: arrived(c.device); break;
      case CommandKind::left: left(c.device.dev); break;
      case CommandKind::reader_ended: reader_ended(c.session, c.session_serial); break;
      case CommandKind::stop: begin_stop(); break;
    }
  }

  void begin_stop() {
    stopping = true;
    stop_deadline = Clock::now() + options.unplug_grace;
    std::lock_guard lock(sessions_mu);
    for (auto& [ptr, s] : sessions) s->cancel_all();
  }

  void run_timers() {
    const auto now = Clock::now();
    if (!hotplug && !stopping && now >= next_enumeration) enumerate();
    std::vector<Retry> due;
    for (auto it = retries.begin(); it != retries.end();) {
      if (it->due <= now) {
        due.push_back(std::move(*it));
        it = retries.erase(it);
      } else {
        ++it;
      }
    }
    for (Retry& r : due) {
      if (stopping || !present.contains(r.device.dev)) continue;  // unplugged meanwhile
      libusb_device_descriptor desc{};
      libusb_get_device_descriptor(r.device.dev, &desc);
      handshake(r.device, desc, r.bus_path, r.attempt);
    }
    for (auto it = awaiting_accessory.begin(); it != awaiting_accessory.end();) {
      if (it->second <= now) {
        AoaError e;
        e.bus_path = it->first;
        e.kind = AoaErrorKind::reenumeration_timeout;
        e.message = fmt::format("START accepted but no accessory appeared within {} ms",
                                options.reenumeration_timeout.count());
        emit_error(e);
        it = awaiting_accessory.erase(it);
      } else {
        ++it;
      }
    }
    // A phone that left with transfers the kernel never completed: end it anyway.
    std::vector<std::shared_ptr<Session>> stale;
    {
      std::lock_guard lock(sessions_mu);
      for (auto& [ptr, s] : sessions)
        if (s->left && !s->ended && now - s->left_at >= options.unplug_grace) stale.push_back(s);
    }
    for (auto& s : stale) {
      spdlog::warn("aoa {}: {} transfers still pending {} ms after unplug; closing", s->identity.bus_path,
                   s->active.load(), options.unplug_grace.count());
      end_session(s.get(), AoaDetachReason::unplugged);
    }
  }

  void enumerate() {
    next_enumeration = Clock::now() + options.enumeration_interval;
    libusb_device** list = nullptr;
    const ssize_t n = libusb_get_device_list(ctx, &list);
    if (n < 0) {
      spdlog::warn("aoa: enumerating USB devices failed: {}", libusb_error_name(static_cast<int>(n)));
      return;
    }
    std::set<libusb_device*> now_present;
    for (ssize_t i = 0; i < n; ++i) now_present.insert(list[i]);
    std::vector<libusb_device*> gone;
    for (const auto& [dev, ref] : present)
      if (!now_present.contains(dev)) gone.push_back(dev);
    for (libusb_device* dev : gone) left(dev);
    for (ssize_t i = 0; i < n; ++i)
      if (!present.contains(list[i])) arrived(DeviceRef(list[i]));
    libusb_free_device_list(list, 1);
  }

  void arrived(const DeviceRef& device) {
    if (stopping || present.contains(device.dev)) return;
    present.emplace(device.dev, device);
    libusb_device_descriptor desc{};
    if (const int r = libusb_get_device_descriptor(device.dev, &desc); r < 0) {
      spdlog::warn("aoa {}: no device descriptor: {}", usb_bus_path(device.dev), libusb_error_name(r));
      return;
    }
    const std::string bus_path = usb_bus_path(device.dev);
    if (is_aoa_mode(desc.idVendor, desc.idProduct)) {
      if (!is_aoa_accessory(desc.idVendor, desc.idProduct)) {
        report(bus_path, desc, AoaErrorKind::no_accessory_interface,
               fmt::format("AOA audio-only mode {:04x}:{:04x} has no accessory interface", desc.idVendor,
                           desc.idProduct));
        return;
      }
      open_accessory(device, desc, bus_path);
      return;
    }
    const AoaCandidate candidate{bus_path, desc.idVendor, desc.idProduct};
    bool wanted = false;
    if (callbacks.should_handshake) {
      try {
        wanted = callbacks.should_handshake(candidate);
      } catch (const std::exception& ex) {
        spdlog::error("aoa {}: should_handshake callback threw: {}", bus_path, ex.what());
      }
    } else {
      wanted = std::find(options.vendor_allow_list.begin(), options.vendor_allow_list.end(), desc.idVendor) !=
               options.vendor_allow_list.end();
    }
    if (!wanted) {
      spdlog::debug("aoa {}: {:04x}:{:04x} not asked to switch to accessory mode", bus_path, desc.idVendor,
                    desc.idProduct);
      return;
    }
    handshake(device, desc, bus_path, 1);
  }

  void report(const std::string& bus_path, const libusb_device_descriptor& desc, AoaErrorKind kind,
              std::string message, int attempt = 1, bool final = true) {
    AoaError e;
    e.bus_path = bus_path;
    e.vendor_id = desc.idVendor;
    e.product_id = desc.idProduct;
    e.kind = kind;
    e.message = std::move(message);
    e.attempt = attempt;
    e.final = final;
    emit_error(e);
  }

  void handshake(const DeviceRef& device, const libusb_device_descriptor& desc, const std::string& bus_path,
                 int attempt) {
    spdlog::info("aoa {}: asking {:04x}:{:04x} to switch to accessory mode (attempt {})", bus_path, desc.idVendor,
                 desc.idProduct, attempt);
    libusb_device_handle* handle = nullptr;
    AoaHandshakeResult result;
    if (const int r = libusb_open(device.dev, &handle); r < 0) {
      result.kind = aoa_error_kind(r);
      result.message = fmt::format("opening the device failed: {}", libusb_error_name(r));
    } else {
      result = aoa_handshake(handle, options.identification, options.control_timeout);
      libusb_close(handle);
    }
    if (result.ok) {
      spdlog::info("aoa {}: AOA protocol {}, START sent; waiting for the accessory", bus_path, result.protocol);
      awaiting_accessory[bus_path] = Clock::now() + options.reenumeration_timeout;
      return;
    }
    const bool permanent = result.kind == AoaErrorKind::not_supported || result.kind == AoaErrorKind::disconnected ||
                           result.kind == AoaErrorKind::access_denied;
    const bool again = !permanent && attempt < options.max_handshake_attempts && !stopping;
    report(bus_path, desc, result.kind, result.message, attempt, !again);
    if (again) retries.push_back(Retry{device, bus_path, attempt + 1, Clock::now() + options.retry_delay});
  }

  void open_accessory(const DeviceRef& device, const libusb_device_descriptor& desc, const std::string& bus_path) {
    awaiting_accessory.erase(bus_path);
    {
      std::lock_guard lock(sessions_mu);
      if (sessions.size() >= options.max_devices) {
        report(bus_path, desc, AoaErrorKind::too_many_devices,
               fmt::format("{} accessories already streaming", sessions.size()));
        return;
      }
    }
    auto s = std::make_shared<Session>();
    s->impl = this;
    s->serial = ++last_session_serial;
    s->device = device;
    if (const int r = libusb_open(device.dev, &s->handle); r < 0) {
      s->handle = nullptr;
      report(bus_path, desc, aoa_error_kind(r), fmt::format("opening the accessory failed: {}", libusb_error_name(r)));
      return;
    }
    libusb_config_descriptor* config = nullptr;
    if (libusb_get_active_config_descriptor(device.dev, &config) < 0 &&
        libusb_get_config_descriptor(device.dev, 0, &config) < 0)
      config = nullptr;
    std::optional<AoaEndpoints> eps;
    if (config != nullptr) {
      eps = find_accessory_endpoints(*config);
      libusb_free_config_descriptor(config);
    }
    if (!eps) {
      report(bus_path, desc, AoaErrorKind::no_accessory_interface,
             "no interface with a bulk IN and a bulk OUT endpoint in the configuration descriptor");
      return;
    }
    s->endpoints = *eps;
    int r = libusb_claim_interface(s->handle, eps->interface_number);
    if (r == LIBUSB_ERROR_BUSY && libusb_detach_kernel_driver(s->handle, eps->interface_number) == 0)
      r = libusb_claim_interface(s->handle, eps->interface_number);
    if (r < 0) {
      report(bus_path, desc, r == LIBUSB_ERROR_NO_DEVICE ? AoaErrorKind::disconnected : AoaErrorKind::claim_failed,
             fmt::format("claiming interface {} failed: {}", eps->interface_number, libusb_error_name(r)));
      return;
    }
    s->claimed = true;
    if (eps->alt_setting != 0) {
      if (r = libusb_set_interface_alt_setting(s->handle, eps->interface_number, eps->alt_setting); r < 0) {
        report(bus_path, desc, AoaErrorKind::claim_failed,
               fmt::format("selecting alt setting {} failed: {}", eps->alt_setting, libusb_error_name(r)));
        return;
      }
    }
    s->identity.bus_path = bus_path;
    s->identity.vendor_id = desc.idVendor;
    s->identity.product_id = desc.idProduct;
    if (desc.iSerialNumber != 0) {
      std::array<unsigned char, 256> buf{};
      const int n = libusb_get_string_descriptor_ascii(s->handle, desc.iSerialNumber, buf.data(),
                                                       static_cast<int>(buf.size()));
      if (n > 0)
        s->identity.serial = sanitize_serial(buf.data(), n);
      else
        spdlog::info("aoa {}: serial number unreadable ({}); identified by bus path", bus_path, libusb_error_name(n));
    }
    s->identity.id = s->identity.serial.empty() ? bus_path : s->identity.serial;

    s->slots.resize(options.transfers_per_device);
    for (TransferSlot& slot : s->slots) {
      slot.session = s.get();
      slot.buffer.resize(options.transfer_size);
      slot.transfer = libusb_alloc_transfer(0);
      if (slot.transfer == nullptr) {
        report(bus_path, desc, AoaErrorKind::io_error, "allocating a libusb transfer failed");
        return;
      }
      libusb_fill_bulk_transfer(slot.transfer, s->handle, eps->in_address, slot.buffer.data(),
                                static_cast<int>(slot.buffer.size()), &Impl::on_transfer, &slot, 0);
    }
    {
      std::lock_guard lock(sessions_mu);
      sessions.emplace(s.get(), s);
    }
    emit_attach(s->identity);
    // One count held while submitting, so that an early completion cannot look like the end of
    // the stream before every transfer is in flight.
    s->active = 1;
    int first_error = 0;
    std::size_t submitted = 0;
    for (TransferSlot& slot : s->slots) {
      ++s->active;
      slot.active = true;
      if (const int sr = libusb_submit_transfer(slot.transfer); sr < 0) {
        slot.active = false;
        --s->active;
        if (first_error == 0) first_error = sr;
      } else {
        ++submitted;
      }
    }
    if (submitted == 0) {
      spdlog::warn("aoa {}: submitting bulk IN transfers failed: {}", bus_path, libusb_error_name(first_error));
      note_failure(*s, first_error == LIBUSB_ERROR_NO_DEVICE ? AoaDetachReason::unplugged
                                                             : AoaDetachReason::transfer_error);
    }
    if (s->active.fetch_sub(1) == 1) reader_ended(s.get(), s->serial);
  }

  std::shared_ptr<Session> find_session(libusb_device* dev) {
    std::lock_guard lock(sessions_mu);
    for (auto& [ptr, s] : sessions)
      if (s->device.dev == dev && !s->ended) return s;
    return nullptr;
  }

  void left(libusb_device* dev) {
    present.erase(dev);
    std::erase_if(retries, [&](const Retry& r) { return r.device.dev == dev; });
    if (auto s = find_session(dev)) {
      spdlog::info("aoa {}: '{}' left the bus", s->identity.bus_path, s->identity.id);
      s->left = true;
      s->left_at = Clock::now();
      s->cancel_all();
    }
  }

  void reader_ended(Session* ptr, std::uint64_t serial) {
    std::shared_ptr<Session> s;
    {
      std::lock_guard lock(sessions_mu);
      auto it = sessions.find(ptr);
      if (it == sessions.end() || it->second->serial != serial) return;
      s = it->second;
    }
    if (s->active.load() != 0) return;  // a stale notice; the last completion posts another
    AoaDetachReason reason = AoaDetachReason::stopped;
    if (s->left) {
      reason = AoaDetachReason::unplugged;
    } else if (const int f = s->failure.load(); f >= 0) {
      reason = static_cast<AoaDetachReason>(f);
    }
    end_session(ptr, reason);
  }

  void end_session(Session* ptr, AoaDetachReason reason) {
    std::shared_ptr<Session> s;
    {
      std::lock_guard lock(sessions_mu);
      auto it = sessions.find(ptr);
      if (it == sessions.end() || it->second->ended) return;
      s = it->second;
      s->ended = true;
      sessions.erase(it);
    }
    emit_detach(s->identity, reason);
    // `s` goes here unless a write() still holds it; the handle closes with the last reference.
  }

  void force_end_all(AoaDetachReason reason) {
    std::vector<Session*> all;
    {
      std::lock_guard lock(sessions_mu);
      for (auto& [ptr, s] : sessions) all.push_back(ptr);
    }
    for (Session* ptr : all) end_session(ptr, reason);
  }
};

AoaManager::AoaManager(AoaManagerOptions options, AoaCallbacks callbacks) {
  validate(options);
  impl_ = std::make_unique<Impl>(std::move(options), std::move(callbacks));
}

AoaManager::~AoaManager() { stop(); }

void AoaManager::start() {
  Impl& m = *impl_;
  if (m.started) throw std::runtime_error("aoa: AoaManager::start() called twice");
  m.started = true;
  if (const int r = libusb_init(&m.ctx); r < 0) {
    m.ctx = nullptr;
    m.stopped = true;
    throw std::runtime_error(fmt::format("aoa: libusb_init failed: {}", libusb_error_name(r)));
  }
  m.hotplug = false;
  if (m.options.use_hotplug && libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG) != 0) {
    const int r = libusb_hotplug_register_callback(
        m.ctx, LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED | LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT, LIBUSB_HOTPLUG_ENUMERATE,
        LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY, &Impl::on_hotplug, &m,
        &m.hotplug_handle);
    if (r == LIBUSB_SUCCESS)
      m.hotplug = true;
    else
      spdlog::warn("aoa: hot-plug registration failed ({}); enumerating every {} ms", libusb_error_name(r),
                   m.options.enumeration_interval.count());
  } else {
    spdlog::info("aoa: no libusb hot-plug; enumerating every {} ms", m.options.enumeration_interval.count());
  }
  m.event_thread = std::thread([&m] { m.event_loop(); });
  m.device_thread = std::thread([&m] { m.device_loop(); });
}

void AoaManager::stop() {
  Impl& m = *impl_;
  if (!m.started || m.stopped) return;
  m.stopped = true;
  m.post(Impl::Command{Impl::CommandKind::stop, DeviceRef(), nullptr, 0});
  if (m.device_thread.joinable()) m.device_thread.join();
  {
    // A write() in flight holds its session (and handle) until it returns; the context must
    // outlive it.
    std::unique_lock lock(m.sessions_mu);
    m.accepting_writes = false;
    m.writers_cv.wait(lock, [&] { return m.writers == 0; });
  }
  if (m.hotplug) libusb_hotplug_deregister_callback(m.ctx, m.hotplug_handle);
  m.stop_events = true;
  libusb_interrupt_event_handler(m.ctx);
  if (m.event_thread.joinable()) m.event_thread.join();
  {
    // Commands queued after the device thread ended hold device references; drop them first.
    std::lock_guard lock(m.queue_mu);
    m.queue.clear();
  }
  libusb_exit(m.ctx);
  m.ctx = nullptr;
}

bool AoaManager::uses_hotplug() const noexcept { return impl_->hotplug; }

AoaWriteResult AoaManager::write(const std::string& device_id, std::span<const std::uint8_t> bytes,
                                 std::chrono::milliseconds timeout) {
  Impl& m = *impl_;
  AoaWriteResult result;
  constexpr std::size_t kMaxWrite = 16 * 1024 * 1024;
  if (bytes.size() > kMaxWrite) {
    result.message = fmt::format("{} bytes in one write, at most {}", bytes.size(), kMaxWrite);
    return result;
  }
  std::shared_ptr<Session> s;
  {
    std::lock_guard lock(m.sessions_mu);
    if (m.accepting_writes && m.started) {
      for (auto& [ptr, candidate] : m.sessions)
        if (candidate->identity.id == device_id && !candidate->ended && !candidate->closing) s = candidate;
    }
    if (s) ++m.writers;
  }
  if (!s) {
    result.status = AoaWriteResult::Status::no_device;
    result.message = "no attached accessory '" + device_id + "'";
    return result;
  }
  int transferred = 0;
  // libusb's API takes a mutable buffer but only reads an OUT transfer's data.
  const int r = libusb_bulk_transfer(s->handle, s->endpoints.out_address, const_cast<std::uint8_t*>(bytes.data()),
                                     static_cast<int>(bytes.size()), &transferred, clamp_timeout_ms(timeout));
  result.written = static_cast<std::size_t>(std::max(transferred, 0));
  if (r == 0) {
    result.status = AoaWriteResult::Status::ok;
  } else {
    result.status = r == LIBUSB_ERROR_TIMEOUT     ? AoaWriteResult::Status::timed_out
                    : r == LIBUSB_ERROR_NO_DEVICE ? AoaWriteResult::Status::no_device
                                                  : AoaWriteResult::Status::error;
    result.message = fmt::format("bulk OUT to {} failed: {}", s->identity.bus_path, libusb_error_name(r));
    spdlog::warn("aoa {}: {}", s->identity.bus_path, result.message);
  }
  {
    std::lock_guard lock(m.sessions_mu);
    s.reset();  // may close the handle: still inside the writers count, so before libusb_exit
    --m.writers;
  }
  m.writers_cv.notify_all();
  return result;
}

std::vector<AoaDeviceIdentity> AoaManager::attached() const {
  std::lock_guard lock(impl_->sessions_mu);
  std::vector<AoaDeviceIdentity> out;
  for (const auto& [ptr, s] : impl_->sessions)
    if (!s->ended) out.push_back(s->identity);
  return out;
}

} // namespace ave::devices::aoa
