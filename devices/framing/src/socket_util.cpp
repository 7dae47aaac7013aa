#include "socket_util.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>

#include <algorithm>
#include <cstring>

namespace ave::devices::framing::detail {

bool parse_ip_endpoint(const std::string& address, std::uint16_t port, IpEndpoint& out) {
  out = IpEndpoint{};
  in_addr v4{};
  in6_addr v6{};
  if (inet_pton(AF_INET, address.c_str(), &v4) == 1) {
    sockaddr_in sa{};
    sa.sin_family = AF_INET;
    sa.sin_port = htons(port);
    sa.sin_addr = v4;
    std::memcpy(&out.storage, &sa, sizeof sa);
    out.length = sizeof sa;
    out.family = AF_INET;
    out.loopback = (ntohl(v4.s_addr) >> 24) == 127;
    return true;
  }
  if (inet_pton(AF_INET6, address.c_str(), &v6) == 1) {
    sockaddr_in6 sa{};
    sa.sin6_family = AF_INET6;
    sa.sin6_port = htons(port);
    sa.sin6_addr = v6;
    std::memcpy(&out.storage, &sa, sizeof sa);
    out.length = sizeof sa;
    out.family = AF_INET6;
    const bool mapped = std::all_of(v6.s6_addr, v6.s6_addr + 10, [](std::uint8_t b) { return b == 0; }) && v6.s6_addr[10] == 0xff &&
                        v6.s6_addr[11] == 0xff;
    out.loopback = IN6_IS_ADDR_LOOPBACK(&v6) || (mapped && v6.s6_addr[12] == 127);
    return true;
  }
  return false;
}

std::string endpoint_text(const sockaddr_storage& address) {
  char ip[INET6_ADDRSTRLEN] = {};
  if (address.ss_family == AF_INET6) {
    sockaddr_in6 sa{};
    std::memcpy(&sa, &address, sizeof sa);
    ::inet_ntop(AF_INET6, &sa.sin6_addr, ip, sizeof ip);
    return "[" + std::string(ip) + "]:" + std::to_string(ntohs(sa.sin6_port));
  }
  sockaddr_in sa{};
  std::memcpy(&sa, &address, sizeof sa);
  ::inet_ntop(AF_INET, &sa.sin_addr, ip, sizeof ip);
  return std::string(ip) + ":" + std::to_string(ntohs(sa.sin_port));
}

} // namespace ave::devices::framing::detail
