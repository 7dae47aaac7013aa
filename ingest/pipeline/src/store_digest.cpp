#include "ingest/pipeline/store_digest.hpp"

#include "ave/base/core/error.hpp"
#include "ingest/store/sha256.hpp"

#include <fmt/format.h>
#include <sqlite3.h>

#include <memory>
#include <vector>

namespace ave::ingest::pipeline {
namespace {

struct DbClose {
  void operator()(sqlite3* db) const { sqlite3_close(db); }
};
struct StmtFinalize {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};

} // namespace

StoreDigest digest_store(const std::filesystem::path& database) {
  sqlite3* raw = nullptr;
  if (sqlite3_open_v2(database.c_str(), &raw, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    const std::string why = raw ? sqlite3_errmsg(raw) : "out of memory";
    sqlite3_close(raw);
    throw base::core::InputError(database.string(), "cannot open the store: " + why);
  }
  const std::unique_ptr<sqlite3, DbClose> db(raw);
  auto prepare = [&](const std::string& sql) {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db.get(), sql.c_str(), -1, &s, nullptr) != SQLITE_OK)
      throw base::core::InputError(database.string(), fmt::format("cannot read the store ({}): {}", sql, sqlite3_errmsg(db.get())));
    return std::unique_ptr<sqlite3_stmt, StmtFinalize>(s);
  };
  std::vector<std::string> tables;
  {
    auto s = prepare("SELECT name FROM sqlite_schema WHERE type = 'table' AND name NOT LIKE 'sqlite_%' ORDER BY name");
    while (sqlite3_step(s.get()) == SQLITE_ROW) tables.emplace_back(reinterpret_cast<const char*>(sqlite3_column_text(s.get(), 0)));
  }
  StoreDigest out;
  for (const auto& table : tables) {
    auto s = prepare(fmt::format("SELECT * FROM \"{}\" ORDER BY rowid", table));
    ingest::store::Sha256 h;
    long long n = 0;
    int rc;
    while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
      std::string row;
      const int cols = sqlite3_column_count(s.get());
      for (int c = 0; c < cols; ++c) {
        if (c) row += '|';
        switch (sqlite3_column_type(s.get(), c)) {
          case SQLITE_INTEGER: row += std::to_string(sqlite3_column_int64(s.get(), c)); break;
          case SQLITE_FLOAT: row += fmt::format("{:.17g}", sqlite3_column_double(s.get(), c)); break;
          case SQLITE_NULL: row += "null"; break;
          default: {
            const auto* p = static_cast<const unsigned char*>(sqlite3_column_blob(s.get(), c));
            const int len = sqlite3_column_bytes(s.get(), c);
            for (int i = 0; i < len; ++i) row += fmt::format("{:02x}", p[i]);
            break;
          }
        }
      }
      row += '\n';
      h.update(std::string_view(row));
      ++n;
    }
    if (rc != SQLITE_DONE) throw base::core::InputError(database.string(), fmt::format("cannot read table {}: {}", table, sqlite3_errmsg(db.get())));
    out.tables[table] = ingest::store::to_hex(h.finish());
    out.rows[table] = n;
  }
  return out;
}

void PublishedDigest::on_posed_frame(const PosedFrameEvent& f) {
  std::string line = fmt::format("{}|{}|{}|{}|{}|{}|{}|{}|{}|{}|{}x{}|{:.17g}|{:.17g}|{:.17g}|{:.17g}", f.frame_id, f.pose_id,
                                 f.session_id, f.world_id, f.device, f.host_ns, f.device_ns, f.utc_ns, f.image_sha256, f.encoding,
                                 f.width_px, f.height_px, f.fx_px, f.fy_px, f.cx_px, f.cy_px);
  for (double v : f.p_W_m) line += fmt::format("|{:.17g}", v);
  for (double v : f.q_W_C) line += fmt::format("|{:.17g}", v);
  for (double v : f.covariance) line += fmt::format("|{:.17g}", v);
  line += "|" + f.pose_source + "\n";
  hash_.update(std::string_view(line));
  ++frames_;
}

std::string PublishedDigest::hex() { return ingest::store::to_hex(hash_.finish()); }

} // namespace ave::ingest::pipeline
