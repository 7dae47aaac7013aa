// libFuzzer target: arbitrary text as aved's configuration file (ingest/config, docs/CONFIG.md).
// Only InputError may come out; a configuration that parses prints (to_json) a file that parses
// back to an equal configuration.
#include "ave/base/core/error.hpp"
#include "ingest/config/config.hpp"

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace config = ave::ingest::config;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const config::DaemonConfig c = config::parse_daemon_config_text(text, "fuzz.json", "/etc/aved");
    const config::DaemonConfig back = config::parse_daemon_config_text(c.to_json(), "printed.json", "/etc/aved");
    if (!(back == c)) std::abort();
  } catch (const ave::base::core::InputError&) {
  }
  return 0;
}
