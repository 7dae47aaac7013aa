#pragma once
// Shared by the recording tests: sample messages, file helpers, and the @mcap/core validator.
#include "ingest/recording/mcap_reader.hpp"
#include "ingest/recording/mcap_writer.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace ave::ingest::recording::test {

std::vector<std::uint8_t> read_bytes(const std::filesystem::path& p);
void write_bytes(const std::filesystem::path& p, const std::vector<std::uint8_t>& bytes);

// A small deterministic log: `n` messages on 3 channels (one without schema), varied sizes.
struct Written {
  std::vector<Message> messages;  // as written, in order
};
Written write_sample(const std::filesystem::path& p, const McapWriterOptions& o, int n);

std::vector<Message> read_all(const std::filesystem::path& p, McapReaderOptions o = {});

// Runs tools/mcap-validate/validate.mjs; nullopt with `skip` set when node or node_modules is absent.
struct Validation {
  int exit_code = -1;
  nlohmann::json result;
  std::string raw;
};
// Names parameterised tests "none", "zstd", "lz4".
std::string compression_test_name(const ::testing::TestParamInfo<Compression>& info);

std::optional<Validation> validate_with_mcap_core(const std::filesystem::path& file, std::string& skip);

} // namespace ave::ingest::recording::test
