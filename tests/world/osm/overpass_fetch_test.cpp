// fetch_overpass against a one-shot HTTP server on the loopback interface: the request it sends,
// and the errors it raises, without any network beyond this machine.
#include "ave/world/osm/osm_reader.hpp"

#include "ave/base/core/error.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <future>
#include <stdexcept>
#include <string>
#include <thread>

namespace ave::world {
namespace {

using ::testing::HasSubstr;

class FileDescriptor {
public:
  explicit FileDescriptor(int fd = -1) : fd_(fd) {}
  ~FileDescriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;
  int get() const { return fd_; }

private:
  int fd_;
};

// Listens on 127.0.0.1 (a free port), serves one request with `status` and `body` (or never
// answers when `answer` is false), and hands back the raw request it received.
class OneShotServer {
public:
  OneShotServer(int status, std::string body, bool answer = true) : listener_(::socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    addr.sin_port = 0;
    if (listener_.get() < 0 || ::bind(listener_.get(), reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 ||
        ::listen(listener_.get(), 1) != 0)
      throw std::runtime_error("cannot listen on 127.0.0.1");
    socklen_t len = sizeof(addr);
    ::getsockname(listener_.get(), reinterpret_cast<sockaddr*>(&addr), &len);
    port_ = ntohs(addr.sin_port);
    request_ = std::async(std::launch::async, [this, status, body = std::move(body), answer] {
      return serve(status, body, answer);
    });
  }

  ~OneShotServer() {
    // Unblocks accept() when the client never connected, so the server thread always ends.
    ::shutdown(listener_.get(), SHUT_RDWR);
    if (request_.valid()) request_.wait();
  }
  OneShotServer(const OneShotServer&) = delete;
  OneShotServer& operator=(const OneShotServer&) = delete;

  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_) + "/api/interpreter"; }
  std::string request() { return request_.get(); }

private:
  std::string serve(int status, const std::string& body, bool answer) {
    const FileDescriptor client{::accept(listener_.get(), nullptr, nullptr)};
    if (client.get() < 0) return {};
    std::string request;
    std::array<char, 4096> chunk{};
    std::size_t wanted = std::string::npos;
    while (wanted == std::string::npos || request.size() < wanted) {
      const ssize_t n = ::recv(client.get(), chunk.data(), chunk.size(), 0);
      if (n <= 0) break;
      request.append(chunk.data(), static_cast<std::size_t>(n));
      const auto header_end = request.find("\r\n\r\n");
      if (header_end != std::string::npos && wanted == std::string::npos) {
        const auto cl = request.find("Content-Length: ");
        const std::size_t length = cl == std::string::npos ? 0 : std::stoul(request.substr(cl + 16));
        wanted = header_end + 4 + length;
      }
    }
    if (!answer) {
      // Hold the connection open without a reply until the client gives up.
      while (::recv(client.get(), chunk.data(), chunk.size(), 0) > 0) {
      }
      return request;
    }
    const std::string response = "HTTP/1.1 " + std::to_string(status) + " Whatever\r\nContent-Type: application/json\r\n" +
                                 "Content-Length: " + std::to_string(body.size()) + "\r\nConnection: close\r\n\r\n" + body;
    ::send(client.get(), response.data(), response.size(), MSG_NOSIGNAL);
    return request;
  }

  FileDescriptor listener_;
  int port_ = 0;
  std::future<std::string> request_;
};

TEST(OverpassFetch, PostsTheQueryAndReturnsTheBody) {
  const std::string body = R"({"version": 0.6, "elements": []})";
  OneShotServer server{200, body};
  const std::string query = osm::overpass_query_for_buildings(osm::GeoBounds{7.42, 43.73, 7.43, 43.74});
  EXPECT_EQ(osm::fetch_overpass(server.url(), query, 10.0), body);
  const std::string request = server.request();
  EXPECT_THAT(request, HasSubstr("POST /api/interpreter HTTP/1.1"));
  EXPECT_THAT(request, HasSubstr("User-Agent: AVE/"));
  EXPECT_THAT(request, HasSubstr("Content-Type: application/x-www-form-urlencoded"));
  // The form field, URL-encoded: `[out:json]` -> %5Bout%3Ajson%5D, `"building"` -> %22building%22.
  EXPECT_THAT(request, HasSubstr("\r\n\r\ndata=%5Bout%3Ajson%5D"));
  EXPECT_THAT(request, HasSubstr("%22building%3Apart%22"));
}

TEST(OverpassFetch, HttpErrorNamesTheUrlAndStatus) {
  OneShotServer server{429, "rate_limited: too many requests"};
  try {
    (void)osm::fetch_overpass(server.url(), "[out:json];node(1);out;", 10.0);
    ADD_FAILURE() << "no InputError";
  } catch (const base::core::InputError& e) {
    EXPECT_EQ(e.input(), server.url());
    EXPECT_THAT(e.what(), HasSubstr("HTTP 429"));
    EXPECT_THAT(e.what(), HasSubstr("rate_limited"));
  }
  (void)server.request();
}

TEST(OverpassFetch, TimeoutIsAnInputError) {
  OneShotServer server{200, "", /*answer=*/false};
  const auto start = std::chrono::steady_clock::now();
  EXPECT_THROW((void)osm::fetch_overpass(server.url(), "[out:json];node(1);out;", 0.5), base::core::InputError);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
  (void)server.request();
}

TEST(OverpassFetch, RefusedConnectionIsAnInputError) {
  // A port that was free a moment ago and has nobody listening now.
  std::string url;
  {
    OneShotServer server{200, ""};
    url = server.url();
    // Wake the server so that it finishes; the port closes when `server` goes.
    try {
      (void)osm::fetch_overpass(url, "x", 5.0);
    } catch (const base::core::InputError&) {
    }
  }
  try {
    (void)osm::fetch_overpass(url, "x", 5.0);
    ADD_FAILURE() << "no InputError";
  } catch (const base::core::InputError& e) {
    EXPECT_EQ(e.input(), url);
    EXPECT_THAT(e.what(), HasSubstr("Overpass request failed"));
  }
  EXPECT_THROW((void)osm::fetch_overpass(url, "x", 0.0), std::invalid_argument);
}

} // namespace
} // namespace ave::world
