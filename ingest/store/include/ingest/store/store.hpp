#pragma once
// The AVE store: one SQLite database (schema in docs/STORE.md and src/schema.cpp) plus a directory
// of content-addressed images beside it (<db>.images/ab/abcdef...<64 hex>.<ext>). Every part of AVE
// writes through this API: the photo ingest now, the fusion EKF and the daemon later.
//
// Durability: WAL, synchronous=FULL, foreign keys on. An image file is made durable (temp file,
// fsync, rename, fsync of the directory) before the row that names it commits, so a crash at any
// point leaves at worst an orphan image file, never a row without its image.
//
// A Store is one connection; use it from one thread at a time. Several processes may open the same
// database (WAL; writers wait up to busy_timeout).
#include <array>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace ave::ingest::store {

// The schema version this code writes (PRAGMA user_version).
int current_schema_version();

enum class OpenMode {
  create_or_migrate,  // create the database if absent, migrate an older schema to the current one
  read_write,         // the database must exist at the current version
  read_only           // the database must exist at the current version; no writes at all
};

struct OpenOptions {
  OpenMode mode = OpenMode::create_or_migrate;
  std::chrono::milliseconds busy_timeout{10000};
};

// ---- records -------------------------------------------------------------------------------
// Times: int64 ns (CONVENTIONS.md). host_ns = CLOCK_MONOTONIC at arrival, device_ns = the device's
// own clock, utc_ns = UTC since the Unix epoch. Absent clocks are nullopt, never 0.

enum class SessionKind { photo_ingest, live, replay, manual };
struct SessionRecord {
  std::int64_t id = 0;  // set by the store
  SessionKind kind = SessionKind::manual;
  std::string label;
  std::int64_t started_utc_ns = 0;
  std::optional<std::int64_t> ended_utc_ns;
  nlohmann::json meta = nlohmann::json::object();
};

enum class DeviceKind { camera, phone, rig, imu, other };
struct DeviceRecord {
  DeviceKind kind = DeviceKind::camera;
  std::string make, model, serial;  // identity: (kind, make, model, serial) is unique
  nlohmann::json config = nlohmann::json::object();
};

enum class FrameSource { photo, camera, replay, synthetic };

// Pinhole intrinsics in pixels for the image as stored after applying the EXIF orientation.
struct FrameIntrinsics {
  double fx_px = 0, fy_px = 0, cx_px = 0, cy_px = 0;
  std::string source;  // how they were obtained, e.g. "focal_35mm_equivalent", "calibration"
};

struct FrameRecord {
  std::int64_t id = 0;  // set by the store
  std::int64_t session_id = 0;
  std::optional<std::int64_t> device_id;
  FrameSource source = FrameSource::photo;
  std::optional<std::int64_t> host_ns, device_ns, utc_ns;
  // The camera's local wall clock as if it were UTC (EXIF DateTimeOriginal), and its offset when known.
  std::optional<std::int64_t> local_ns;
  std::optional<int> utc_offset_min;
  std::optional<std::string> image_sha256;  // names an image put with put_image(); nullopt = no image
  std::string image_ext;                    // "jpg", "heic", ...; empty when no image
  std::optional<std::int64_t> image_bytes;
  std::string source_path;  // where the image came from, for people (not used to find it)
  std::optional<int> width_px, height_px;  // after orientation
  std::optional<FrameIntrinsics> intrinsics;
  nlohmann::json meta = nlohmann::json::object();
  std::int64_t created_utc_ns = 0;  // set by the store when 0
};

// A world frame W (CONVENTIONS.md, ARCHITECTURE.md): UTM grid of `utm_zone` shifted to the anchor.
struct WorldRecord {
  std::int64_t id = 0;
  std::string name;  // unique
  double anchor_lat_deg = 0, anchor_lon_deg = 0, anchor_h_msl_m = 0;
  int utm_zone = 0;  // 1..60, 0 = UPS
  bool northern = true;
};

enum class PoseSource { exif, ekf, manual };

// T_W_C: camera (OpenCV axes) to world W of `world_id`; quaternion Hamilton (w, x, y, z), unit norm.
struct PoseRecord {
  std::int64_t id = 0;
  std::int64_t world_id = 0;
  std::optional<std::int64_t> frame_id;  // the frame this is the pose of, when there is one
  std::optional<std::int64_t> session_id;
  PoseSource source = PoseSource::manual;
  std::optional<std::int64_t> host_ns, utc_ns;
  std::array<double, 3> p_W_m{};                 // x east, y grid north, z up
  std::array<double, 4> q_W_C{1.0, 0.0, 0.0, 0.0};  // w, x, y, z
  // 6x6 row-major covariance on the tangent space, rotation (rad) first then translation (m).
  std::optional<std::array<double, 36>> covariance;
  // The intrinsics this pose was aligned with when they differ from the frame's (a manual
  // alignment that adjusted the field of view); `source` is not stored (it is "pose").
  std::optional<FrameIntrinsics> intrinsics;
  std::int64_t created_utc_ns = 0;  // set by the store when 0
};

