#pragma once
#include <string_view>
#include <vector>

namespace ave::ingest::store {

// One migration step: takes the database from version `to - 1` to `to`. Steps run in order, each
// in its own transaction together with the PRAGMA user_version update, so a failed step leaves
// the database at the previous version.
struct Migration {
  int to;
  std::string_view description;
  std::string_view sql;
};

const std::vector<Migration>& migrations();

// PRAGMA application_id of an AVE store ("AVE1"), so another program's SQLite file is recognised.
inline constexpr int application_id = 0x41564531;

} // namespace ave::ingest::store
