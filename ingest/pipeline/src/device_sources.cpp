#include "device_sources.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/token_file.hpp"
#include "devices/aoa/aoa.hpp"
#include "devices/framing/framing_decoder.hpp"
#include "devices/framing/framing_protocol.hpp"
#include "devices/rig/gpsd_client.hpp"
#include "devices/hid/hid_device.hpp"
#include "devices/framing/tcp_device_server.hpp"
#include "devices/rig/libcamera_camera.hpp"
#include "devices/rig/v4l2_camera.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <thread>

namespace aved {

namespace {

// Phones over TCP (Wi-Fi, USB tethering, adb forward) speaking docs/PROTOCOL.md.
class TcpPhoneSource final : public ave::ingest::pipeline::DeviceSource {
public:
  explicit TcpPhoneSource(ave::devices::framing::TcpDeviceServerOptions options) : options_(std::move(options)) {}
  std::string name() const override { return fmt::format("tcp {}:{}", options_.bind_address, options_.port); }
  void start(ave::ingest::pipeline::DeviceSink sink) override {
    server_ = std::make_unique<ave::devices::framing::TcpDeviceServer>(
        options_, [deliver = sink.deliver](ave::base::core::DeviceMessage&& m) { deliver(std::move(m)); },
        [release = sink.release](const ave::devices::framing::ConnectionEvent& e) {
          using K = ave::devices::framing::ConnectionEvent::Kind;
          if (e.kind == K::connected) spdlog::info("tcp: {} connected", e.stats.peer);
          if (e.kind == K::hello) spdlog::info("tcp: {} is device {}", e.stats.peer, e.stats.device);
          if (e.kind == K::disconnected) {
            spdlog::info("tcp: device {} ({}) disconnected: {}; {} messages delivered", e.stats.device, e.stats.peer,
                         ave::devices::framing::to_string(e.reason), e.stats.messages_delivered);
            // Its slot goes back once its messages are processed; a reconnect before that keeps it.
            if (e.stats.authenticated && e.reason != ave::devices::framing::DisconnectReason::replaced) release(e.stats.device);
          }
        },
        sink.admit);
    spdlog::info("tcp: listening for phones on {}:{}", options_.bind_address, server_->port());
  }
  void stop() override {
    if (server_) server_->stop();
  }

private:
  ave::devices::framing::TcpDeviceServerOptions options_;
  std::unique_ptr<ave::devices::framing::TcpDeviceServer> server_;
};

// Android phones over USB: the AOA handshake, then docs/PROTOCOL.md over the bulk endpoints.
// One decoder per attached phone; the host answers each HELLO with a HELLO_ACK.
class AoaPhoneSource final : public ave::ingest::pipeline::DeviceSource {
public:
  explicit AoaPhoneSource(ave::devices::aoa::AoaManagerOptions options) : options_(std::move(options)) {}
  std::string name() const override { return "aoa (USB phones)"; }
  void start(ave::ingest::pipeline::DeviceSink sink) override {
    ave::devices::aoa::AoaCallbacks cb;
    cb.on_attach = [this](const ave::devices::aoa::AoaDeviceIdentity& id) {
      std::lock_guard lock(mutex_);
      decoders_.insert_or_assign(id.id, std::make_unique<ave::devices::framing::StreamDecoder>(id.id));
      spdlog::info("aoa: phone {} attached at {}", id.id, id.bus_path);
    };
    cb.on_data = [this, sink](const ave::devices::aoa::AoaDeviceIdentity& id, std::span<const std::uint8_t> bytes, std::int64_t host_ns) {
      std::vector<ave::base::core::DeviceMessage> out;
      bool hello = false;
      {
        std::lock_guard lock(mutex_);
        const auto it = decoders_.find(id.id);
        if (it == decoders_.end()) return;
        it->second->push(bytes, host_ns);
        while (auto m = it->second->pop()) {
          hello = hello || std::holds_alternative<ave::base::core::DeviceHello>(m->payload);
          out.push_back(std::move(*m));
        }
      }
      const bool admitted = !hello || sink.admit(id.id);
      if (hello && manager_) {
        ave::devices::framing::HelloAck ack;
        ack.host_time_ns = host_ns;
        ack.device_id = id.id;
        if (!admitted) {
          ack.status = ave::devices::framing::HelloStatus::server_full;
          ack.message = "no room for another device";
        }
        const auto bytes_out = ave::devices::framing::encode_packet(ack, 0);
        manager_->write(id.id, bytes_out, std::chrono::milliseconds(200));
      }
      if (!admitted) return;  // refused and told; its messages go nowhere
      for (auto& m : out) sink.deliver(std::move(m));
    };
    cb.on_detach = [this, release = sink.release](const ave::devices::aoa::AoaDeviceIdentity& id, ave::devices::aoa::AoaDetachReason) {
      release(id.id);
      std::lock_guard lock(mutex_);
      if (const auto it = decoders_.find(id.id); it != decoders_.end()) {
        const auto& c = it->second->counters();
        spdlog::info("aoa: phone {} detached; {} packets rejected", id.id, c.rejected_packets());
        decoders_.erase(it);
      }
    };
    cb.on_error = [](const ave::devices::aoa::AoaError& e) {
      spdlog::warn("aoa: {}: {} (attempt {}{})", e.bus_path, e.message, e.attempt, e.final ? ", giving up" : "");
    };
    manager_ = std::make_unique<ave::devices::aoa::AoaManager>(options_, cb);
    manager_->start();
  }
  void stop() override {
    if (manager_) manager_->stop();
  }

private:
  ave::devices::aoa::AoaManagerOptions options_;
  std::unique_ptr<ave::devices::aoa::AoaManager> manager_;
  std::mutex mutex_;
  std::map<std::string, std::unique_ptr<ave::devices::framing::StreamDecoder>> decoders_;
};

// HID sensor hubs: enumerated at start and every two seconds after (hot-plug), one reading
// thread per hub; a hub that goes away ends its thread and is picked up again when it returns.
class HidSensorSource final : public ave::ingest::pipeline::DeviceSource {
public:
  std::string name() const override { return "hid (sensor hubs)"; }
  void start(ave::ingest::pipeline::DeviceSink sink) override {
    const ave::ingest::pipeline::DeliverFn deliver = sink.deliver;
    scanner_ = std::jthread([this, deliver, release = sink.release](std::stop_token stop) {
      while (!stop.stop_requested()) {
        for (const auto& entry : ave::devices::hid::enumerate_sensor_hubs()) {
          std::lock_guard lock(mutex_);
          if (running_.count(entry.info.path)) continue;
          running_.insert(entry.info.path);
          readers_.emplace_back([this, deliver, release, path = entry.info.path](std::stop_token reader_stop) {
            try {
              auto device = ave::devices::hid::HidSensorDevice::open(path);
              spdlog::info("hid: sensor hub {} ({} {})", device.info().identity(), device.info().manufacturer, device.info().product);
              deliver(ave::base::core::DeviceMessage{device.info().identity(), device.hello(ave::devices::hid::monotonic_now_ns())});
              const auto stats = device.run([&](ave::base::core::DeviceMessage m) { deliver(std::move(m)); }, reader_stop);
              spdlog::info("hid: sensor hub {} ended after {} reports", device.info().identity(), stats.reports);
              release(device.info().identity());
            } catch (const std::exception& e) {
              spdlog::warn("hid: {}: {}", path, e.what());
            }
            std::lock_guard l(mutex_);
            running_.erase(path);
          });
        }
        for (int i = 0; i < 20 && !stop.stop_requested(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    });
  }
  void stop() override {
    scanner_.request_stop();
    if (scanner_.joinable()) scanner_.join();
    std::vector<std::jthread> readers;
    {
      std::lock_guard lock(mutex_);
      readers.swap(readers_);
    }
    for (auto& r : readers) r.request_stop();
    readers.clear();  // joins
  }

private:
  std::mutex mutex_;
  std::set<std::string> running_;
  std::vector<std::jthread> readers_;
  std::jthread scanner_;
};

// Messages of a rig backend under the device id the configuration gives it.
ave::devices::rig::MessageSink renamed(ave::ingest::pipeline::DeliverFn deliver, std::string device_id) {
  return [deliver = std::move(deliver), id = std::move(device_id)](ave::base::core::DeviceMessage&& m) {
    if (!id.empty()) m.device = id;
    deliver(std::move(m));
  };
}

class V4l2Source final : public ave::ingest::pipeline::DeviceSource {
public:
  V4l2Source(ave::devices::rig::V4l2CameraConfig config, std::string device_id) : config_(std::move(config)), id_(std::move(device_id)) {}
  std::string name() const override { return "v4l2 " + config_.path; }
  void start(ave::ingest::pipeline::DeviceSink sink) override {
    try {
      camera_ = std::make_unique<ave::devices::rig::V4l2Camera>(config_);
      camera_->start(renamed(std::move(sink.deliver), id_));
    } catch (const std::exception& e) {
      spdlog::error("v4l2 {}: {}; the daemon goes on without it", config_.path, e.what());
    }
  }
  void stop() override {
    if (camera_) camera_->stop();
  }

private:
  ave::devices::rig::V4l2CameraConfig config_;
  std::string id_;
  std::unique_ptr<ave::devices::rig::V4l2Camera> camera_;
};

class LibcameraSource final : public ave::ingest::pipeline::DeviceSource {
public:
  explicit LibcameraSource(std::vector<std::pair<ave::devices::rig::LibcameraCameraConfig, std::string>> cameras)
      : configs_(std::move(cameras)) {}
  std::string name() const override { return "libcamera"; }
  void start(ave::ingest::pipeline::DeviceSink sink) override {
    const ave::ingest::pipeline::DeliverFn deliver = sink.deliver;
    try {
      manager_ = std::make_unique<ave::devices::rig::LibcameraManager>();
      for (const auto& [config, id] : configs_) {
        try {
          auto cam = std::make_unique<ave::devices::rig::LibcameraCamera>(*manager_, config);
          cam->start(renamed(deliver, id));
          cameras_.push_back(std::move(cam));
        } catch (const std::exception& e) {
          spdlog::error("libcamera {}: {}; the daemon goes on without it", config.camera_id, e.what());
        }
      }
    } catch (const std::exception& e) {
      spdlog::error("libcamera: {}", e.what());
    }
  }
  void stop() override {
    for (auto& c : cameras_) c->stop();
    cameras_.clear();
    manager_.reset();
  }

private:
  std::vector<std::pair<ave::devices::rig::LibcameraCameraConfig, std::string>> configs_;
  std::unique_ptr<ave::devices::rig::LibcameraManager> manager_;
  std::vector<std::unique_ptr<ave::devices::rig::LibcameraCamera>> cameras_;
};

class GpsdSource final : public ave::ingest::pipeline::DeviceSource {
public:
  GpsdSource(ave::devices::rig::GpsdClientConfig config, std::string device_id) : config_(std::move(config)), id_(std::move(device_id)) {}
  std::string name() const override { return fmt::format("gpsd {}:{}", config_.host, config_.port); }
  void start(ave::ingest::pipeline::DeviceSink sink) override {
    client_ = std::make_unique<ave::devices::rig::GpsdClient>(config_);
    client_->start(renamed(std::move(sink.deliver), id_));
  }
  void stop() override {
    if (client_) client_->stop();
  }

private:
  ave::devices::rig::GpsdClientConfig config_;
  std::string id_;
  std::unique_ptr<ave::devices::rig::GpsdClient> client_;
};

} // namespace

std::vector<std::unique_ptr<ave::ingest::pipeline::DeviceSource>> make_device_sources(const ave::ingest::config::DaemonConfig& cfg) {
  std::vector<std::unique_ptr<ave::ingest::pipeline::DeviceSource>> sources;
  if (cfg.sources.tcp.enabled) {
    ave::devices::framing::TcpDeviceServerOptions o;
    o.bind_address = cfg.sources.tcp.bind;
    o.port = cfg.sources.tcp.port;
    if (cfg.sources.tcp.token_file) o.required_token = ave::base::core::read_token_file(*cfg.sources.tcp.token_file);
    sources.push_back(std::make_unique<TcpPhoneSource>(o));
  }
  if (cfg.sources.aoa.enabled) {
    ave::devices::aoa::AoaManagerOptions o;
    o.vendor_allow_list = cfg.sources.aoa.vendor_ids;
    sources.push_back(std::make_unique<AoaPhoneSource>(o));
  }
  if (cfg.sources.hid_enabled) sources.push_back(std::make_unique<HidSensorSource>());
  for (const auto& v : cfg.sources.v4l2) {
    ave::devices::rig::V4l2CameraConfig c;
    c.path = v.path.string();
    c.width_px = static_cast<int>(v.width_px);
    c.height_px = static_cast<int>(v.height_px);
    c.fps = v.fps;
    c.format = v.format == "MJPG"   ? ave::devices::rig::V4l2FormatPreference::mjpeg
               : v.format == "YUYV" ? ave::devices::rig::V4l2FormatPreference::yuyv
                                    : ave::devices::rig::V4l2FormatPreference::automatic;
    sources.push_back(std::make_unique<V4l2Source>(c, v.device_id));
  }
  if (!cfg.sources.libcamera.empty()) {
    std::vector<std::pair<ave::devices::rig::LibcameraCameraConfig, std::string>> cams;
    for (const auto& l : cfg.sources.libcamera) {
      ave::devices::rig::LibcameraCameraConfig c;
      c.camera_id = l.camera;
      c.width_px = static_cast<int>(l.width_px);
      c.height_px = static_cast<int>(l.height_px);
      cams.emplace_back(c, l.device_id);
    }
    sources.push_back(std::make_unique<LibcameraSource>(std::move(cams)));
  }
  for (const auto& g : cfg.sources.gpsd) {
    ave::devices::rig::GpsdClientConfig c;
    c.host = g.host;
    c.port = std::to_string(g.port);
    c.max_reconnect_attempts = 0;  // a service keeps trying
    sources.push_back(std::make_unique<GpsdSource>(c, g.device_id));
  }
  return sources;
}

} // namespace aved
