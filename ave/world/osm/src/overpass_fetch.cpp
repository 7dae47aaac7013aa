// The Overpass API client: the one place AVE talks to the network for OSM data, behind an
// explicit call, so builds and tests never depend on a server.
#include "ave/world/osm/osm_reader.hpp"

#include "ave/base/core/error.hpp"

#include <curl/curl.h>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>

namespace ave::world::osm {
namespace {

struct CurlEasyDeleter {
  void operator()(CURL* handle) const { curl_easy_cleanup(handle); }
};
struct CurlFreeDeleter {
  void operator()(char* text) const { curl_free(text); }
};
using CurlEasy = std::unique_ptr<CURL, CurlEasyDeleter>;
using CurlString = std::unique_ptr<char, CurlFreeDeleter>;

// curl_global_init must run once before any other libcurl call; a function-local static makes
// that happen exactly once, thread-safely, without a mutable global.
void ensure_curl_initialised() {
  static const CURLcode init = curl_global_init(CURL_GLOBAL_DEFAULT);
  if (init != CURLE_OK) throw std::runtime_error(std::string("curl_global_init: ") + curl_easy_strerror(init));
}

std::size_t append_body(char* data, std::size_t size, std::size_t count, void* user) {
  static_cast<std::string*>(user)->append(data, size * count);
  return size * count;
}

std::string body_excerpt(const std::string& body) {
  constexpr std::size_t kMaxChars = 300;
  std::string excerpt = body.substr(0, kMaxChars);
  for (char& c : excerpt) {
    if (c == '\n' || c == '\r' || c == '\t') c = ' ';
  }
  return body.size() > kMaxChars ? excerpt + "..." : excerpt;
}

} // namespace

std::string overpass_query_for_buildings(const GeoBounds& bbox, int server_timeout_s) {
  if (!bbox.valid()) throw std::invalid_argument("overpass_query_for_buildings: invalid bounding box");
  if (server_timeout_s < 1 || server_timeout_s > 3600)
    throw std::invalid_argument("overpass_query_for_buildings: server timeout must be 1..3600 s");
  // Overpass boxes are (south, west, north, east); 7 decimals is OSM's own precision (~1 cm).
  const std::string box =
      fmt::format("({:.7f},{:.7f},{:.7f},{:.7f})", bbox.south_deg, bbox.west_deg, bbox.north_deg, bbox.east_deg);
  return fmt::format(
      "[out:json][timeout:{0}];\n"
      "(\n"
      "  way[\"building\"]{1};\n"
      "  relation[\"building\"]{1};\n"
      "  way[\"building:part\"]{1};\n"
      "  relation[\"building:part\"]{1};\n"
      ");\n"
      "out body;\n"
      ">;\n"
      "out skel qt;\n",
      server_timeout_s, box);
}

std::string fetch_overpass(const std::string& endpoint_url, const std::string& query, double timeout_s) {
  if (!(timeout_s > 0.0) || !std::isfinite(timeout_s))
    throw std::invalid_argument("fetch_overpass: timeout_s must be positive and finite");
  ensure_curl_initialised();
  const CurlEasy curl{curl_easy_init()};
  if (!curl) throw base::core::InputError(endpoint_url, "cannot create a libcurl handle");

  const CurlString escaped{curl_easy_escape(curl.get(), query.c_str(), static_cast<int>(query.size()))};
  if (!escaped) throw base::core::InputError(endpoint_url, "cannot URL-encode the query");
  const std::string form = std::string("data=") + escaped.get();
  std::string body;
  std::array<char, CURL_ERROR_SIZE> error{};
  const auto timeout_ms = static_cast<long>(std::ceil(timeout_s * 1000.0));

  curl_easy_setopt(curl.get(), CURLOPT_URL, endpoint_url.c_str());
  curl_easy_setopt(curl.get(), CURLOPT_POSTFIELDS, form.c_str());
  curl_easy_setopt(curl.get(), CURLOPT_POSTFIELDSIZE_LARGE, static_cast<curl_off_t>(form.size()));
  curl_easy_setopt(curl.get(), CURLOPT_USERAGENT, "AVE/0.1 (augmented virtual environment; libcurl)");
  curl_easy_setopt(curl.get(), CURLOPT_TIMEOUT_MS, timeout_ms);
  curl_easy_setopt(curl.get(), CURLOPT_CONNECTTIMEOUT_MS, std::min(timeout_ms, 30'000L));
  curl_easy_setopt(curl.get(), CURLOPT_FOLLOWLOCATION, 1L);
  curl_easy_setopt(curl.get(), CURLOPT_MAXREDIRS, 5L);
  curl_easy_setopt(curl.get(), CURLOPT_ACCEPT_ENCODING, "");  // any encoding libcurl can decode
  curl_easy_setopt(curl.get(), CURLOPT_NOSIGNAL, 1L);           // timeouts without SIGALRM (threads)
  curl_easy_setopt(curl.get(), CURLOPT_ERRORBUFFER, error.data());
  curl_easy_setopt(curl.get(), CURLOPT_WRITEFUNCTION, &append_body);
  curl_easy_setopt(curl.get(), CURLOPT_WRITEDATA, &body);

  spdlog::info("{}: sending Overpass query ({} bytes, timeout {:.1f} s)", endpoint_url, query.size(), timeout_s);
  const CURLcode rc = curl_easy_perform(curl.get());
  if (rc != CURLE_OK) {
    const std::string detail = error[0] != '\0' ? std::string(error.data()) : curl_easy_strerror(rc);
    throw base::core::InputError(endpoint_url, "Overpass request failed: " + detail);
  }
  long status = 0;
  curl_easy_getinfo(curl.get(), CURLINFO_RESPONSE_CODE, &status);
  if (status != 200)
    throw base::core::InputError(endpoint_url, fmt::format("Overpass answered HTTP {}: {}", status, body_excerpt(body)));
  spdlog::info("{}: Overpass answered {} bytes", endpoint_url, body.size());
  return body;
}

} // namespace ave::world::osm
