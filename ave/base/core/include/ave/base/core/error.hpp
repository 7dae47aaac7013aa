#pragma once
#include <filesystem>
#include <stdexcept>
#include <string>

namespace ave::base::core {

// An input (file, device, record) that AVE cannot use. The message always names the input.
class InputError : public std::runtime_error {
public:
  InputError(std::string input, const std::string& what);
  const std::string& input() const noexcept { return input_; }

private:
  std::string input_;
};

// An output that could not be written whole (disk full, permission, path missing).
class OutputError : public std::runtime_error {
public:
  OutputError(std::string output, const std::string& what);
  const std::string& output() const noexcept { return output_; }

private:
  std::string output_;
};

// Process exit codes of every AVE program; documented in README.md.
enum class ExitCode : int {
  ok = 0,
  failure = 1,       // an unexpected internal error
  usage = 2,         // bad command line
  bad_input = 3,     // an input could not be read or is invalid
  output_failed = 4, // an output could not be written
};

} // namespace ave::base::core
