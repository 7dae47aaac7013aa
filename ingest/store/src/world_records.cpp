#include "ingest/store/world_records.hpp"

#include "ave/base/core/error.hpp"
#include "ingest/store/store.hpp"

#include <fmt/format.h>

#include <cmath>

namespace ave::ingest::store {
namespace {

// 1e-9° is about 0.1 mm: the same anchor written and read back through SQLite's REAL.
bool same_anchor(const WorldRecord& w, const world::model::WorldAnchor& anchor) {
  return std::abs(w.anchor_lat_deg - anchor.lat_deg) < 1e-9 && std::abs(w.anchor_lon_deg - anchor.lon_deg) < 1e-9 &&
         w.utm_zone == anchor.utm_zone && w.northern == anchor.northern_hemisphere;
}

} // namespace

std::vector<std::int64_t> world_record_ids(const Store& store, const world::model::WorldAnchor& anchor) {
  std::vector<std::int64_t> ids;
  for (const auto& w : store.worlds())
    if (same_anchor(w, anchor)) ids.push_back(w.id);
  return ids;
}

std::int64_t ensure_world_record(Store& store, const world::model::WorldAnchor& anchor, const std::string& name) {
  for (const auto& w : store.worlds()) {
    if (w.name != name) continue;
    if (!same_anchor(w, anchor))
      throw base::core::InputError(store.database_path().string(),
                       fmt::format("world '{}' is stored with another anchor ({:.9f}, {:.9f}, zone {}) than this world's "
                                   "({:.9f}, {:.9f}, zone {})",
                                   name, w.anchor_lat_deg, w.anchor_lon_deg, w.utm_zone, anchor.lat_deg, anchor.lon_deg,
                                   anchor.utm_zone));
    return w.id;
  }
  Transaction tx(store);
  WorldRecord record;
  record.name = name;
  record.anchor_lat_deg = anchor.lat_deg;
  record.anchor_lon_deg = anchor.lon_deg;
  record.utm_zone = anchor.utm_zone;
  record.northern = anchor.northern_hemisphere;
  const auto id = store.add_world(record);
  tx.commit();
  return id;
}

} // namespace ave::ingest::store