// A geodetic camera position as a device reported it (EXIF GPS, a GNSS fix): kept geodetic because
// it exists before (and independently of) any world frame W; a T_W_C pose with source 'exif' is
// derived from it once a world is chosen.
enum class GeoPoseSource { exif, gnss, manual };
struct GeoPoseRecord {
  std::int64_t id = 0;
  std::int64_t frame_id = 0;
  GeoPoseSource source = GeoPoseSource::exif;
  double lat_deg = 0, lon_deg = 0;  // WGS84
  std::optional<double> h_msl_m;    // orthometric (EXIF GPSAltitude from phones)
  std::optional<double> h_ellipsoid_m;
  std::optional<std::int64_t> fix_utc_ns;
  std::optional<double> horizontal_error_m;
  // Camera heading, clockwise from north, degrees [0, 360), with its reference (true/magnetic).
  std::optional<double> heading_deg;
  std::optional<bool> heading_true_north;
  std::optional<double> pitch_deg, roll_deg;  // people's convention (CONVENTIONS.md)
  nlohmann::json meta = nlohmann::json::object();
};

struct DetectionRecord {
  std::int64_t id = 0;
  std::int64_t frame_id = 0;
  std::string detector, label;
  double score = 0;  // [0, 1]
  double x_min_px = 0, y_min_px = 0, x_max_px = 0, y_max_px = 0;
  nlohmann::json meta = nlohmann::json::object();
};

struct TrackRecord {
  std::int64_t id = 0;
  std::int64_t session_id = 0;
  std::string label;
  nlohmann::json meta = nlohmann::json::object();
};

struct TrackPointRecord {
  std::int64_t id = 0;
  std::int64_t track_id = 0;
  std::int64_t world_id = 0;
  std::optional<std::int64_t> detection_id;
  std::optional<std::int64_t> host_ns, utc_ns;  // at least one
  std::array<double, 3> p_W_m{};
  std::optional<std::int64_t> device_id;  // the device whose frame gave this point
  // {"cov_W_m2": [9, row-major], "v_W_mps": [3], "placement": "terrain"|"roof"|"ground_plane",
  //  "range_check": "consistent"|"inconsistent"|"unknown", "confidence": 0..1} (schema v3)
  nlohmann::json meta = nlohmann::json::object();
};

// A texture baked from projected photos onto one surface of a world (schema v2): `surface` is the
// building's OSM id ("w123", "r45") or "terrain". The colour image and the per-texel source map are
// files of the image store (put_image); `sources` lists the frames the map's indices refer to.
struct SurfaceTextureRecord {
  std::int64_t id = 0;
  std::int64_t world_id = 0;
  std::string surface;
  int width_px = 0, height_px = 0;  // 1..16384
  std::string colour_sha256, colour_ext;
  std::string sources_sha256, sources_ext;
  nlohmann::json sources = nlohmann::json::array();  // [[frame_id, time_ns], ...]
  std::int64_t updated_utc_ns = 0;  // set by the store when 0
};

struct StoredImage {
  std::string sha256;  // 64 lower-case hex
  std::string ext;
  std::int64_t bytes = 0;
  bool written = false;  // false when a file with this content was already in the store
};

struct FrameInsert {
  std::int64_t frame_id = 0;  // the new frame, or the one already holding this image
  bool inserted = false;      // false: "already present"
};

struct TableCount {
  std::string table;
  std::int64_t rows = 0;
};

struct SessionSummary {
  std::int64_t id = 0;
  std::string kind, label;
  std::int64_t started_utc_ns = 0;
  std::optional<std::int64_t> ended_utc_ns;
  std::int64_t frames = 0;
  std::optional<std::int64_t> first_frame_utc_ns, last_frame_utc_ns;  // frames with a UTC time
};

struct StoreInfo {
  std::string database;
  int schema_version = 0;
  std::vector<TableCount> counts;
  std::vector<SessionSummary> sessions;
  std::int64_t image_files = 0, image_bytes = 0;
  std::int64_t orphan_images = 0;   // image files no frame names (a crash between file and row)
  std::int64_t temp_files = 0;      // leftover temporary files of interrupted writes
  std::int64_t missing_images = 0;  // frames whose image file is absent (must be 0)
  std::int64_t corrupt_images = 0;  // only with verify_hashes: files whose content does not match the name
  std::string integrity_check;      // "ok" or SQLite's messages
  std::int64_t foreign_key_violations = 0;
  bool ok() const;  // integrity ok, no FK violations, no missing or corrupt images
  nlohmann::json to_json() const;
};

class Store;

// A write transaction (BEGIN IMMEDIATE); rolls back on destruction unless committed.
class Transaction {
public:
  explicit Transaction(Store& store);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  // Throws ave::base::core::OutputError(database, why) when the commit fails (e.g. disk full); then nothing
  // of the transaction is stored.
  void commit();

private:
  Store* store_;
  bool done_ = false;
};

