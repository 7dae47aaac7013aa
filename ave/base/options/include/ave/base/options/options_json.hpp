#pragma once
// The JSON form of a visited options struct (options.hpp): one member per key, a nested struct's
// keys ("clock.window_ns") as a nested object ({"clock": {"window_ns": ...}}), numbers as JSON
// numbers, booleans, enums and text as strings. Include it only where JSON is written or read:
// it brings nlohmann/json.
#include "ave/base/options/options.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace ave::base::options {

nlohmann::json to_json(const Fields& fields);

// What a JSON value is, as error messages say it: "null", "a boolean", "a number", "a string",
// "an array", "an object".
std::string json_type(const nlohmann::json& j);

// Sets the fields `j` names; keys it leaves out keep their value. Throws
// ave::base::core::InputError naming `source` and the key's path ("<path>.<key>: ...", `path`
// being where `j` sits in a larger document, "" for none) for a key the fields do not have (with
// the closest one), a value of the wrong JSON type, an integer that is not whole or out of the
// type's range, or a number outside the field's range.
//
// `reading.base_dir`: what relative paths are resolved against (none when empty);
// `reading.elsewhere`: keys of `j` itself that another reader takes (skipped here).
struct JsonReading {
  std::filesystem::path base_dir;
  std::vector<std::string> elsewhere;
};
void from_json(Fields& fields, const nlohmann::json& j, const std::string& source, const std::string& path = "",
               const JsonReading& reading = {});

template <class Options>
nlohmann::json to_json(const Options& o) {
  return with_fields(o, [](const Fields& f) { return to_json(f); });
}

} // namespace ave::base::options
