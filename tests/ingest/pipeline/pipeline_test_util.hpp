#pragma once
// What the pipeline tests share: a world record in a test store.
#include "ingest/store/store.hpp"

namespace ave::ingest::pipeline::test_util {

// A world anchored in Monaco (UTM zone 32N), added to `store`.
inline ingest::store::WorldRecord add_test_world(ingest::store::Store& store) {
  ingest::store::WorldRecord w;
  w.name = "test";
  w.anchor_lat_deg = 43.7384;
  w.anchor_lon_deg = 7.4246;
  w.anchor_h_msl_m = 0;
  w.utm_zone = 32;
  w.northern = true;
  ingest::store::Transaction tx(store);
  w.id = store.add_world(w);
  tx.commit();
  return w;
}

} // namespace ave::ingest::pipeline::test_util
