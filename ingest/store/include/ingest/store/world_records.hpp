#pragma once
// The store's `worlds` rows as the world frames W they record: matched to a world by its anchor
// (latitude and longitude to 1e-9 degrees, UTM zone and hemisphere), added when absent. The
// daemon, the viewer, `ave render` and the synthetic session all name their world this way.
// Thread safety: as Store (one connection, one thread at a time).
#include "ave/world/model/world_model.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace ave::ingest::store {

class Store;

// The `worlds` row named `name` whose anchor is `anchor`, added (in its own transaction) when
// there is none. Throws ave::base::core::InputError, naming the database, when a world of that name is
// stored with another anchor or zone.
std::int64_t ensure_world_record(Store& store, const world::model::WorldAnchor& anchor, const std::string& name);

// The ids of the `worlds` rows (any name) whose anchor and zone are `anchor`'s, ascending: the
// records that are this world's frame W.
std::vector<std::int64_t> world_record_ids(const Store& store, const world::model::WorldAnchor& anchor);

} // namespace ave::ingest::store
