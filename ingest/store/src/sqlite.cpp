#include "sqlite.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>

namespace ave::ingest::store::sql {

void throw_error(sqlite3* db, int rc, const std::string& name, std::string_view doing) {
  const char* msg = db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  const std::string what = fmt::format("{}: {} (SQLite: {})", doing, msg, sqlite3_errstr(rc));
  switch (rc & 0xff) {
    case SQLITE_FULL:
    case SQLITE_IOERR:
    case SQLITE_READONLY:
    case SQLITE_CANTOPEN:
    case SQLITE_PERM:
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      throw base::core::OutputError(name, what);
    default:
      throw base::core::InputError(name, what);
  }
}

Statement::Statement(sqlite3* db, std::string_view sql, const std::string& db_name) : db_(db), name_(&db_name) {
  sqlite3_stmt* raw = nullptr;
  const int rc = sqlite3_prepare_v2(db, sql.data(), static_cast<int>(sql.size()), &raw, nullptr);
  stmt_.reset(raw);
  if (rc != SQLITE_OK) throw_error(db, rc, *name_, fmt::format("preparing \"{}\"", sql.substr(0, 60)));
}

namespace {
void check_bind(sqlite3* db, int rc, const std::string& name) {
  if (rc != SQLITE_OK) throw_error(db, rc, name, "binding a parameter");
}
} // namespace

Statement& Statement::bind(int index, std::int64_t value) {
  check_bind(db_, sqlite3_bind_int64(stmt_.get(), index, value), *name_);
  return *this;
}
Statement& Statement::bind(int index, double value) {
  check_bind(db_, sqlite3_bind_double(stmt_.get(), index, value), *name_);
  return *this;
}
Statement& Statement::bind(int index, std::string_view text) {
  check_bind(db_, sqlite3_bind_text64(stmt_.get(), index, text.data(), text.size(), SQLITE_TRANSIENT, SQLITE_UTF8), *name_);
  return *this;
}
Statement& Statement::bind_blob(int index, std::span<const std::uint8_t> blob) {
  check_bind(db_, sqlite3_bind_blob64(stmt_.get(), index, blob.data(), blob.size(), SQLITE_TRANSIENT), *name_);
  return *this;
}
Statement& Statement::bind_null(int index) {
  check_bind(db_, sqlite3_bind_null(stmt_.get(), index), *name_);
  return *this;
}

bool Statement::step() {
  const int rc = sqlite3_step(stmt_.get());
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  // Reset so that the statement can be reused and the error's transaction state is SQLite's.
  const std::string sql = sqlite3_sql(stmt_.get()) != nullptr ? sqlite3_sql(stmt_.get()) : "";
  sqlite3_reset(stmt_.get());
  throw_error(db_, rc, *name_, fmt::format("running \"{}\"", std::string_view(sql).substr(0, 60)));
}

void Statement::run() {
  while (step()) {
  }
}

void Statement::reset() {
  sqlite3_reset(stmt_.get());
  sqlite3_clear_bindings(stmt_.get());
}

bool Statement::is_null(int col) const { return sqlite3_column_type(stmt_.get(), col) == SQLITE_NULL; }
std::int64_t Statement::int64(int col) const { return sqlite3_column_int64(stmt_.get(), col); }
double Statement::real(int col) const { return sqlite3_column_double(stmt_.get(), col); }
std::string Statement::text(int col) const {
  const unsigned char* t = sqlite3_column_text(stmt_.get(), col);
  if (t == nullptr) return {};
  return std::string(reinterpret_cast<const char*>(t), static_cast<std::size_t>(sqlite3_column_bytes(stmt_.get(), col)));
}
nlohmann::json Statement::json(int col) const {
  try {
    return nlohmann::json::parse(text(col));
  } catch (const nlohmann::json::exception& e) {
    const char* column = sqlite3_column_name(stmt_.get(), col);
    throw base::core::InputError(*name_, fmt::format("column {} holds JSON that does not parse: {}", column ? column : "?", e.what()));
  }
}

std::span<const std::uint8_t> Statement::blob(int col) const {
  const void* b = sqlite3_column_blob(stmt_.get(), col);
  const int n = sqlite3_column_bytes(stmt_.get(), col);
  if (b == nullptr || n <= 0) return {};
  return {static_cast<const std::uint8_t*>(b), static_cast<std::size_t>(n)};
}
std::optional<std::int64_t> Statement::opt_int64(int col) const {
  if (is_null(col)) return std::nullopt;
  return int64(col);
}
std::optional<double> Statement::opt_real(int col) const {
  if (is_null(col)) return std::nullopt;
  return real(col);
}

void exec(sqlite3* db, std::string_view sql, const std::string& db_name) {
  char* err = nullptr;
  const std::string s(sql);
  const int rc = sqlite3_exec(db, s.c_str(), nullptr, nullptr, &err);
  // sqlite3_exec allocates the message; own it so it is freed on every path.
  std::unique_ptr<char, decltype(&sqlite3_free)> owned(err, &sqlite3_free);
  if (rc != SQLITE_OK) throw_error(db, rc, db_name, fmt::format("running \"{}\"", std::string_view(s).substr(0, 60)));
}

} // namespace ave::ingest::store::sql
