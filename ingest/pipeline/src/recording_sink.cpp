#include "ingest/pipeline/recording_sink.hpp"

#include "ave/base/core/error.hpp"

#include <spdlog/spdlog.h>

namespace ave::ingest::pipeline {

LogRecorder::LogRecorder(const std::filesystem::path& path, const SessionDescription& session, ingest::recording::DeviceLogOptions options)
    : path_(path) {
  writer_.open(path, std::move(options));
  writer_.add_metadata(session_metadata_name, to_metadata(session));
  spdlog::info("recording to {}", path.string());
}

LogRecorder::~LogRecorder() {
  try {
    close();
  } catch (const std::exception& e) {
    spdlog::error("recording {}: closing failed: {}", path_.string(), e.what());
  }
}

void LogRecorder::record(const base::core::DeviceMessage& message) {
  try {
    writer_.write(message);
    ++recorded_;
  } catch (const std::exception& e) {
    if (failed_++ == 0) spdlog::error("recording {}: {} (further failures are counted, not logged)", path_.string(), e.what());
  }
}

void LogRecorder::flush() {
  try {
    writer_.flush();
  } catch (const std::exception& e) {
    ++failed_;
    spdlog::error("recording {}: flush failed: {}", path_.string(), e.what());
  }
}

void LogRecorder::close() {
  if (writer_.is_open()) writer_.close();
}

} // namespace ave::ingest::pipeline
