#include "ave/base/core/json_text.hpp"
#include "ingest/store/store.hpp"

#include "ave/base/core/error.hpp"
#include "ingest/store/sha256.hpp"
#include "schema.hpp"
#include "sqlite.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cstring>
#include <set>
#include <stdexcept>

namespace ave::ingest::store {
namespace fs = std::filesystem;

static_assert(std::endian::native == std::endian::little,
              "poses.covariance is stored as little-endian doubles; add byte swapping for this host");

// ---- enum names (the CHECK lists in schema.cpp) ----------------------------------------------
const char* to_string(SessionKind kind) {
  switch (kind) {
    case SessionKind::photo_ingest: return "photo_ingest";
    case SessionKind::live: return "live";
    case SessionKind::replay: return "replay";
    case SessionKind::manual: return "manual";
  }
  return "manual";
}
const char* to_string(DeviceKind kind) {
  switch (kind) {
    case DeviceKind::camera: return "camera";
    case DeviceKind::phone: return "phone";
    case DeviceKind::rig: return "rig";
    case DeviceKind::imu: return "imu";
    case DeviceKind::other: return "other";
  }
  return "other";
}
const char* to_string(FrameSource source) {
  switch (source) {
    case FrameSource::photo: return "photo";
    case FrameSource::camera: return "camera";
    case FrameSource::replay: return "replay";
    case FrameSource::synthetic: return "synthetic";
  }
  return "photo";
}
const char* to_string(PoseSource source) {
  switch (source) {
    case PoseSource::exif: return "exif";
    case PoseSource::ekf: return "ekf";
    case PoseSource::manual: return "manual";
  }
  return "manual";
}
const char* to_string(GeoPoseSource source) {
  switch (source) {
    case GeoPoseSource::exif: return "exif";
    case GeoPoseSource::gnss: return "gnss";
    case GeoPoseSource::manual: return "manual";
  }
  return "manual";
}

namespace {
FrameSource frame_source_from(const std::string& s) {
  if (s == "camera") return FrameSource::camera;
  if (s == "replay") return FrameSource::replay;
  if (s == "synthetic") return FrameSource::synthetic;
  return FrameSource::photo;
}
PoseSource pose_source_from(const std::string& s) {
  if (s == "exif") return PoseSource::exif;
  if (s == "ekf") return PoseSource::ekf;
  return PoseSource::manual;
}
GeoPoseSource geo_source_from(const std::string& s) {
  if (s == "exif") return GeoPoseSource::exif;
  if (s == "gnss") return GeoPoseSource::gnss;
  return GeoPoseSource::manual;
}

bool valid_ext(std::string_view ext) {
  if (ext.empty() || ext.size() > 8) return false;
  return std::all_of(ext.begin(), ext.end(), [](char c) { return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9'); });
}

std::string errno_text(int err) { return std::strerror(err); }

// fsync of a directory makes a rename or a new entry in it durable (POSIX leaves it to the caller).
void fsync_dir(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) throw base::core::OutputError(dir.string(), std::string("cannot open directory to sync it: ") + errno_text(errno));
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0) throw base::core::OutputError(dir.string(), std::string("cannot sync directory: ") + errno_text(err));
}

// Creates `dir` (and parents) and syncs each parent that gained an entry.
// A relative path runs out of parents at "" (the working directory), which always exists.
void ensure_dir(const fs::path& dir) {
  if (dir.empty() || fs::is_directory(dir)) return;
  ensure_dir(dir.parent_path());
  if (::mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST)
    throw base::core::OutputError(dir.string(), std::string("cannot create directory: ") + errno_text(errno));
  fsync_dir(dir.parent_path().empty() ? fs::path(".") : dir.parent_path());
}

const std::vector<std::string>& table_names() {
  static const std::vector<std::string> names{"sessions", "devices", "frames", "worlds", "poses",
                                              "geo_poses", "detections", "tracks", "track_points",
                                              "surface_textures"};
  return names;
}

constexpr std::string_view frame_columns =
    "id, session_id, device_id, source, host_ns, device_ns, utc_ns, local_ns, utc_offset_min, image_sha256, "
    "image_ext, image_bytes, source_path, width_px, height_px, fx_px, fy_px, cx_px, cy_px, intrinsics_source, "
    "meta_json, created_utc_ns";

FrameRecord read_frame(const sql::Statement& s) {
  FrameRecord f;
  f.id = s.int64(0);
  f.session_id = s.int64(1);
  f.device_id = s.opt_int64(2);
  f.source = frame_source_from(s.text(3));
  f.host_ns = s.opt_int64(4);
  f.device_ns = s.opt_int64(5);
  f.utc_ns = s.opt_int64(6);
  f.local_ns = s.opt_int64(7);
  if (!s.is_null(8)) f.utc_offset_min = static_cast<int>(s.int64(8));
  if (!s.is_null(9)) f.image_sha256 = s.text(9);
  f.image_ext = s.text(10);
  f.image_bytes = s.opt_int64(11);
  f.source_path = s.text(12);
  if (!s.is_null(13)) f.width_px = static_cast<int>(s.int64(13));
  if (!s.is_null(14)) f.height_px = static_cast<int>(s.int64(14));
  if (!s.is_null(15)) f.intrinsics = FrameIntrinsics{s.real(15), s.real(16), s.real(17), s.real(18), s.text(19)};
  f.meta = s.json(20);
  f.created_utc_ns = s.int64(21);
  return f;
}

} // namespace

std::int64_t utc_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

int current_schema_version() { return migrations().back().to; }

bool StoreInfo::ok() const {
  return integrity_check == "ok" && foreign_key_violations == 0 && missing_images == 0 && corrupt_images == 0;
}

nlohmann::json StoreInfo::to_json() const {
  nlohmann::json j;
  j["database"] = database;
  j["schema_version"] = schema_version;
  nlohmann::json c = nlohmann::json::object();
  for (const auto& t : counts) c[t.table] = t.rows;
  j["counts"] = c;
  nlohmann::json ss = nlohmann::json::array();
  for (const auto& s : sessions) {
    auto opt = [](const std::optional<std::int64_t>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); };
    ss.push_back({{"id", s.id}, {"kind", s.kind}, {"label", s.label}, {"started_utc_ns", s.started_utc_ns},
                  {"ended_utc_ns", opt(s.ended_utc_ns)}, {"frames", s.frames},
                  {"first_frame_utc_ns", opt(s.first_frame_utc_ns)}, {"last_frame_utc_ns", opt(s.last_frame_utc_ns)}});
  }
  j["sessions"] = ss;
  j["images"] = {{"files", image_files}, {"bytes", image_bytes}, {"orphans", orphan_images},
                 {"temp_files", temp_files}, {"missing", missing_images}, {"corrupt", corrupt_images}};
  j["integrity_check"] = integrity_check;
  j["foreign_key_violations"] = foreign_key_violations;
  j["ok"] = ok();
  return j;
}

