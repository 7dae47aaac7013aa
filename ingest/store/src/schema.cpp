// The AVE schema. Conventions: times are int64 ns with the clock in the name (host_ns, device_ns,
// utc_ns); units in column names (_m, _px, _deg); enums are TEXT with CHECK lists so a row is
// readable with the sqlite3 shell; JSON columns are checked with json_valid(). Append new steps;
// never edit a released one (databases in the field have already run it).
#include "schema.hpp"

namespace ave::ingest::store {

namespace {

constexpr std::string_view v1_sql = R"SQL(
CREATE TABLE sessions (
  id              INTEGER PRIMARY KEY,
  kind            TEXT NOT NULL CHECK (kind IN ('photo_ingest', 'live', 'replay', 'manual')),
  label           TEXT NOT NULL DEFAULT '',
  started_utc_ns  INTEGER NOT NULL,
  ended_utc_ns    INTEGER CHECK (ended_utc_ns IS NULL OR ended_utc_ns >= started_utc_ns),
  meta_json       TEXT NOT NULL DEFAULT '{}' CHECK (json_valid(meta_json))
) STRICT;

CREATE TABLE devices (
  id           INTEGER PRIMARY KEY,
  kind         TEXT NOT NULL CHECK (kind IN ('camera', 'phone', 'rig', 'imu', 'other')),
  make         TEXT NOT NULL DEFAULT '',
  model        TEXT NOT NULL DEFAULT '',
  serial       TEXT NOT NULL DEFAULT '',
  config_json  TEXT NOT NULL DEFAULT '{}' CHECK (json_valid(config_json)),
  UNIQUE (kind, make, model, serial)
) STRICT;

CREATE TABLE frames (
  id                INTEGER PRIMARY KEY,
  session_id        INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  device_id         INTEGER REFERENCES devices(id) ON DELETE SET NULL,
  source            TEXT NOT NULL CHECK (source IN ('photo', 'camera', 'replay', 'synthetic')),
  host_ns           INTEGER,
  device_ns         INTEGER,
  utc_ns            INTEGER,
  local_ns          INTEGER,
  utc_offset_min    INTEGER CHECK (utc_offset_min IS NULL OR utc_offset_min BETWEEN -1080 AND 1080),
  -- SHA-256 of the image file, 64 lower-case hex; the file is <db>.images/<2 hex>/<sha256>.<ext>.
  image_sha256      TEXT UNIQUE CHECK (image_sha256 IS NULL OR
                        (length(image_sha256) = 64 AND image_sha256 NOT GLOB '*[^0-9a-f]*')),
  image_ext         TEXT NOT NULL DEFAULT '' CHECK (length(image_ext) <= 8 AND image_ext NOT GLOB '*[^a-z0-9]*'),
  image_bytes       INTEGER CHECK (image_bytes IS NULL OR image_bytes >= 0),
  source_path       TEXT NOT NULL DEFAULT '',
  width_px          INTEGER CHECK (width_px IS NULL OR width_px > 0),
  height_px         INTEGER CHECK (height_px IS NULL OR height_px > 0),
  fx_px             REAL CHECK (fx_px IS NULL OR fx_px > 0),
  fy_px             REAL CHECK (fy_px IS NULL OR fy_px > 0),
  cx_px             REAL,
  cy_px             REAL,
  intrinsics_source TEXT,
  meta_json         TEXT NOT NULL DEFAULT '{}' CHECK (json_valid(meta_json)),
  created_utc_ns    INTEGER NOT NULL,
  CHECK ((image_sha256 IS NULL) = (image_ext = '')),
  CHECK ((fx_px IS NULL) = (fy_px IS NULL) AND (fx_px IS NULL) = (cx_px IS NULL) AND
         (fx_px IS NULL) = (cy_px IS NULL) AND (fx_px IS NULL) = (intrinsics_source IS NULL))
) STRICT;
CREATE INDEX frames_by_session_time ON frames(session_id, utc_ns);
CREATE INDEX frames_by_utc ON frames(utc_ns) WHERE utc_ns IS NOT NULL;
CREATE INDEX frames_by_device_time ON frames(device_id, device_ns) WHERE device_id IS NOT NULL;

-- A world frame W: the UTM grid of utm_zone shifted to the anchor (docs/ARCHITECTURE.md).
CREATE TABLE worlds (
  id              INTEGER PRIMARY KEY,
  name            TEXT NOT NULL UNIQUE,
  anchor_lat_deg  REAL NOT NULL CHECK (anchor_lat_deg BETWEEN -90 AND 90),
  anchor_lon_deg  REAL NOT NULL CHECK (anchor_lon_deg BETWEEN -180 AND 180),
  anchor_h_msl_m  REAL NOT NULL,
  utm_zone        INTEGER NOT NULL CHECK (utm_zone BETWEEN 0 AND 60),
  northern        INTEGER NOT NULL CHECK (northern IN (0, 1))
) STRICT;

-- T_W_C: camera (OpenCV axes) to world W; quaternion Hamilton (w, x, y, z), unit norm;
-- covariance: 36 little-endian IEEE doubles, row-major 6x6, rotation (rad) first then translation (m).
CREATE TABLE poses (
  id              INTEGER PRIMARY KEY,
  world_id        INTEGER NOT NULL REFERENCES worlds(id) ON DELETE CASCADE,
  frame_id        INTEGER REFERENCES frames(id) ON DELETE CASCADE,
  session_id      INTEGER REFERENCES sessions(id) ON DELETE CASCADE,
  source          TEXT NOT NULL CHECK (source IN ('exif', 'ekf', 'manual')),
  host_ns         INTEGER,
  utc_ns          INTEGER,
  x_m REAL NOT NULL, y_m REAL NOT NULL, z_m REAL NOT NULL,
  qw REAL NOT NULL, qx REAL NOT NULL, qy REAL NOT NULL, qz REAL NOT NULL,
  covariance      BLOB CHECK (covariance IS NULL OR length(covariance) = 288),
  created_utc_ns  INTEGER NOT NULL,
  CHECK (abs(qw*qw + qx*qx + qy*qy + qz*qz - 1.0) < 1e-6),
  CHECK (frame_id IS NOT NULL OR host_ns IS NOT NULL OR utc_ns IS NOT NULL)
) STRICT;
CREATE INDEX poses_by_frame ON poses(frame_id, source) WHERE frame_id IS NOT NULL;
CREATE INDEX poses_by_session_time ON poses(session_id, host_ns) WHERE session_id IS NOT NULL;

-- Geodetic camera positions as devices reported them (EXIF GPS, GNSS), before any world frame.
CREATE TABLE geo_poses (
  id                  INTEGER PRIMARY KEY,
  frame_id            INTEGER NOT NULL REFERENCES frames(id) ON DELETE CASCADE,
  source              TEXT NOT NULL CHECK (source IN ('exif', 'gnss', 'manual')),
  lat_deg             REAL NOT NULL CHECK (lat_deg BETWEEN -90 AND 90),
  lon_deg             REAL NOT NULL CHECK (lon_deg BETWEEN -180 AND 180),
  h_msl_m             REAL,
  h_ellipsoid_m       REAL,
  fix_utc_ns          INTEGER,
  horizontal_error_m  REAL CHECK (horizontal_error_m IS NULL OR horizontal_error_m >= 0),
  heading_deg         REAL CHECK (heading_deg IS NULL OR (heading_deg >= 0 AND heading_deg < 360)),
  heading_ref         TEXT CHECK (heading_ref IS NULL OR heading_ref IN ('true', 'magnetic')),
  pitch_deg           REAL CHECK (pitch_deg IS NULL OR pitch_deg BETWEEN -90 AND 90),
  roll_deg            REAL CHECK (roll_deg IS NULL OR roll_deg BETWEEN -180 AND 180),
  meta_json           TEXT NOT NULL DEFAULT '{}' CHECK (json_valid(meta_json)),
  CHECK ((heading_deg IS NULL) = (heading_ref IS NULL))
) STRICT;
CREATE INDEX geo_poses_by_frame ON geo_poses(frame_id);
CREATE INDEX geo_poses_by_position ON geo_poses(lat_deg, lon_deg);

CREATE TABLE detections (
  id        INTEGER PRIMARY KEY,
  frame_id  INTEGER NOT NULL REFERENCES frames(id) ON DELETE CASCADE,
  detector  TEXT NOT NULL,
  label     TEXT NOT NULL,
  score     REAL NOT NULL CHECK (score BETWEEN 0 AND 1),
  x_min_px  REAL NOT NULL, y_min_px REAL NOT NULL,
  x_max_px  REAL NOT NULL, y_max_px REAL NOT NULL,
  meta_json TEXT NOT NULL DEFAULT '{}' CHECK (json_valid(meta_json)),
  CHECK (x_max_px >= x_min_px AND y_max_px >= y_min_px)
) STRICT;
CREATE INDEX detections_by_frame ON detections(frame_id);
CREATE INDEX detections_by_label ON detections(label);

CREATE TABLE tracks (
  id          INTEGER PRIMARY KEY,
  session_id  INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  label       TEXT NOT NULL DEFAULT '',
  meta_json   TEXT NOT NULL DEFAULT '{}' CHECK (json_valid(meta_json))
) STRICT;
CREATE INDEX tracks_by_session ON tracks(session_id);

CREATE TABLE track_points (
  id            INTEGER PRIMARY KEY,
  track_id      INTEGER NOT NULL REFERENCES tracks(id) ON DELETE CASCADE,
  world_id      INTEGER NOT NULL REFERENCES worlds(id) ON DELETE CASCADE,
  detection_id  INTEGER REFERENCES detections(id) ON DELETE SET NULL,
  host_ns       INTEGER,
  utc_ns        INTEGER,
  x_m REAL NOT NULL, y_m REAL NOT NULL, z_m REAL NOT NULL,
  CHECK (host_ns IS NOT NULL OR utc_ns IS NOT NULL)
) STRICT;
CREATE INDEX track_points_by_track_time ON track_points(track_id, host_ns, utc_ns);
CREATE INDEX track_points_by_detection ON track_points(detection_id) WHERE detection_id IS NOT NULL;
)SQL";

// v2: textures baked from projected photos, per surface (a building by its OSM id, or the
// terrain) of a world. The colour image and the per-texel source map are files in the image
// store (content-addressed like frames' images); `sources_json` lists the frames the map indexes.
constexpr std::string_view v2_sql = R"SQL(
CREATE TABLE surface_textures (
  id              INTEGER PRIMARY KEY,
  world_id        INTEGER NOT NULL REFERENCES worlds(id) ON DELETE CASCADE,
  surface         TEXT NOT NULL CHECK (length(surface) BETWEEN 1 AND 64),
  width_px        INTEGER NOT NULL CHECK (width_px BETWEEN 1 AND 16384),
  height_px       INTEGER NOT NULL CHECK (height_px BETWEEN 1 AND 16384),
  colour_sha256   TEXT NOT NULL CHECK (length(colour_sha256) = 64),
  colour_ext      TEXT NOT NULL,
  sources_sha256  TEXT NOT NULL CHECK (length(sources_sha256) = 64),
  sources_ext     TEXT NOT NULL,
  sources_json    TEXT NOT NULL CHECK (json_valid(sources_json)),
  updated_utc_ns  INTEGER NOT NULL,
  UNIQUE (world_id, surface)
) STRICT;
-- The pinhole intrinsics a pose was aligned with, when they differ from the frame's (a manual
-- alignment that also adjusted the field of view); NULL: the frame's own.
ALTER TABLE poses ADD COLUMN fx_px REAL CHECK (fx_px IS NULL OR fx_px > 0);
ALTER TABLE poses ADD COLUMN fy_px REAL CHECK (fy_px IS NULL OR fy_px > 0);
ALTER TABLE poses ADD COLUMN cx_px REAL;
ALTER TABLE poses ADD COLUMN cy_px REAL;
)SQL";

// v3: what detection placement and tracking know beyond a position: a track point's covariance,
// velocity and the placement's flags (JSON, documented in docs/STORE.md), and which device saw it.
constexpr std::string_view v3_sql = R"SQL(
ALTER TABLE track_points ADD COLUMN meta_json TEXT NOT NULL DEFAULT '{}' CHECK (json_valid(meta_json));
ALTER TABLE track_points ADD COLUMN device_id INTEGER REFERENCES devices(id) ON DELETE SET NULL;
)SQL";

} // namespace

const std::vector<Migration>& migrations() {
  static const std::vector<Migration> steps{
      {1, "sessions, devices, frames, worlds, poses, geo_poses, detections, tracks, track_points", v1_sql},
      {2, "surface_textures (baked projections per building and terrain); intrinsics of a pose", v2_sql},
      {3, "track_points: covariance, velocity and placement flags (meta_json), device", v3_sql},
  };
  return steps;
}

} // namespace ave::ingest::store
