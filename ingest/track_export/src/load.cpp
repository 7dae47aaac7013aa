// Tracks and their points from the store, with their meta members checked.
#include "ingest/track_export/track_export.hpp"

#include "ave/base/core/error.hpp"

#include <Eigen/Eigenvalues>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <set>

namespace ave::ingest::track_export {
namespace {

template <std::size_t N>
std::optional<std::array<double, N>> finite_array(const nlohmann::json& j) {
  if (!j.is_array() || j.size() != N) return std::nullopt;
  std::array<double, N> out{};
  for (std::size_t k = 0; k < N; ++k) {
    if (!j[k].is_number()) return std::nullopt;
    out[k] = j[k].get<double>();
    if (!std::isfinite(out[k])) return std::nullopt;
  }
  return out;
}

// A covariance must be symmetric (to round-off) and positive semi-definite; it is returned
// symmetrised.
std::optional<std::array<double, 9>> covariance(const nlohmann::json& j) {
  auto c = finite_array<9>(j);
  if (!c) return std::nullopt;
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) m(r, k) = (*c)[static_cast<std::size_t>(r * 3 + k)];
  const double scale = std::max(m.cwiseAbs().maxCoeff(), 1e-300);
  if ((m - m.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale) return std::nullopt;
  m = 0.5 * (m + m.transpose());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(m, Eigen::EigenvaluesOnly);
  if (eig.eigenvalues().minCoeff() < -1e-9 * scale) return std::nullopt;
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) (*c)[static_cast<std::size_t>(r * 3 + k)] = m(r, k);
  return c;
}

// Copies the meta members into `p`; returns false when one was present but malformed.
bool read_meta(const nlohmann::json& meta, TrackPoint& p) {
  if (!meta.is_object()) return meta.is_null();
  bool ok = true;
  if (const auto it = meta.find("cov_W_m2"); it != meta.end() && !it->is_null()) {
    p.cov_W_m2 = covariance(*it);
    ok = ok && p.cov_W_m2.has_value();
  }
  if (const auto it = meta.find("v_W_mps"); it != meta.end() && !it->is_null()) {
    p.v_W_mps = finite_array<3>(*it);
    ok = ok && p.v_W_mps.has_value();
  }
  if (const auto it = meta.find("confidence"); it != meta.end() && !it->is_null()) {
    if (it->is_number() && it->get<double>() >= 0.0 && it->get<double>() <= 1.0) p.confidence = it->get<double>();
    else ok = false;
  }
  for (const auto& [key, field] : {std::pair{"placement", &p.placement}, std::pair{"range_check", &p.range_check}}) {
    if (const auto it = meta.find(key); it != meta.end() && !it->is_null()) {
      if (it->is_string()) *field = it->get<std::string>();
      else ok = false;
    }
  }
  return ok;
}

} // namespace

ExportData load_tracks(const ingest::store::Store& store, const LoadOptions& options, LoadReport* report) {
  ExportData data;
  data.source = store.database_path().string();
  if (options.from_utc_ns && options.to_utc_ns && *options.from_utc_ns > *options.to_utc_ns)
    throw base::core::InputError(data.source, fmt::format("time range is empty: from {} is after to {}",
                                              iso8601_utc_ms(*options.from_utc_ns), iso8601_utc_ms(*options.to_utc_ns)));
  LoadReport r;
  const std::vector<ingest::store::TrackRecord> records =
      options.session_id ? store.tracks_of_session(*options.session_id) : store.tracks();
  r.tracks_read = records.size();
  std::set<std::int64_t> world_ids;
  for (const auto& rec : records) {
    Track t;
    t.id = rec.id;
    t.session_id = rec.session_id;
    t.label = rec.label;
    for (const auto& tp : store.track_points(rec.id)) {
      if (!tp.utc_ns) {
        ++r.points_without_utc;
        continue;
      }
      if ((options.from_utc_ns && *tp.utc_ns < *options.from_utc_ns) || (options.to_utc_ns && *tp.utc_ns > *options.to_utc_ns)) {
        ++r.points_outside_range;
        continue;
      }
      TrackPoint p;
      p.id = tp.id;
      p.world_id = tp.world_id;
      p.utc_ns = *tp.utc_ns;
      p.p_W_m = tp.p_W_m;
      p.device_id = tp.device_id;
      p.detection_id = tp.detection_id;
      if (!read_meta(tp.meta, p)) {
        ++r.points_with_bad_meta;
        spdlog::warn("{}: track {} point {}: malformed meta (cov_W_m2, v_W_mps, confidence, placement or "
                     "range_check); the malformed members are left out",
                     data.source, rec.id, tp.id);
      }
      world_ids.insert(p.world_id);
      t.points.push_back(std::move(p));
    }
    if (t.points.empty()) continue;
    // The store orders by utc_ns, else host_ns: with host-only points left out this is by UTC;
    // sort anyway so a mixed track is still in UTC order.
    std::stable_sort(t.points.begin(), t.points.end(),
                     [](const TrackPoint& a, const TrackPoint& b) { return a.utc_ns < b.utc_ns; });
    r.points_kept += t.points.size();
    data.tracks.push_back(std::move(t));
  }
  r.tracks_kept = data.tracks.size();
  for (auto& w : store.worlds())
    if (world_ids.count(w.id) != 0) data.worlds.push_back(std::move(w));
  if (r.points_without_utc > 0)
    spdlog::warn("{}: {} track points have no UTC time (host clock only) and are not exported", data.source,
                 r.points_without_utc);
  if (report) *report = r;
  return data;
}

} // namespace ave::ingest::track_export
