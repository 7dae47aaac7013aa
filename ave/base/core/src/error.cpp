#include "ave/base/core/error.hpp"

#include <fmt/format.h>

#include <utility>

namespace ave::base::core {

InputError::InputError(std::string input, const std::string& what)
    : std::runtime_error(fmt::format("{}: {}", input, what)), input_(std::move(input)) {}

OutputError::OutputError(std::string output, const std::string& what)
    : std::runtime_error(fmt::format("{}: {}", output, what)), output_(std::move(output)) {}

} // namespace ave::base::core
