#pragma once
// IPv4 and IPv6 address literals as the listeners take them (the device server, the publisher)
// and the configuration checks them: one parser, one loopback rule, one way to print a peer.
#include <sys/socket.h>

#include <cstdint>
#include <optional>
#include <string>

namespace ave::base::core {

// An address literal with a port, ready for bind() or connect().
struct IpEndpoint {
  sockaddr_storage storage{};
  socklen_t length = 0;
  int family() const { return storage.ss_family; }  // AF_INET or AF_INET6
};

// nullopt when `literal` is not an IPv4 or IPv6 address literal (host names are not resolved).
std::optional<IpEndpoint> parse_ip_endpoint(const std::string& literal, std::uint16_t port);

// 127.0.0.0/8, ::1 or ::ffff:127.x.y.z; false for anything else (AF_UNIX included).
bool is_loopback(const sockaddr_storage& address);
// The same for a literal; false when it does not parse.
bool is_loopback_literal(const std::string& literal);

// "a.b.c.d:port" or "[v6]:port"; "" for a family that is neither.
std::string endpoint_text(const sockaddr_storage& address);

} // namespace ave::base::core
