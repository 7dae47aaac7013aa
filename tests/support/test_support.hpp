#pragma once
// Helpers every AVE test may use: where the real data (../shared) is, where the built
// programs are, a scratch directory per test, and running a program to capture its output.
#include <gtest/gtest.h>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace ave::test {

// ../shared (or $AVE_SHARED_DIR), if present.
std::optional<std::filesystem::path> shared_dir();

// The path of a file under ../shared, or nullopt when ../shared or the file is absent.
std::optional<std::filesystem::path> shared_file(const std::string& relative);

// The project's source root and the CMake build root.
std::filesystem::path source_dir();
std::filesystem::path binary_dir();

// A fresh empty directory, removed when the object goes out of scope.
class ScratchDir {
public:
  ScratchDir();
  ~ScratchDir();
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

private:
  std::filesystem::path path_;
};

struct ProcessResult {
  int exit_code = -1;  // the exit status; 128+N when killed by signal N
  std::string out;     // standard output
  std::string err;     // standard error
};

// Runs `argv` (argv[0] is looked up in PATH if it holds no '/'), waits, and captures both streams.
ProcessResult run_process(const std::vector<std::string>& argv);

// True when `program` is found in PATH.
bool program_available(const std::string& program);

} // namespace ave::test

// Skips the current test, with the reason, when a file under ../shared is missing.
#define AVE_REQUIRE_SHARED_FILE(var, relative)                                              \
  const auto var##_opt = ::ave::test::shared_file(relative);                                \
  if (!var##_opt) GTEST_SKIP() << "../shared/" << (relative) << " is absent (set AVE_SHARED_DIR)"; \
  const std::filesystem::path var = *var##_opt