// ---- Impl -------------------------------------------------------------------------------------
struct Store::Impl {
  fs::path db_path;
  fs::path images_dir;
  std::string name;  // db_path as text, for errors
  sql::DbHandle db;
  int version = 0;
  bool read_only = false;
  std::uint64_t temp_counter = 0;

  sqlite3* raw() const { return db.get(); }
  sql::Statement prepare(std::string_view q) const { return sql::Statement(db.get(), q, name); }
  void exec(std::string_view q) const { sql::exec(db.get(), q, name); }
  std::int64_t scalar(std::string_view q) const {
    auto s = prepare(q);
    if (!s.step()) throw base::core::InputError(name, fmt::format("\"{}\" returned no row", q));
    return s.int64(0);
  }
  void require_write_transaction() const {
    if (read_only) throw std::logic_error(name + ": the store is open read-only");
    if (sqlite3_get_autocommit(db.get()) != 0) throw std::logic_error(name + ": writes must be inside a Transaction");
  }
};

namespace {

void migrate(Store::Impl& impl) {
  for (const Migration& step : migrations()) {
    if (step.to <= impl.version) continue;
    // IMMEDIATE takes the write lock first, so two processes opening an old database migrate it once.
    impl.exec("BEGIN IMMEDIATE");
    try {
      const auto now = impl.scalar("PRAGMA user_version");
      if (now < step.to) {
        impl.exec(step.sql);
        impl.exec(fmt::format("PRAGMA user_version = {}", step.to));
        impl.exec(fmt::format("PRAGMA application_id = {}", application_id));
      }
      impl.exec("COMMIT");
    } catch (...) {
      if (sqlite3_get_autocommit(impl.raw()) == 0) sqlite3_exec(impl.raw(), "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
    impl.version = static_cast<int>(impl.scalar("PRAGMA user_version"));
  }
}

} // namespace

Store Store::open(const fs::path& db, const OpenOptions& options) {
  auto impl = std::make_unique<Impl>();
  impl->db_path = db;
  impl->name = db.string();
  impl->images_dir = db.parent_path() / (db.filename().string() + ".images");
  impl->read_only = options.mode == OpenMode::read_only;

  std::error_code ec;
  const bool exists = fs::exists(db, ec);
  if (options.mode != OpenMode::create_or_migrate && !exists) throw base::core::InputError(impl->name, "no such database");
  if (exists && !fs::is_regular_file(db, ec)) throw base::core::InputError(impl->name, "not a regular file");

  int flags = SQLITE_OPEN_NOMUTEX;
  flags |= impl->read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE;
  if (options.mode == OpenMode::create_or_migrate) flags |= SQLITE_OPEN_CREATE;
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(impl->name.c_str(), &raw, flags, nullptr);
  impl->db.reset(raw);  // owned even on failure: sqlite3_open_v2 may return a handle with the error
  if (rc != SQLITE_OK) {
    const std::string msg = raw != nullptr ? sqlite3_errmsg(raw) : sqlite3_errstr(rc);
    if (exists) throw base::core::InputError(impl->name, std::string("cannot open database: ") + msg);
    throw base::core::OutputError(impl->name, std::string("cannot create database: ") + msg);
  }
  sqlite3_extended_result_codes(raw, 1);
  sqlite3_busy_timeout(raw, static_cast<int>(options.busy_timeout.count()));

  // Reading the header is the first real access: a file that is not SQLite fails here.
  int app_id = 0;
  try {
    app_id = static_cast<int>(impl->scalar("PRAGMA application_id"));
    impl->version = static_cast<int>(impl->scalar("PRAGMA user_version"));
  } catch (const std::exception& e) {
    throw base::core::InputError(impl->name, std::string("not a readable SQLite database (") + e.what() + ")");
  }
  const auto tables = impl->scalar("SELECT count(*) FROM sqlite_schema");
  if (app_id != 0 && app_id != application_id)
    throw base::core::InputError(impl->name, fmt::format("not an AVE store (SQLite application_id {:#x})", app_id));
  if (app_id == 0 && (impl->version != 0 || tables != 0))
    throw base::core::InputError(impl->name, "an SQLite database of another program, not an AVE store (refusing to modify it)");
  if (impl->version > current_schema_version())
    throw base::core::InputError(impl->name, fmt::format("schema version {} is newer than this AVE knows ({}); upgrade AVE",
                                             impl->version, current_schema_version()));
  if (options.mode != OpenMode::create_or_migrate && impl->version < current_schema_version())
    throw base::core::InputError(impl->name, fmt::format("schema version {} is older than this AVE's ({}); open it for writing "
                                             "(e.g. ave ingest) to migrate it",
                                             impl->version, current_schema_version()));

  impl->exec("PRAGMA foreign_keys = ON");
  if (!impl->read_only) {
    // WAL: readers (viewer, db info) never block the writer. synchronous=FULL: each COMMIT fsyncs
    // the WAL, so a transaction reported as committed survives power loss too, matching the image
    // files, which are fsynced before their rows. (NORMAL would survive kill -9 but could lose the
    // last commits on power loss, leaving "done" photos absent.)
    {
      auto jm = impl->prepare("PRAGMA journal_mode = WAL");
      if (!jm.step() || jm.text(0) != "wal") throw base::core::OutputError(impl->name, "cannot switch the database to WAL mode");
    }
    impl->exec("PRAGMA synchronous = FULL");
    migrate(*impl);
  }
  return Store(std::move(impl));
}

Store::Store(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Store::Store(Store&&) noexcept = default;
Store& Store::operator=(Store&&) noexcept = default;
Store::~Store() = default;

const fs::path& Store::database_path() const { return impl_->db_path; }
const fs::path& Store::images_dir() const { return impl_->images_dir; }
int Store::schema_version() const { return impl_->version; }

fs::path Store::image_path(std::string_view hex, std::string_view ext) const {
  return impl_->images_dir / std::string(hex.substr(0, 2)) / (std::string(hex) + std::string(".") + std::string(ext));
}

// ---- images -----------------------------------------------------------------------------------
StoredImage Store::put_image(std::span<const std::uint8_t> bytes, std::string_view ext_in) {
  if (impl_->read_only) throw std::logic_error(impl_->name + ": the store is open read-only");
  std::string ext(ext_in);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; });
  if (!valid_ext(ext)) throw std::invalid_argument(fmt::format("image extension \"{}\" is not [a-z0-9]{{1,8}}", ext_in));

  StoredImage out;
  out.sha256 = sha256_hex(bytes);
  out.ext = ext;
  out.bytes = static_cast<std::int64_t>(bytes.size());
  const fs::path final_path = image_path(out.sha256, ext);
  std::error_code ec;
  // Same name = same content (a crash never leaves a partial file under the final name), so an
  // existing file of the right size is this image.
  if (fs::is_regular_file(final_path, ec) && fs::file_size(final_path, ec) == bytes.size() && !ec) return out;

  const fs::path dir = final_path.parent_path();
  ensure_dir(dir);
  const fs::path tmp = dir / fmt::format(".tmp-{}-{}-{}", out.sha256, ::getpid(), impl_->temp_counter++);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw base::core::OutputError(tmp.string(), std::string("cannot create: ") + errno_text(errno));
  auto fail = [&](const std::string& what, int err) {
    ::close(fd);
    ::unlink(tmp.c_str());
    throw base::core::OutputError(final_path.string(), what + std::string(": ") + errno_text(err));
  };
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("cannot write image", errno);
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) fail("cannot sync image", errno);
  if (::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw base::core::OutputError(final_path.string(), std::string("cannot close image: ") + errno_text(err));
  }
  if (::rename(tmp.c_str(), final_path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw base::core::OutputError(final_path.string(), std::string("cannot rename image into place: ") + errno_text(err));
  }
  fsync_dir(dir);
  out.written = true;
  return out;
}

// ---- transactions -----------------------------------------------------------------------------
bool Store::in_transaction() const { return sqlite3_get_autocommit(impl_->raw()) == 0; }

Transaction::Transaction(Store& store) : store_(&store) {
  if (store.impl_->read_only) throw std::logic_error(store.impl_->name + ": the store is open read-only");
  if (sqlite3_get_autocommit(store.impl_->raw()) == 0) throw std::logic_error(store.impl_->name + ": nested Transaction");
  store.impl_->exec("BEGIN IMMEDIATE");
}

Transaction::~Transaction() {
  if (!done_ && sqlite3_get_autocommit(store_->impl_->raw()) == 0)
    sqlite3_exec(store_->impl_->raw(), "ROLLBACK", nullptr, nullptr, nullptr);
}

void Transaction::commit() {
  if (done_) throw std::logic_error("Transaction committed twice");
  done_ = true;
  sqlite3* db = store_->impl_->raw();
  const int rc = sqlite3_exec(db, "COMMIT", nullptr, nullptr, nullptr);
  if (rc != SQLITE_OK) {
    const std::string msg = sqlite3_errmsg(db);
    // Some failures (SQLITE_BUSY) leave the transaction open; end it so nothing half-done remains.
    if (sqlite3_get_autocommit(db) == 0) sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
    throw base::core::OutputError(store_->impl_->name, fmt::format("commit failed, nothing of it was stored: {} ({})", msg, sqlite3_errstr(rc)));
  }
}

// ---- writes -----------------------------------------------------------------------------------
std::int64_t Store::add_session(const SessionRecord& s) {
  impl_->require_write_transaction();
  auto st = impl_->prepare(
      "INSERT INTO sessions (kind, label, started_utc_ns, ended_utc_ns, meta_json) VALUES (?, ?, ?, ?, ?) RETURNING id");
  st.bind(1, to_string(s.kind)).bind(2, std::string_view(s.label)).bind(3, s.started_utc_ns).bind(4, s.ended_utc_ns);
  st.bind(5, std::string_view(base::core::json_text(s.meta)));
  if (!st.step()) throw base::core::InputError(impl_->name, "sessions: insert returned no id");
  return st.int64(0);
}

void Store::end_session(std::int64_t session_id, std::int64_t ended_utc_ns) {
  impl_->require_write_transaction();
  auto st = impl_->prepare("UPDATE sessions SET ended_utc_ns = ? WHERE id = ?");
  st.bind(1, ended_utc_ns).bind(2, session_id).run();
  if (sqlite3_changes(impl_->raw()) != 1) throw base::core::InputError(impl_->name, fmt::format("sessions: no session {}", session_id));
}

std::int64_t Store::end_interrupted_sessions() {
  impl_->require_write_transaction();
  auto st = impl_->prepare(
      "UPDATE sessions SET ended_utc_ns = max(started_utc_ns, "
      "  coalesce((SELECT max(utc_ns) FROM frames WHERE session_id = sessions.id), started_utc_ns), "
      "  coalesce((SELECT max(utc_ns) FROM poses WHERE session_id = sessions.id), started_utc_ns)), "
      "meta_json = json_set(meta_json, '$.interrupted', json('true')) "
      "WHERE ended_utc_ns IS NULL AND kind = 'live'");
  st.run();
  return sqlite3_changes(impl_->raw());
}

std::int64_t Store::upsert_device(const DeviceRecord& d) {
  impl_->require_write_transaction();
  // DO UPDATE (a no-op on the key) rather than DO NOTHING so RETURNING yields the existing id too.
  auto st = impl_->prepare(
      "INSERT INTO devices (kind, make, model, serial, config_json) VALUES (?, ?, ?, ?, ?) "
      "ON CONFLICT (kind, make, model, serial) DO UPDATE SET kind = excluded.kind RETURNING id");
  st.bind(1, to_string(d.kind)).bind(2, std::string_view(d.make)).bind(3, std::string_view(d.model));
  st.bind(4, std::string_view(d.serial)).bind(5, std::string_view(base::core::json_text(d.config)));
  if (!st.step()) throw base::core::InputError(impl_->name, "devices: upsert returned no id");
  return st.int64(0);
}

FrameInsert Store::add_frame(const FrameRecord& f) {
  impl_->require_write_transaction();
  if (f.image_sha256) {
    if (!is_sha256_hex(*f.image_sha256))
      throw base::core::InputError(impl_->name, fmt::format("frames: image_sha256 \"{}\" is not 64 lower-case hex", *f.image_sha256));
    // The invariant the crash tests check: no row without its image.
    std::error_code ec;
    if (!fs::is_regular_file(image_path(*f.image_sha256, f.image_ext), ec))
      throw std::logic_error(fmt::format("{}: frames: image {}.{} is not in the store; put_image() it first",
                                         impl_->name, *f.image_sha256, f.image_ext));
  }
  auto st = impl_->prepare(
      "INSERT INTO frames (session_id, device_id, source, host_ns, device_ns, utc_ns, local_ns, utc_offset_min, "
      "image_sha256, image_ext, image_bytes, source_path, width_px, height_px, fx_px, fy_px, cx_px, cy_px, "
      "intrinsics_source, meta_json, created_utc_ns) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?) "
      "ON CONFLICT (image_sha256) DO NOTHING RETURNING id");
  st.bind(1, f.session_id).bind(2, f.device_id).bind(3, to_string(f.source)).bind(4, f.host_ns).bind(5, f.device_ns);
  st.bind(6, f.utc_ns).bind(7, f.local_ns).bind(8, f.utc_offset_min);
  if (f.image_sha256) st.bind(9, std::string_view(*f.image_sha256));
  else st.bind_null(9);
  st.bind(10, std::string_view(f.image_ext)).bind(11, f.image_bytes).bind(12, std::string_view(f.source_path));
  st.bind(13, f.width_px).bind(14, f.height_px);
  if (f.intrinsics) {
    st.bind(15, f.intrinsics->fx_px).bind(16, f.intrinsics->fy_px).bind(17, f.intrinsics->cx_px).bind(18, f.intrinsics->cy_px);
    st.bind(19, std::string_view(f.intrinsics->source));
  } else {
    for (int i = 15; i <= 19; ++i) st.bind_null(i);
  }
  st.bind(20, std::string_view(base::core::json_text(f.meta))).bind(21, f.created_utc_ns != 0 ? f.created_utc_ns : utc_now_ns());
  if (st.step()) return {st.int64(0), true};
  auto existing = impl_->prepare("SELECT id FROM frames WHERE image_sha256 = ?");
  existing.bind(1, std::string_view(f.image_sha256.value_or("")));
  if (!existing.step()) throw base::core::InputError(impl_->name, "frames: insert returned no id");
  return {existing.int64(0), false};
}

std::int64_t Store::add_world(const WorldRecord& w) {
  impl_->require_write_transaction();
  auto st = impl_->prepare(
      "INSERT INTO worlds (name, anchor_lat_deg, anchor_lon_deg, anchor_h_msl_m, utm_zone, northern) "
      "VALUES (?, ?, ?, ?, ?, ?) RETURNING id");
  st.bind(1, std::string_view(w.name)).bind(2, w.anchor_lat_deg).bind(3, w.anchor_lon_deg).bind(4, w.anchor_h_msl_m);
  st.bind(5, w.utm_zone).bind(6, w.northern ? 1 : 0);
  if (!st.step()) throw base::core::InputError(impl_->name, "worlds: insert returned no id");
  return st.int64(0);
}

std::int64_t Store::add_pose(const PoseRecord& p) {
  impl_->require_write_transaction();
  auto st = impl_->prepare(
      "INSERT INTO poses (world_id, frame_id, session_id, source, host_ns, utc_ns, x_m, y_m, z_m, qw, qx, qy, qz, "
      "covariance, created_utc_ns, fx_px, fy_px, cx_px, cy_px) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?) RETURNING id");
  st.bind(1, p.world_id).bind(2, p.frame_id).bind(3, p.session_id).bind(4, to_string(p.source));
  st.bind(5, p.host_ns).bind(6, p.utc_ns);
  for (int i = 0; i < 3; ++i) st.bind(7 + i, p.p_W_m[static_cast<std::size_t>(i)]);
  for (int i = 0; i < 4; ++i) st.bind(10 + i, p.q_W_C[static_cast<std::size_t>(i)]);
  if (p.covariance) {
    std::array<std::uint8_t, 36 * sizeof(double)> raw{};
    std::memcpy(raw.data(), p.covariance->data(), raw.size());
    st.bind_blob(14, raw);
  } else {
    st.bind_null(14);
  }
  st.bind(15, p.created_utc_ns != 0 ? p.created_utc_ns : utc_now_ns());
  if (p.intrinsics) {
    st.bind(16, p.intrinsics->fx_px).bind(17, p.intrinsics->fy_px).bind(18, p.intrinsics->cx_px).bind(19, p.intrinsics->cy_px);
  } else {
    for (int i = 16; i <= 19; ++i) st.bind_null(i);
  }
  if (!st.step()) throw base::core::InputError(impl_->name, "poses: insert returned no id");
  return st.int64(0);
}

std::int64_t Store::add_geo_pose(const GeoPoseRecord& g) {
  impl_->require_write_transaction();
  auto st = impl_->prepare(
      "INSERT INTO geo_poses (frame_id, source, lat_deg, lon_deg, h_msl_m, h_ellipsoid_m, fix_utc_ns, "
      "horizontal_error_m, heading_deg, heading_ref, pitch_deg, roll_deg, meta_json) "
      "VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?) RETURNING id");
  st.bind(1, g.frame_id).bind(2, to_string(g.source)).bind(3, g.lat_deg).bind(4, g.lon_deg);
  st.bind(5, g.h_msl_m).bind(6, g.h_ellipsoid_m).bind(7, g.fix_utc_ns).bind(8, g.horizontal_error_m);
  st.bind(9, g.heading_deg);
  if (g.heading_deg) st.bind(10, g.heading_true_north.value_or(false) ? "true" : "magnetic");
  else st.bind_null(10);
  st.bind(11, g.pitch_deg).bind(12, g.roll_deg).bind(13, std::string_view(base::core::json_text(g.meta)));
  if (!st.step()) throw base::core::InputError(impl_->name, "geo_poses: insert returned no id");
  return st.int64(0);
}

std::int64_t Store::add_detection(const DetectionRecord& d) {
  impl_->require_write_transaction();
  auto st = impl_->prepare(
      "INSERT INTO detections (frame_id, detector, label, score, x_min_px, y_min_px, x_max_px, y_max_px, meta_json) "
      "VALUES (?,?,?,?,?,?,?,?,?) RETURNING id");
  st.bind(1, d.frame_id).bind(2, std::string_view(d.detector)).bind(3, std::string_view(d.label)).bind(4, d.score);
  st.bind(5, d.x_min_px).bind(6, d.y_min_px).bind(7, d.x_max_px).bind(8, d.y_max_px).bind(9, std::string_view(d.meta.dump()));
  if (!st.step()) throw base::core::InputError(impl_->name, "detections: insert returned no id");
  return st.int64(0);
}

std::int64_t Store::add_track(const TrackRecord& t) {
  impl_->require_write_transaction();
  auto st = impl_->prepare("INSERT INTO tracks (session_id, label, meta_json) VALUES (?,?,?) RETURNING id");
  st.bind(1, t.session_id).bind(2, std::string_view(t.label)).bind(3, std::string_view(t.meta.dump()));
  if (!st.step()) throw base::core::InputError(impl_->name, "tracks: insert returned no id");
  return st.int64(0);
}

std::int64_t Store::add_track_point(const TrackPointRecord& p) {
  impl_->require_write_transaction();
  auto st = impl_->prepare(
      "INSERT INTO track_points (track_id, world_id, detection_id, host_ns, utc_ns, x_m, y_m, z_m, device_id, meta_json) "
      "VALUES (?,?,?,?,?,?,?,?,?,?) RETURNING id");
  st.bind(1, p.track_id).bind(2, p.world_id).bind(3, p.detection_id).bind(4, p.host_ns).bind(5, p.utc_ns);
  st.bind(6, p.p_W_m[0]).bind(7, p.p_W_m[1]).bind(8, p.p_W_m[2]).bind(9, p.device_id);
  st.bind(10, std::string_view(p.meta.dump()));
  if (!st.step()) throw base::core::InputError(impl_->name, "track_points: insert returned no id");
  return st.int64(0);
}

// ---- reads ------------------------------------------------------------------------------------
std::optional<FrameRecord> Store::frame(std::int64_t id) const {
  auto st = impl_->prepare(fmt::format("SELECT {} FROM frames WHERE id = ?", frame_columns));
  st.bind(1, id);
  if (!st.step()) return std::nullopt;
  return read_frame(st);
}

std::optional<FrameRecord> Store::frame_by_image(std::string_view sha) const {
  auto st = impl_->prepare(fmt::format("SELECT {} FROM frames WHERE image_sha256 = ?", frame_columns));
  st.bind(1, sha);
  if (!st.step()) return std::nullopt;
  return read_frame(st);
}

std::vector<FrameRecord> Store::frames_of_session(std::int64_t session_id) const {
  auto st = impl_->prepare(fmt::format("SELECT {} FROM frames WHERE session_id = ? ORDER BY id", frame_columns));
  st.bind(1, session_id);
  std::vector<FrameRecord> out;
  while (st.step()) out.push_back(read_frame(st));
  return out;
}

namespace {

constexpr std::string_view pose_columns =
    "id, world_id, frame_id, session_id, source, host_ns, utc_ns, x_m, y_m, z_m, qw, qx, qy, qz, covariance, "
    "created_utc_ns, fx_px, fy_px, cx_px, cy_px";

std::vector<PoseRecord> read_poses(sql::Statement& st) {
  std::vector<PoseRecord> out;
  while (st.step()) {
    PoseRecord p;
    p.id = st.int64(0);
    p.world_id = st.int64(1);
    p.frame_id = st.opt_int64(2);
    p.session_id = st.opt_int64(3);
    p.source = pose_source_from(st.text(4));
    p.host_ns = st.opt_int64(5);
    p.utc_ns = st.opt_int64(6);
    for (int i = 0; i < 3; ++i) p.p_W_m[static_cast<std::size_t>(i)] = st.real(7 + i);
    for (int i = 0; i < 4; ++i) p.q_W_C[static_cast<std::size_t>(i)] = st.real(10 + i);
    const auto blob = st.blob(14);
    if (blob.size() == 36 * sizeof(double)) {
      std::array<double, 36> cov{};
      std::memcpy(cov.data(), blob.data(), blob.size());
      p.covariance = cov;
    }
    p.created_utc_ns = st.int64(15);
    if (!st.is_null(16) && !st.is_null(17) && !st.is_null(18) && !st.is_null(19))
      p.intrinsics = FrameIntrinsics{st.real(16), st.real(17), st.real(18), st.real(19), "pose"};
    out.push_back(p);
  }
  return out;
}

} // namespace

std::vector<PoseRecord> Store::poses_of_frame(std::int64_t frame_id) const {
  auto st = impl_->prepare(fmt::format("SELECT {} FROM poses WHERE frame_id = ? ORDER BY id", pose_columns));
  st.bind(1, frame_id);
  return read_poses(st);
}

std::vector<PoseRecord> Store::poses_after(std::int64_t after_pose_id) const {
  auto st = impl_->prepare(fmt::format("SELECT {} FROM poses WHERE id > ? ORDER BY id", pose_columns));
  st.bind(1, after_pose_id);
  return read_poses(st);
}

std::vector<FrameRecord> Store::frames_after(std::int64_t after_frame_id) const {
  auto st = impl_->prepare(fmt::format("SELECT {} FROM frames WHERE id > ? ORDER BY id", frame_columns));
  st.bind(1, after_frame_id);
  std::vector<FrameRecord> out;
  while (st.step()) out.push_back(read_frame(st));
  return out;
}

std::vector<WorldRecord> Store::worlds() const {
  auto st = impl_->prepare(
      "SELECT id, name, anchor_lat_deg, anchor_lon_deg, anchor_h_msl_m, utm_zone, northern FROM worlds ORDER BY id");
  std::vector<WorldRecord> out;
  while (st.step()) {
    WorldRecord w;
    w.id = st.int64(0);
    w.name = st.text(1);
    w.anchor_lat_deg = st.real(2);
    w.anchor_lon_deg = st.real(3);
    w.anchor_h_msl_m = st.real(4);
    w.utm_zone = static_cast<int>(st.int64(5));
    w.northern = st.int64(6) != 0;
    out.push_back(w);
  }
  return out;
}

std::int64_t Store::upsert_surface_texture(const SurfaceTextureRecord& t) {
  impl_->require_write_transaction();
  auto st = impl_->prepare(
      "INSERT INTO surface_textures (world_id, surface, width_px, height_px, colour_sha256, colour_ext, "
      "sources_sha256, sources_ext, sources_json, updated_utc_ns) VALUES (?,?,?,?,?,?,?,?,?,?) "
      "ON CONFLICT (world_id, surface) DO UPDATE SET width_px = excluded.width_px, height_px = excluded.height_px, "
      "colour_sha256 = excluded.colour_sha256, colour_ext = excluded.colour_ext, "
      "sources_sha256 = excluded.sources_sha256, sources_ext = excluded.sources_ext, "
      "sources_json = excluded.sources_json, updated_utc_ns = excluded.updated_utc_ns RETURNING id");
  st.bind(1, t.world_id).bind(2, std::string_view(t.surface)).bind(3, t.width_px).bind(4, t.height_px);
  st.bind(5, std::string_view(t.colour_sha256)).bind(6, std::string_view(t.colour_ext));
  st.bind(7, std::string_view(t.sources_sha256)).bind(8, std::string_view(t.sources_ext));
  st.bind(9, std::string_view(base::core::json_text(t.sources)));
  st.bind(10, t.updated_utc_ns != 0 ? t.updated_utc_ns : utc_now_ns());
  if (!st.step()) throw base::core::InputError(impl_->name, "surface_textures: upsert returned no id");
  return st.int64(0);
}

std::vector<SurfaceTextureRecord> Store::surface_textures(std::int64_t world_id) const {
  auto st = impl_->prepare(
      "SELECT id, world_id, surface, width_px, height_px, colour_sha256, colour_ext, sources_sha256, sources_ext, "
      "sources_json, updated_utc_ns FROM surface_textures WHERE world_id = ? ORDER BY surface");
  st.bind(1, world_id);
  std::vector<SurfaceTextureRecord> out;
  while (st.step()) {
    SurfaceTextureRecord t;
    t.id = st.int64(0);
    t.world_id = st.int64(1);
    t.surface = st.text(2);
    t.width_px = static_cast<int>(st.int64(3));
    t.height_px = static_cast<int>(st.int64(4));
    t.colour_sha256 = st.text(5);
    t.colour_ext = st.text(6);
    t.sources_sha256 = st.text(7);
    t.sources_ext = st.text(8);
    t.sources = st.json(9);
    t.updated_utc_ns = st.int64(10);
    out.push_back(std::move(t));
  }
  return out;
}

namespace {

constexpr std::string_view detection_columns =
    "id, frame_id, detector, label, score, x_min_px, y_min_px, x_max_px, y_max_px, meta_json";

DetectionRecord read_detection(const sql::Statement& st) {
  DetectionRecord d;
  d.id = st.int64(0);
  d.frame_id = st.int64(1);
  d.detector = st.text(2);
  d.label = st.text(3);
  d.score = st.real(4);
  d.x_min_px = st.real(5);
  d.y_min_px = st.real(6);
  d.x_max_px = st.real(7);
  d.y_max_px = st.real(8);
  d.meta = st.json(9);
  return d;
}

std::vector<TrackRecord> read_tracks(sql::Statement& st) {
  std::vector<TrackRecord> out;
  while (st.step()) {
    TrackRecord t;
    t.id = st.int64(0);
    t.session_id = st.int64(1);
    t.label = st.text(2);
    t.meta = st.json(3);
    out.push_back(std::move(t));
  }
  return out;
}

} // namespace

std::vector<DetectionRecord> Store::detections_of_frame(std::int64_t frame_id) const {
  auto st = impl_->prepare(fmt::format("SELECT {} FROM detections WHERE frame_id = ? ORDER BY id", detection_columns));
  st.bind(1, frame_id);
  std::vector<DetectionRecord> out;
  while (st.step()) out.push_back(read_detection(st));
  return out;
}

std::optional<DetectionRecord> Store::detection(std::int64_t id) const {
  auto st = impl_->prepare(fmt::format("SELECT {} FROM detections WHERE id = ?", detection_columns));
  st.bind(1, id);
  if (!st.step()) return std::nullopt;
  return read_detection(st);
}

std::vector<TrackRecord> Store::tracks() const {
  auto st = impl_->prepare("SELECT id, session_id, label, meta_json FROM tracks ORDER BY id");
  return read_tracks(st);
}

std::vector<TrackRecord> Store::tracks_of_session(std::int64_t session_id) const {
  auto st = impl_->prepare("SELECT id, session_id, label, meta_json FROM tracks WHERE session_id = ? ORDER BY id");
  st.bind(1, session_id);
  return read_tracks(st);
}

std::vector<TrackPointRecord> Store::track_points(std::int64_t track_id) const {
  auto st = impl_->prepare(
      "SELECT id, track_id, world_id, detection_id, host_ns, utc_ns, x_m, y_m, z_m, device_id, meta_json "
      "FROM track_points WHERE track_id = ? ORDER BY coalesce(utc_ns, host_ns), id");
  st.bind(1, track_id);
  std::vector<TrackPointRecord> out;
  while (st.step()) {
    TrackPointRecord p;
    p.id = st.int64(0);
    p.track_id = st.int64(1);
    p.world_id = st.int64(2);
    p.detection_id = st.opt_int64(3);
    p.host_ns = st.opt_int64(4);
    p.utc_ns = st.opt_int64(5);
    p.p_W_m = {st.real(6), st.real(7), st.real(8)};
    p.device_id = st.opt_int64(9);
    p.meta = st.json(10);
    out.push_back(std::move(p));
  }
  return out;
}

std::vector<GeoPoseRecord> Store::geo_poses_of_frame(std::int64_t frame_id) const {
  auto st = impl_->prepare(
      "SELECT id, frame_id, source, lat_deg, lon_deg, h_msl_m, h_ellipsoid_m, fix_utc_ns, horizontal_error_m, "
      "heading_deg, heading_ref, pitch_deg, roll_deg, meta_json FROM geo_poses WHERE frame_id = ? ORDER BY id");
  st.bind(1, frame_id);
  std::vector<GeoPoseRecord> out;
  while (st.step()) {
    GeoPoseRecord g;
    g.id = st.int64(0);
    g.frame_id = st.int64(1);
    g.source = geo_source_from(st.text(2));
    g.lat_deg = st.real(3);
    g.lon_deg = st.real(4);
    g.h_msl_m = st.opt_real(5);
    g.h_ellipsoid_m = st.opt_real(6);
    g.fix_utc_ns = st.opt_int64(7);
    g.horizontal_error_m = st.opt_real(8);
    g.heading_deg = st.opt_real(9);
    if (!st.is_null(10)) g.heading_true_north = st.text(10) == "true";
    g.pitch_deg = st.opt_real(11);
    g.roll_deg = st.opt_real(12);
    g.meta = st.json(13);
    out.push_back(g);
  }
  return out;
}

std::vector<std::string> Store::frame_image_hashes() const {
  auto st = impl_->prepare("SELECT image_sha256 FROM frames WHERE image_sha256 IS NOT NULL ORDER BY id");
  std::vector<std::string> out;
  while (st.step()) out.push_back(st.text(0));
  return out;
}

StoreInfo Store::info(bool verify_hashes) const {
  StoreInfo info;
  info.database = impl_->name;
  info.schema_version = impl_->version;
  for (const auto& t : table_names()) info.counts.push_back({t, impl_->scalar(fmt::format("SELECT count(*) FROM {}", t))});

  auto ss = impl_->prepare(
      "SELECT s.id, s.kind, s.label, s.started_utc_ns, s.ended_utc_ns, count(f.id), min(f.utc_ns), max(f.utc_ns) "
      "FROM sessions s LEFT JOIN frames f ON f.session_id = s.id GROUP BY s.id ORDER BY s.id");
  while (ss.step()) {
    info.sessions.push_back({ss.int64(0), ss.text(1), ss.text(2), ss.int64(3), ss.opt_int64(4), ss.int64(5),
                             ss.opt_int64(6), ss.opt_int64(7)});
  }

  // Every image the rows name, as the file names they must have.
  std::set<std::string> referenced;
  auto fr = impl_->prepare("SELECT image_sha256, image_ext FROM frames WHERE image_sha256 IS NOT NULL");
  while (fr.step()) referenced.insert(fr.text(0) + std::string(".") + fr.text(1));
  auto tx = impl_->prepare("SELECT colour_sha256, colour_ext, sources_sha256, sources_ext FROM surface_textures");
  while (tx.step()) {
    referenced.insert(tx.text(0) + std::string(".") + tx.text(1));
    referenced.insert(tx.text(2) + std::string(".") + tx.text(3));
  }

  std::set<std::string> present;
  std::error_code ec;
  if (fs::is_directory(impl_->images_dir, ec)) {
    for (auto it = fs::recursive_directory_iterator(impl_->images_dir, ec); !ec && it != fs::recursive_directory_iterator();
         it.increment(ec)) {
      if (!it->is_regular_file(ec)) continue;
      const std::string name = it->path().filename().string();
      if (name.rfind(".tmp-", 0) == 0) {
        ++info.temp_files;
        continue;
      }
      ++info.image_files;
      info.image_bytes += static_cast<std::int64_t>(it->file_size(ec));
      present.insert(name);
      if (!referenced.contains(name)) ++info.orphan_images;
    }
    if (ec) throw base::core::InputError(impl_->images_dir.string(), std::string("cannot list the image store: ") + ec.message());
  }
  for (const auto& name : referenced) {
    if (!present.contains(name)) {
      ++info.missing_images;
      continue;
    }
    if (verify_hashes) {
      const std::string hex = name.substr(0, 64);
      const fs::path p = impl_->images_dir / hex.substr(0, 2) / name;
      if (!fs::exists(p, ec) || sha256_file_hex(p) != hex) ++info.corrupt_images;
    }
  }
  // A file in the wrong shard directory is not where readers look: count it as missing.
  for (const auto& name : referenced) {
    if (present.contains(name) && !fs::exists(impl_->images_dir / name.substr(0, 2) / name, ec)) ++info.missing_images;
  }

  auto ic = impl_->prepare("PRAGMA integrity_check");
  std::string lines;
  while (ic.step()) {
    if (!lines.empty()) lines += '\n';
    lines += ic.text(0);
  }
  info.integrity_check = lines;
  auto fk = impl_->prepare("PRAGMA foreign_key_check");
  while (fk.step()) ++info.foreign_key_violations;
  return info;
}

std::string Store::quick_check() const {
  std::string found;
  try {
    auto qc = impl_->prepare("PRAGMA quick_check");
    while (qc.step()) {
      const std::string line = qc.text(0);
      if (line != "ok") found += (found.empty() ? "" : "; ") + line;
    }
    auto fk = impl_->prepare("PRAGMA foreign_key_check");
    std::int64_t violations = 0;
    while (fk.step()) ++violations;
    if (violations > 0) found += fmt::format("{}{} foreign key violations", found.empty() ? "" : "; ", violations);
  } catch (const base::core::InputError& e) {
    found += e.what();  // a page so damaged that the check itself fails
  }
  return found.substr(0, 2000);
}

} // namespace ave::ingest::store
