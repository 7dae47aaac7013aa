#pragma once
// Minimal RAII over the SQLite C API: owned handles, prepared statements with typed binds, and
// errors that name the database.
#include <nlohmann/json.hpp>
#include <sqlite3.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>

namespace ave::ingest::store::sql {

struct DbDeleter {
  void operator()(sqlite3* db) const noexcept { sqlite3_close_v2(db); }
};
struct StmtDeleter {
  void operator()(sqlite3_stmt* stmt) const noexcept { sqlite3_finalize(stmt); }
};
using DbHandle = std::unique_ptr<sqlite3, DbDeleter>;
using StmtHandle = std::unique_ptr<sqlite3_stmt, StmtDeleter>;

// Throws ave::base::core::OutputError for I/O-like failures (full, I/O error, read-only, cannot open),
// ave::base::core::InputError for everything else (constraint, not a database, corrupt), naming `name`.
[[noreturn]] void throw_error(sqlite3* db, int rc, const std::string& name, std::string_view doing);

class Statement {
public:
  Statement(sqlite3* db, std::string_view sql, const std::string& db_name);
  Statement& bind(int index, std::int64_t value);
  Statement& bind(int index, int value) { return bind(index, static_cast<std::int64_t>(value)); }
  Statement& bind(int index, double value);
  Statement& bind(int index, std::string_view text);
  Statement& bind(int index, const char* text) { return bind(index, std::string_view(text)); }
  Statement& bind_blob(int index, std::span<const std::uint8_t> blob);
  Statement& bind_null(int index);
  template <typename T>
  Statement& bind(int index, const std::optional<T>& value) {
    if (value) return bind(index, *value);
    return bind_null(index);
  }
  // True when a row is available; false when done.
  bool step();
  // Steps to completion (a statement that returns no rows).
  void run();
  void reset();

  bool is_null(int col) const;
  std::int64_t int64(int col) const;
  double real(int col) const;
  std::string text(int col) const;
  // The column's text parsed as JSON. Throws ave::base::core::InputError naming the database and the
  // column when it does not parse (SQLite's json_valid takes some text nlohmann::json refuses,
  // such as a raw control character in a string): a damaged row is bad input, not a fault.
  nlohmann::json json(int col) const;
  std::span<const std::uint8_t> blob(int col) const;
  std::optional<std::int64_t> opt_int64(int col) const;
  std::optional<double> opt_real(int col) const;

private:
  sqlite3* db_;
  const std::string* name_;
  StmtHandle stmt_;
};

// Runs one or more statements without results.
void exec(sqlite3* db, std::string_view sql, const std::string& db_name);

} // namespace ave::ingest::store::sql
