#pragma once
// JSON text for output and storage. Input from devices and files (EXIF strings, file names on
// Linux) need not be UTF-8, and nlohmann::json throws on invalid UTF-8 when serialising: every
// place AVE writes JSON goes through here, so a stray byte becomes U+FFFD instead of an error.
#include <nlohmann/json.hpp>

#include <string>

namespace ave::base::core {

inline std::string json_text(const nlohmann::json& j, int indent = -1) {
  return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

} // namespace ave::base::core
