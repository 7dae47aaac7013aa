#include "device_sources.hpp"

#include "ave/core/error.hpp"
#include "ave/devices/tcp_device_server.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <fstream>

namespace aved {

std::string read_token_file(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw ave::InputError(file.string(), "cannot read the token file");
  std::string token;
  std::getline(in, token);
  while (!token.empty() && (token.back() == '\r' || token.back() == ' ')) token.pop_back();
  if (token.size() < 16) throw ave::InputError(file.string(), "the token must be at least 16 characters");
  return token;
}

namespace {

// Phones over TCP (Wi-Fi, USB tethering, adb forward) speaking docs/PROTOCOL.md.
class TcpPhoneSource final : public ave::pipeline::DeviceSource {
public:
  explicit TcpPhoneSource(ave::devices::TcpDeviceServerOptions options) : options_(std::move(options)) {}
  std::string name() const override { return fmt::format("tcp {}:{}", options_.bind_address, options_.port); }
  void start(ave::pipeline::DeliverFn deliver) override {
    server_ = std::make_unique<ave::devices::TcpDeviceServer>(
        options_, [deliver](ave::DeviceMessage&& m) { deliver(std::move(m)); },
        [](const ave::devices::ConnectionEvent& e) {
          using K = ave::devices::ConnectionEvent::Kind;
          if (e.kind == K::connected) spdlog::info("tcp: {} connected", e.stats.peer);
          if (e.kind == K::hello) spdlog::info("tcp: {} is device {}", e.stats.peer, e.stats.device);
          if (e.kind == K::disconnected)
            spdlog::info("tcp: device {} ({}) disconnected: {}; {} messages delivered", e.stats.device, e.stats.peer,
                         ave::devices::to_string(e.reason), e.stats.messages_delivered);
        });
    spdlog::info("tcp: listening for phones on {}:{}", options_.bind_address, server_->port());
  }
  void stop() override {
    if (server_) server_->stop();
  }

private:
  ave::devices::TcpDeviceServerOptions options_;
  std::unique_ptr<ave::devices::TcpDeviceServer> server_;
};

} // namespace

std::vector<std::unique_ptr<ave::pipeline::DeviceSource>> make_device_sources(const ave::daemon::DaemonConfig& cfg) {
  std::vector<std::unique_ptr<ave::pipeline::DeviceSource>> sources;
  if (cfg.sources.tcp.enabled) {
    ave::devices::TcpDeviceServerOptions o;
    o.bind_address = cfg.sources.tcp.bind;
    o.port = cfg.sources.tcp.port;
    if (cfg.sources.tcp.token_file) o.required_token = read_token_file(*cfg.sources.tcp.token_file);
    sources.push_back(std::make_unique<TcpPhoneSource>(o));
  }
  return sources;
}

} // namespace aved
