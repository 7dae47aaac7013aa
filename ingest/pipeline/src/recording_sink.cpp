#include "ingest/pipeline/recording_sink.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

namespace ave::ingest::pipeline {

namespace {
constexpr std::int64_t kRetryIntervalNs = 1'000'000'000;
}

LogRecorder::LogRecorder(const std::filesystem::path& path, const SessionDescription& session, ingest::recording::DeviceLogOptions options)
    : path_(path), session_(session), options_(options) {
  writer_->open(path, options_);
  writer_->add_metadata(session_metadata_name, to_metadata(session_));
  paths_.push_back(path);
  spdlog::info("recording to {}", path.string());
}

LogRecorder::~LogRecorder() {
  try {
    close();
  } catch (const std::exception& e) {
    spdlog::error("recording {}: closing failed: {}", paths_.back().string(), e.what());
  }
}

void LogRecorder::fail(const std::string& doing, const std::exception& e) {
  broken_ = true;
  failed_since_break_ = 0;
  spdlog::error("recording {}: {} failed: {}; the store goes on, a new recording is tried every second", paths_.back().string(),
                doing, e.what());
  try {
    writer_->close();  // keeps what reached the file readable (the footer, if there is room for it)
  } catch (const std::exception& close_error) {
    spdlog::warn("recording {}: closing after the failure: {}", paths_.back().string(), close_error.what());
  }
}

void LogRecorder::try_resume(std::int64_t host_ns) {
  if (host_ns < next_try_host_ns_) return;
  next_try_host_ns_ = host_ns + kRetryIntervalNs;
  const auto next = path_.parent_path() / fmt::format("{}.{}{}", path_.stem().string(), paths_.size(), path_.extension().string());
  try {
    auto fresh = std::make_unique<ingest::recording::DeviceLogWriter>();
    fresh->open(next, options_);
    fresh->add_metadata(session_metadata_name, to_metadata(session_));
    fresh->flush();  // proves there is room again
    writer_ = std::move(fresh);
  } catch (const std::exception& e) {
    spdlog::debug("recording: {} cannot be opened yet: {}", next.string(), e.what());
    return;
  }
  paths_.push_back(next);
  broken_ = false;
  ++resumed_;
  spdlog::warn("recording resumed in {} ({} messages were not recorded meanwhile)", next.string(), failed_since_break_);
}

void LogRecorder::record(const base::core::DeviceMessage& message) {
  if (broken_) try_resume(base::core::host_time_ns(message.payload));
  if (broken_) {
    ++failed_;
    ++failed_since_break_;
    return;
  }
  try {
    writer_->write(message);
    ++recorded_;
  } catch (const base::core::OutputError& e) {
    ++failed_;
    fail("writing", e);
  } catch (const std::exception& e) {
    ++failed_;  // this message only (an id it cannot hold): the log is fine
    if (failed_ <= 3) spdlog::warn("recording {}: a message of device {} not recorded: {}", paths_.back().string(),
                                   message.device.substr(0, 64), e.what());
  }
}

void LogRecorder::flush() {
  if (broken_) return;
  try {
    writer_->flush();
  } catch (const std::exception& e) {
    fail("flushing", e);
  }
}

void LogRecorder::close() {
  if (writer_->is_open()) writer_->close();
}

} // namespace ave::ingest::pipeline
