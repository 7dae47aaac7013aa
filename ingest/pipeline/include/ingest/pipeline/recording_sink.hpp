#pragma once
// The pipeline's recorder: every message into the replay log (ave/recording's DeviceLogWriter).
// A log that cannot be written (disk full) must not stop the live run: the error is logged once,
// counted per message, and the store and the publish stream go on.
#include "ingest/pipeline/pipeline_core.hpp"
#include "ingest/pipeline/session_description.hpp"
#include "ingest/recording/device_log.hpp"

#include <cstdint>
#include <filesystem>

namespace ave::ingest::pipeline {

class LogRecorder final : public MessageRecorder {
public:
  // Creates the log and writes the session description first. Throws ave::base::core::OutputError.
  LogRecorder(const std::filesystem::path& path, const SessionDescription& session, ingest::recording::DeviceLogOptions options = {});
  ~LogRecorder() override;
  void record(const base::core::DeviceMessage& message) override;
  void flush() override;
  void close();
  std::uint64_t recorded() const { return recorded_; }
  std::uint64_t failed() const { return failed_; }
  const std::filesystem::path& path() const { return path_; }

private:
  std::filesystem::path path_;
  ingest::recording::DeviceLogWriter writer_;
  std::uint64_t recorded_ = 0;
  std::uint64_t failed_ = 0;
};

} // namespace ave::ingest::pipeline
