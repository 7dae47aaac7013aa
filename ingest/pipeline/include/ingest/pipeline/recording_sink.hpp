#pragma once
// The pipeline's recorder: every message into the replay log (ave/recording's DeviceLogWriter).
// A log that cannot be written (disk full) must not stop the live run: the error is logged, the
// log is closed as far as it can be (what it holds stays readable up to its last chunk), messages
// are counted as not recorded, and the store and the publish stream go on. About once a second of
// message host time a new log is tried beside it (`<stem>.1.mcap`, `.2`, ...), with the same
// session description; once one opens, recording resumes there, and the log says so.
#include "ingest/pipeline/pipeline_core.hpp"
#include "ingest/pipeline/session_description.hpp"
#include "ingest/recording/device_log.hpp"

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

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
  std::uint64_t failed() const { return failed_; }   // messages not recorded
  std::uint64_t resumed() const { return resumed_; } // new logs opened after a failure
  const std::filesystem::path& path() const { return path_; }          // the first log
  const std::vector<std::filesystem::path>& paths() const { return paths_; }  // every log, in order

private:
  void fail(const std::string& doing, const std::exception& e);
  void try_resume(std::int64_t host_ns);

  std::filesystem::path path_;
  SessionDescription session_;
  ingest::recording::DeviceLogOptions options_;
  std::unique_ptr<ingest::recording::DeviceLogWriter> writer_ = std::make_unique<ingest::recording::DeviceLogWriter>();
  std::vector<std::filesystem::path> paths_;
  bool broken_ = false;
  std::int64_t next_try_host_ns_ = 0;
  std::uint64_t recorded_ = 0;
  std::uint64_t failed_ = 0;
  std::uint64_t resumed_ = 0;
  std::uint64_t failed_since_break_ = 0;
};

} // namespace ave::ingest::pipeline
