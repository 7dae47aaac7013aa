// `ave ingest photos` and `ave db info|check`.
#include "ave/base/core/json_text.hpp"
#include "store_command.hpp"

#include "commands.hpp"

#include "ave/base/core/error.hpp"
#include "ingest/store/photos/photo_ingest.hpp"
#include "ingest/store/store.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <memory>
#include <string>
#include <vector>

namespace ave::app::cli {
namespace {

struct IngestPhotosArgs {
  std::vector<std::string> inputs;
  std::string db;
  std::string label;
  std::size_t progress_every = 100;
  bool json = false;
};

struct DbArgs {
  std::string db;
  bool json = false;
  bool verify = false;
};

std::string utc_text(std::int64_t utc_ns) {
  const std::time_t secs = static_cast<std::time_t>(utc_ns / 1'000'000'000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

void run_ingest_photos(const IngestPhotosArgs& args) {
  std::vector<std::filesystem::path> inputs(args.inputs.begin(), args.inputs.end());
  const ingest::store::photos::PhotoListing listing = ingest::store::photos::list_photo_files(inputs);
  for (const auto& [input, why] : listing.errors) spdlog::error("{}: {}", input, why);
  spdlog::info("{} photo files to ingest into {}", listing.files.size(), args.db);

  ingest::store::Store store = ingest::store::Store::open(args.db);
  const auto t0 = std::chrono::steady_clock::now();
  const auto on_item = [&](const ingest::store::photos::PhotoItemResult& item, std::size_t index, std::size_t total) {
    if (item.outcome == ingest::store::photos::PhotoOutcome::failed) spdlog::error("{}", item.error);
    else if (item.outcome == ingest::store::photos::PhotoOutcome::already_present)
      spdlog::debug("{}: already present (frame {})", item.file.string(), item.frame_id);
    for (const auto& w : item.warnings) spdlog::warn("{}: {}", item.file.string(), w);
    const std::size_t done = index + 1;
    if (args.progress_every > 0 && (done % args.progress_every == 0 || done == total)) {
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      spdlog::info("{}/{} photos ({:.0f}%), {:.1f} s", done, total, 100.0 * static_cast<double>(done) / static_cast<double>(total), s);
    }
  };
  ingest::store::photos::PhotoIngestOptions options;
  options.session_label = args.label;
  ingest::store::photos::PhotoIngestSummary summary = ingest::store::photos::ingest_photos(store, listing.files, options, on_item);
  for (const auto& [input, why] : listing.errors) {
    ++summary.failed;
    summary.errors.emplace_back(input, why);
  }

  spdlog::info("session {}: {} files, {} stored, {} already present, {} failed, {} with GPS, {} metadata warnings",
               summary.session_id, summary.files, summary.stored, summary.already_present, summary.failed,
               summary.with_gps, summary.warnings);
  if (args.json) std::puts(ave::base::core::json_text(summary.to_json(), 2).c_str());
  if (summary.fatal_error) {
    spdlog::error("stopped: {}; everything reported before is stored whole", *summary.fatal_error);
    throw CommandExit{base::core::ExitCode::output_failed};
  }
  if (summary.failed > 0) {
    spdlog::error("{} of {} inputs could not be ingested", summary.failed, summary.files + listing.errors.size());
    throw CommandExit{base::core::ExitCode::bad_input};
  }
}

void print_info(const ingest::store::StoreInfo& info) {
  std::printf("database:        %s\n", info.database.c_str());
  std::printf("schema version:  %d\n", info.schema_version);
  std::printf("rows:\n");
  for (const auto& c : info.counts) std::printf("  %-14s %lld\n", c.table.c_str(), static_cast<long long>(c.rows));
  std::printf("sessions:\n");
  for (const auto& s : info.sessions) {
    std::string range = "no UTC frame times";
    if (s.first_frame_utc_ns && s.last_frame_utc_ns)
      range = utc_text(*s.first_frame_utc_ns) + std::string(" .. ") + utc_text(*s.last_frame_utc_ns);
    std::printf("  %lld %s \"%s\" started %s%s, %lld frames, %s\n", static_cast<long long>(s.id), s.kind.c_str(),
                s.label.c_str(), utc_text(s.started_utc_ns).c_str(), s.ended_utc_ns ? "" : " (not ended)",
                static_cast<long long>(s.frames), range.c_str());
  }
  std::printf("images:          %lld files, %lld bytes, %lld orphans, %lld temporary, %lld missing%s\n",
              static_cast<long long>(info.image_files), static_cast<long long>(info.image_bytes),
              static_cast<long long>(info.orphan_images), static_cast<long long>(info.temp_files),
              static_cast<long long>(info.missing_images),
              fmt::format(", {} corrupt", info.corrupt_images).c_str());
  std::printf("integrity_check: %s\n", info.integrity_check.c_str());
  std::printf("foreign keys:    %lld violations\n", static_cast<long long>(info.foreign_key_violations));
  std::printf("status:          %s\n", info.ok() ? "ok" : "PROBLEMS");
}

void run_db(const DbArgs& args, bool check) {
  ingest::store::OpenOptions options;
  options.mode = ingest::store::OpenMode::read_only;
  const ingest::store::Store store = ingest::store::Store::open(args.db, options);
  const ingest::store::StoreInfo info = store.info(check || args.verify);
  if (args.json) std::puts(ave::base::core::json_text(info.to_json(), 2).c_str());
  else print_info(info);
  if (check && !info.ok()) throw CommandExit{base::core::ExitCode::bad_input};
}

} // namespace

void register_store_commands(CLI::App& app) {
  CLI::App* ingest_cmd = app.add_subcommand("ingest", "Bring data into the AVE store");
  ingest_cmd->require_subcommand(1);
  auto ia = std::make_shared<IngestPhotosArgs>();
  CLI::App* photos = ingest_cmd->add_subcommand(
      "photos", "Ingest photos (EXIF/XMP to frames, intrinsics and GPS poses); directories are searched recursively "
                "for jpg, jpeg, heic, heif, png, tif, tiff");
  photos->add_option("inputs", ia->inputs, "Photo files and directories")->required()->expected(1, -1);
  photos->add_option("--db", ia->db, "AVE store (SQLite); created if absent, images go to <db>.images/")->required();
  photos->add_option("--label", ia->label, "A label for the session");
  photos->add_option("--progress-every", ia->progress_every, "Log progress every N files (0: never)")->capture_default_str();
  photos->add_flag("--json", ia->json, "Print the summary as JSON on stdout");
  photos->callback([ia] { run_ingest_photos(*ia); });

  CLI::App* db_cmd = app.add_subcommand("db", "Inspect the AVE store");
  db_cmd->require_subcommand(1);
  auto da = std::make_shared<DbArgs>();
  CLI::App* info = db_cmd->add_subcommand(
      "info", "Schema version, rows per table, sessions, image store size and orphans, integrity check");
  info->add_option("--db", da->db, "AVE store (SQLite)")->required();
  info->add_flag("--json", da->json, "Print as JSON on stdout");
  info->add_flag("--verify", da->verify, "Also re-hash every image file");
  info->callback([da] { run_db(*da, false); });
  auto ca = std::make_shared<DbArgs>();
  CLI::App* check = db_cmd->add_subcommand(
      "check", "Like info --verify; exit code 3 when the database or an image is damaged or missing");
  check->add_option("--db", ca->db, "AVE store (SQLite)")->required();
  check->add_flag("--json", ca->json, "Print as JSON on stdout");
  check->callback([ca] { run_db(*ca, true); });
}

} // namespace ave::app::cli