class Store {
public:
  // Opens (and per `options.mode` creates/migrates) the database at `db`. Throws ave::base::core::InputError
  // when the file is not an SQLite database, is not an AVE store, or has a schema newer than this
  // code (or older, for read_write/read_only); ave::base::core::OutputError when it cannot be created.
  static Store open(const std::filesystem::path& db, const OpenOptions& options = {});

  Store(Store&&) noexcept;
  Store& operator=(Store&&) noexcept;
  ~Store();

  const std::filesystem::path& database_path() const;
  // Whether a write transaction is open (false after SQLite ended one on an error).
  bool in_transaction() const;
  const std::filesystem::path& images_dir() const;  // <db dir>/<db file name>.images
  int schema_version() const;

  // The path an image with this hash and extension has (whether or not it exists).
  std::filesystem::path image_path(std::string_view sha256_hex, std::string_view ext) const;

  // Copies bytes into the image directory under their SHA-256 (temp file, fsync, rename, fsync of
  // the directory). `ext` is lower-cased, without the dot, [a-z0-9]{1,8}. Idempotent: an existing
  // file with the same name is kept. Throws ave::base::core::OutputError(path, why) when it cannot be written
  // whole (e.g. disk full); the temporary file is then removed.
  StoredImage put_image(std::span<const std::uint8_t> bytes, std::string_view ext);

  // Writes; each must be called inside a Transaction (throws std::logic_error otherwise), so a
  // caller groups one item's rows atomically. Constraint violations throw ave::base::core::InputError naming
  // the table; I/O failures ave::base::core::OutputError naming the database.
  std::int64_t add_session(const SessionRecord& session);
  void end_session(std::int64_t session_id, std::int64_t ended_utc_ns);
  // Ends the live sessions a killed daemon left open (no end time): at their last frame's or
  // pose's UTC time (their start when they have none), with "interrupted": true in their meta.
  // Returns how many. Only the daemon that owns the store calls it, at its start. In a transaction.
  std::int64_t end_interrupted_sessions();
  std::int64_t upsert_device(const DeviceRecord& device);  // existing id when already known
  // Inserts a frame; when its image_sha256 is already present, inserts nothing and returns the
  // existing frame with inserted = false. The image must have been put with put_image() first.
  FrameInsert add_frame(const FrameRecord& frame);
  std::int64_t add_world(const WorldRecord& world);
  std::int64_t add_pose(const PoseRecord& pose);
  std::int64_t add_geo_pose(const GeoPoseRecord& pose);
  std::int64_t add_detection(const DetectionRecord& detection);
  std::int64_t add_track(const TrackRecord& track);
  std::int64_t add_track_point(const TrackPointRecord& point);
  // Adds or replaces (by world and surface) a baked texture; its files must have been put first.
  std::int64_t upsert_surface_texture(const SurfaceTextureRecord& texture);

  // Reads.
  std::optional<FrameRecord> frame(std::int64_t id) const;
  std::optional<FrameRecord> frame_by_image(std::string_view sha256_hex) const;
  std::vector<FrameRecord> frames_of_session(std::int64_t session_id) const;  // by id
  std::vector<PoseRecord> poses_of_frame(std::int64_t frame_id) const;
  std::vector<GeoPoseRecord> geo_poses_of_frame(std::int64_t frame_id) const;
  std::vector<std::string> frame_image_hashes() const;  // every frame's image hash, by frame id
  std::vector<FrameRecord> frames_after(std::int64_t after_frame_id) const;  // id > after, by id
  std::vector<PoseRecord> poses_after(std::int64_t after_pose_id) const;     // id > after, by id
  std::vector<WorldRecord> worlds() const;                                    // by id
  std::vector<SurfaceTextureRecord> surface_textures(std::int64_t world_id) const;  // by surface
  std::vector<DetectionRecord> detections_of_frame(std::int64_t frame_id) const;    // by id
  std::optional<DetectionRecord> detection(std::int64_t id) const;
  std::vector<TrackRecord> tracks() const;                                          // by id
  std::vector<TrackRecord> tracks_of_session(std::int64_t session_id) const;        // by id
  // A track's points ordered by time (utc_ns, else host_ns), then id.
  std::vector<TrackPointRecord> track_points(std::int64_t track_id) const;

  // Counts, sessions, image store size, orphans, PRAGMA integrity_check and foreign_key_check.
  // With verify_hashes every image file is re-hashed (reads them all).
  StoreInfo info(bool verify_hashes = false) const;
  // SQLite's quick_check (the structure of every page, not the indexes' contents) and the foreign
  // keys: "" when both are clean, else what they found. Reads the whole file once. Run before
  // writing into a store that already existed, so a damaged one is refused, not written into.
  std::string quick_check() const;

  struct Impl;

private:
  explicit Store(std::unique_ptr<Impl> impl);
  friend class Transaction;
  std::unique_ptr<Impl> impl_;
};

const char* to_string(SessionKind kind);
const char* to_string(DeviceKind kind);
const char* to_string(FrameSource source);
const char* to_string(PoseSource source);
const char* to_string(GeoPoseSource source);

// Current UTC time, ns since the Unix epoch.
std::int64_t utc_now_ns();

} // namespace ave::ingest::store
