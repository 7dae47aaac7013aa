// `ave log info` and `ave log recover`.
#include "log_command.hpp"

#include "commands.hpp"

#include "ave/base/core/json_text.hpp"
#include "ave/base/core/terminal_text.hpp"
#include "ingest/recording/mcap_reader.hpp"
#include "ingest/recording/recover.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <memory>
#include <set>
#include <string>

namespace ave::app::cli {
namespace {

struct InfoArgs {
  std::string log;
  bool json = false;
};

struct RecoverArgs {
  std::string log;
  std::string out;
  std::string compression;
  bool json = false;
};

nlohmann::json info_json(const ingest::recording::McapSummary& s, bool from_summary) {
  nlohmann::json channels = nlohmann::json::array();
  for (const auto& [id, c] : s.channels) {
    const auto schema = s.schemas.find(c.schema_id);
    const auto count = s.statistics.channel_message_counts.find(id);
    channels.push_back({{"id", id},
                        {"topic", c.topic},
                        {"message_encoding", c.message_encoding},
                        {"schema", schema == s.schemas.end() ? "" : schema->second.name},
                        {"schema_encoding", schema == s.schemas.end() ? "" : schema->second.encoding},
                        {"messages", count == s.statistics.channel_message_counts.end() ? 0 : count->second},
                        {"metadata", c.metadata}});
  }
  std::set<std::string> compressions;
  std::uint64_t compressed = 0, uncompressed = 0;
  for (const auto& c : s.chunks) {
    compressions.insert(c.compression.empty() ? "none" : c.compression);
    compressed += c.compressed_size;
    uncompressed += c.uncompressed_size;
  }
  const auto& st = s.statistics;
  nlohmann::json j = {
      {"file_bytes", s.file_bytes},
      {"library", s.header.library},
      {"profile", s.header.profile},
      {"summary_intact", s.summary_intact},
      {"read_from", from_summary ? "summary" : "linear scan"},
      {"messages", st.message_count},
      {"start_time_ns", st.message_start_time},
      {"end_time_ns", st.message_end_time},
      {"duration_s", st.message_count == 0 ? 0.0 : static_cast<double>(st.message_end_time - st.message_start_time) * 1e-9},
      {"chunks", s.chunks.size()},
      {"compression", compressions},
      {"chunk_bytes_compressed", compressed},
      {"chunk_bytes_uncompressed", uncompressed},
      {"metadata_records", s.metadata_indexes.size()},
      {"channels", channels}};
  if (!s.summary_intact) j["summary_problem"] = s.summary_problem;
  if (s.truncation)
    j["truncated"] = {{"valid_bytes", s.truncation->valid_bytes}, {"reason", s.truncation->reason}};
  return j;
}

void print_info(const nlohmann::json& j) {
  // The log's own strings (library, topics, schemas) may carry terminal escapes: printed safe.
  const auto text = [](const nlohmann::json& v) { return base::core::terminal_safe(v.get<std::string>()); };
  std::printf("log:         %s bytes, written by \"%s\"\n", std::to_string(j["file_bytes"].get<std::uint64_t>()).c_str(),
              text(j["library"]).c_str());
  if (j["summary_intact"].get<bool>())
    std::printf("summary:     intact\n");
  else
    std::printf("summary:     MISSING (%s); figures from a linear scan\n", text(j["summary_problem"]).c_str());
  if (j.contains("truncated"))
    std::printf("truncated:   at byte %s: %s (ave log recover salvages the rest)\n",
                std::to_string(j["truncated"]["valid_bytes"].get<std::uint64_t>()).c_str(),
                text(j["truncated"]["reason"]).c_str());
  std::printf("messages:    %s\n", std::to_string(j["messages"].get<std::uint64_t>()).c_str());
  std::printf("time range:  %s .. %s ns (%.3f s)\n", std::to_string(j["start_time_ns"].get<std::uint64_t>()).c_str(),
              std::to_string(j["end_time_ns"].get<std::uint64_t>()).c_str(), j["duration_s"].get<double>());
  std::string comp;
  for (const auto& c : j["compression"]) comp += (comp.empty() ? "" : ", ") + c.get<std::string>();
  std::printf("chunks:      %s (%s), %s bytes stored, %s uncompressed\n",
              std::to_string(j["chunks"].get<std::size_t>()).c_str(), comp.empty() ? "-" : comp.c_str(),
              std::to_string(j["chunk_bytes_compressed"].get<std::uint64_t>()).c_str(),
              std::to_string(j["chunk_bytes_uncompressed"].get<std::uint64_t>()).c_str());
  std::printf("channels:\n");
  for (const auto& c : j["channels"])
    std::printf("  %-4s %-40s %10s  %s (%s)\n", std::to_string(c["id"].get<int>()).c_str(),
                text(c["topic"]).c_str(), std::to_string(c["messages"].get<std::uint64_t>()).c_str(), text(c["schema"]).c_str(),
                text(c["message_encoding"]).c_str());
}

void run_info(const InfoArgs& args) {
  ingest::recording::McapReaderOptions o;
  o.tolerate_truncation = true;
  ingest::recording::McapReader reader(args.log, o);
  const bool from_summary = reader.summary().summary_intact;
  const ingest::recording::McapSummary s = from_summary ? reader.summary() : reader.scan();
  const nlohmann::json j = info_json(s, from_summary);
  if (args.json) std::puts(ave::base::core::json_text(j, 2).c_str());
  else print_info(j);
}

void run_recover(const RecoverArgs& args) {
  ingest::recording::RecoverOptions o;
  if (!args.compression.empty()) {
    const auto c = ingest::recording::parse_compression(args.compression);
    if (!c) {
      spdlog::error("unknown compression \"{}\" (none, zstd, lz4)", args.compression);
      throw CommandExit{base::core::ExitCode::usage};
    }
    o.compression = *c;
  }
  const ingest::recording::RecoveryReport r = ingest::recording::recover(args.log, args.out, o);
  if (args.json) {
    std::puts(ave::base::core::json_text(r.to_json(), 2).c_str());
    return;
  }
  std::printf("kept:  %s messages in %s chunks (+%s loose records), %s bytes of the input\n",
              std::to_string(r.messages_kept).c_str(), std::to_string(r.chunks_kept).c_str(),
              std::to_string(r.loose_records_kept).c_str(), std::to_string(r.bytes_kept).c_str());
  std::printf("cut:   %s bytes in %s chunks, at least %s messages\n", std::to_string(r.bytes_cut).c_str(),
              std::to_string(r.chunks_cut).c_str(), std::to_string(r.messages_cut).c_str());
  for (const auto& c : r.cuts)
    std::printf("  at byte %s, %s bytes: %s\n", std::to_string(c.offset).c_str(), std::to_string(c.bytes).c_str(),
                c.reason.c_str());
  std::printf("wrote: %s (%s bytes, complete with summary)\n", args.out.c_str(), std::to_string(r.output_bytes).c_str());
}

} // namespace

void register_log_commands(CLI::App& app) {
  CLI::App* log_cmd = app.add_subcommand("log", "MCAP replay logs: inspect, recover");
  log_cmd->require_subcommand(1);

  auto ia = std::make_shared<InfoArgs>();
  CLI::App* info = log_cmd->add_subcommand(
      "info", "Channels, message counts, time range, chunks, compression, and whether the summary is intact");
  info->add_option("log", ia->log, "The MCAP log")->required();
  info->add_flag("--json", ia->json, "Print as JSON on stdout");
  info->callback([ia] { run_info(*ia); });

  auto ra = std::make_shared<RecoverArgs>();
  CLI::App* rec = log_cmd->add_subcommand(
      "recover", "Salvage a log cut short (crash, kill -9, full disk): every complete, CRC-valid chunk into a new, "
                 "complete file");
  rec->add_option("log", ra->log, "The damaged MCAP log (left unchanged)")->required();
  rec->add_option("--out", ra->out, "The recovered log to write")->required();
  rec->add_option("--compression", ra->compression, "none, zstd or lz4 (default: the input's)");
  rec->add_flag("--json", ra->json, "Print the report as JSON on stdout");
  rec->callback([ra] { run_recover(*ra); });
}

} // namespace ave::app::cli
