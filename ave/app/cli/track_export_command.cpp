// `ave track export`.
#include "track_export_command.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/geo/geoid.hpp"
#include "ingest/store/store.hpp"
#include "ingest/track_export/cot.hpp"
#include "ingest/track_export/geojson.hpp"
#include "ingest/track_export/track_export.hpp"

#include <spdlog/spdlog.h>

#include <memory>
#include <optional>
#include <string>

namespace ave::app::cli {
namespace {

struct TrackExportArgs {
  std::string db, format, out, from, to, geoid;
  std::optional<std::int64_t> session;
  bool history = false;
  double stale_s = 60.0;
};

void run_track_export(const TrackExportArgs& args) {
  ingest::track_export::LoadOptions load;
  load.session_id = args.session;
  if (!args.from.empty()) load.from_utc_ns = ingest::track_export::parse_iso8601_utc_ns(args.from);
  if (!args.to.empty()) load.to_utc_ns = ingest::track_export::parse_iso8601_utc_ns(args.to);

  ingest::store::OpenOptions open;
  open.mode = ingest::store::OpenMode::read_only;
  const ingest::store::Store store = ingest::store::Store::open(args.db, open);
  ingest::track_export::LoadReport report;
  const ingest::track_export::ExportData data = ingest::track_export::load_tracks(store, load, &report);
  spdlog::info("{}: {} of {} tracks, {} points to export ({} outside the time range, {} without UTC time)", args.db,
               report.tracks_kept, report.tracks_read, report.points_kept, report.points_outside_range,
               report.points_without_utc);

  // CoT and GeoJSON want ellipsoidal heights; W's are orthometric. Without the grid the heights
  // are written as unknown, never assumed equal.
  std::unique_ptr<base::geo::Egm96Geoid> geoid;
  const std::string grid = args.geoid.empty() ? base::geo::default_egm96_grid_path().string() : args.geoid;
  try {
    geoid = std::make_unique<base::geo::Egm96Geoid>(grid);
  } catch (const base::core::InputError& e) {
    spdlog::warn("EGM96 geoid grid unusable ({}): heights are exported as unknown", e.what());
  }
  const ingest::track_export::Geolocator geolocator(data, geoid.get());

  if (args.format == "cot") {
    ingest::track_export::CotOptions options;
    options.mode = args.history ? ingest::track_export::CotMode::history : ingest::track_export::CotMode::latest;
    options.stale_s = args.stale_s;
    ingest::track_export::write_cot(args.out, data, geolocator, options);
  } else {
    ingest::track_export::GeoJsonOptions options;
    options.sightings = args.history;
    ingest::track_export::write_geojson(args.out, data, geolocator, options);
  }
}

} // namespace

void register_track_export_command(CLI::App& track_cmd) {
  auto a = std::make_shared<TrackExportArgs>();
  CLI::App* cmd = track_cmd.add_subcommand(
      "export", "Export tracks as Cursor-on-Target events (ATAK/WinTAK; one event per line) or RFC 7946 GeoJSON");
  cmd->add_option("--db", a->db, "AVE store (SQLite), opened read-only")->required();
  cmd->add_option("--format", a->format, "cot or geojson")->required()->check(CLI::IsMember({"cot", "geojson"}));
  cmd->add_option("--out", a->out, "Output file, written atomically")->required();
  cmd->add_option("--session", a->session, "Only this session's tracks");
  cmd->add_option("--from", a->from, "Only points at or after this UTC time (ISO 8601, e.g. 2026-12-18T10:00:00Z)");
  cmd->add_option("--to", a->to, "Only points at or before this UTC time (ISO 8601)");
  cmd->add_flag("--history", a->history,
                "cot: one event per point (a replay) instead of each track's latest; geojson: add a Point feature "
                "per sighting");
  cmd->add_option("--stale-s", a->stale_s, "cot: stale = time + this many seconds")
      ->capture_default_str()
      ->check(CLI::Range(0.001, 1e9));
  cmd->add_option("--geoid", a->geoid,
                  "EGM96 geoid grid (GTX) for ellipsoidal heights; default " +
                      base::geo::default_egm96_grid_path().string() + "; unusable: heights written as unknown");
  cmd->callback([a] { run_track_export(*a); });
}

} // namespace ave::app::cli
