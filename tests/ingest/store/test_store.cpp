// The store: schema creation and migration, PRAGMAs, refusing foreign/newer databases, frames with
// content-addressed images and deduplication, poses, detections, tracks, and what info() reports.
#include "ave/base/core/error.hpp"
#include "ingest/store/sha256.hpp"
#include "ingest/store/store.hpp"

#include "test_support.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <fstream>
#include <memory>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using namespace ave::ingest::store;

struct RawDb {
  explicit RawDb(const fs::path& p) {
    sqlite3* raw = nullptr;
    const int rc = sqlite3_open(p.c_str(), &raw);
    db.reset(raw);
    if (rc != SQLITE_OK) throw std::runtime_error("sqlite3_open failed");
  }
  void exec(const std::string& sql) {
    char* err = nullptr;
    const int rc = sqlite3_exec(db.get(), sql.c_str(), nullptr, nullptr, &err);
    std::unique_ptr<char, decltype(&sqlite3_free)> owned(err, &sqlite3_free);
    if (rc != SQLITE_OK) throw std::runtime_error(sql + std::string(": ") + (err ? err : "?"));
  }
  bool try_exec(const std::string& sql) {
    return sqlite3_exec(db.get(), sql.c_str(), nullptr, nullptr, nullptr) == SQLITE_OK;
  }
  std::string text(const std::string& sql) {
    sqlite3_stmt* raw = nullptr;
    if (sqlite3_prepare_v2(db.get(), sql.c_str(), -1, &raw, nullptr) != SQLITE_OK) throw std::runtime_error(sql);
    std::unique_ptr<sqlite3_stmt, decltype(&sqlite3_finalize)> st(raw, &sqlite3_finalize);
    if (sqlite3_step(st.get()) != SQLITE_ROW) return "";
    const unsigned char* t = sqlite3_column_text(st.get(), 0);
    return t ? reinterpret_cast<const char*>(t) : "";
  }
  std::unique_ptr<sqlite3, decltype(&sqlite3_close)> db{nullptr, &sqlite3_close};
};

std::vector<std::uint8_t> bytes_of(const std::string& s) { return {s.begin(), s.end()}; }

std::int64_t new_session(Store& store) {
  Transaction tx(store);
  SessionRecord s;
  s.kind = SessionKind::manual;
  s.label = "test";
  s.started_utc_ns = 1'700'000'000'000'000'000;
  const auto id = store.add_session(s);
  tx.commit();
  return id;
}

FrameRecord frame_with(const StoredImage& img, std::int64_t session) {
  FrameRecord f;
  f.session_id = session;
  f.source = FrameSource::photo;
  f.utc_ns = 1'700'000'000'500'000'000;
  f.image_sha256 = img.sha256;
  f.image_ext = img.ext;
  f.image_bytes = img.bytes;
  f.width_px = 4000;
  f.height_px = 3000;
  f.intrinsics = FrameIntrinsics{3000, 3000, 2000, 1500, "focal_35mm_equivalent"};
  f.meta = {{"make", "Test"}};
  return f;
}

std::int64_t count(const Store& store, const std::string& table) {
  for (const auto& c : store.info().counts)
    if (c.table == table) return c.rows;
  return -1;
}

TEST(StoreSchema, CreatesCurrentSchemaWithDurablePragmas) {
  ave::test::ScratchDir dir;
  const auto db = dir / "ave.db";
  {
    Store store = Store::open(db);
    EXPECT_EQ(store.schema_version(), current_schema_version());
    EXPECT_EQ(store.images_dir(), dir / "ave.db.images");
  }
  RawDb raw(db);
  EXPECT_EQ(raw.text("PRAGMA journal_mode"), "wal");  // persistent in the file
  EXPECT_EQ(raw.text("PRAGMA user_version"), std::to_string(current_schema_version()));
  EXPECT_EQ(raw.text("PRAGMA application_id"), std::to_string(0x41564531));
  for (const char* t : {"sessions", "devices", "frames", "worlds", "poses", "geo_poses", "detections", "tracks", "track_points"})
    EXPECT_EQ(raw.text(std::string("SELECT count(*) FROM sqlite_schema WHERE type='table' AND name='") + t + "'"), "1") << t;
  EXPECT_EQ(raw.text("SELECT count(*) FROM sqlite_schema WHERE type='index' AND name='frames_by_session_time'"), "1");
}

TEST(StoreSchema, MigratesFromVersionZeroAndReopens) {
  ave::test::ScratchDir dir;
  const auto db = dir / "old.db";
  {
    RawDb raw(db);  // an empty SQLite database: user_version 0, no tables
    raw.exec("PRAGMA user_version = 0");
    EXPECT_EQ(raw.text("PRAGMA user_version"), "0");
  }
  {
    Store store = Store::open(db);
    EXPECT_EQ(store.schema_version(), current_schema_version());
    const auto sid = new_session(store);
    const auto img = store.put_image(bytes_of("image one"), "jpg");
    Transaction tx(store);
    EXPECT_TRUE(store.add_frame(frame_with(img, sid)).inserted);
    tx.commit();
  }
  OpenOptions ro;
  ro.mode = OpenMode::read_only;
  const Store again = Store::open(db, ro);
  EXPECT_EQ(again.schema_version(), current_schema_version());
  EXPECT_EQ(count(again, "frames"), 1);
  const StoreInfo info = again.info(true);
  EXPECT_TRUE(info.ok()) << info.to_json().dump();
}

TEST(StoreSchema, RefusesANewerSchema) {
  ave::test::ScratchDir dir;
  const auto db = dir / "new.db";
  { Store store = Store::open(db); }
  {
    RawDb raw(db);
    raw.exec(std::string("PRAGMA user_version = ") + std::to_string(current_schema_version() + 1));
  }
  try {
    Store::open(db);
    FAIL() << "opened a newer schema";
  } catch (const ave::base::core::InputError& e) {
    EXPECT_EQ(e.input(), db.string());
    EXPECT_NE(std::string(e.what()).find("newer"), std::string::npos) << e.what();
  }
  RawDb raw(db);
  EXPECT_EQ(raw.text("PRAGMA user_version"), std::to_string(current_schema_version() + 1));  // untouched
}

TEST(StoreSchema, RefusesAnotherProgramsDatabaseAndLeavesItAlone) {
  ave::test::ScratchDir dir;
  const auto db = dir / "other.db";
  {
    RawDb raw(db);
    raw.exec("CREATE TABLE sessions (x); INSERT INTO sessions VALUES (42)");
  }
  EXPECT_THROW(Store::open(db), ave::base::core::InputError);
  RawDb raw(db);
  EXPECT_EQ(raw.text("SELECT x FROM sessions"), "42");
  EXPECT_EQ(raw.text("PRAGMA user_version"), "0");
  EXPECT_EQ(raw.text("SELECT count(*) FROM sqlite_schema"), "1");
}

TEST(StoreSchema, RefusesAFileThatIsNotADatabase) {
  ave::test::ScratchDir dir;
  const auto db = dir / "junk.db";
  {
    std::ofstream out(db, std::ios::binary);
    out << std::string(4096, 'J');
  }
  try {
    Store::open(db);
    FAIL();
  } catch (const ave::base::core::InputError& e) {
    EXPECT_EQ(e.input(), db.string());
  }
  OpenOptions rw;
  rw.mode = OpenMode::read_write;
  EXPECT_THROW(Store::open(dir / "absent.db", rw), ave::base::core::InputError);
  EXPECT_FALSE(fs::exists(dir / "absent.db"));
}

TEST(StoreSchema, ReadOnlyRequiresCurrentVersionAndRefusesWrites) {
  ave::test::ScratchDir dir;
  const auto db = dir / "v0.db";
  { RawDb raw(db); raw.exec("PRAGMA user_version = 0"); }
  OpenOptions ro;
  ro.mode = OpenMode::read_only;
  EXPECT_THROW(Store::open(db, ro), ave::base::core::InputError);  // would need a migration
  { Store store = Store::open(db); }
  Store store = Store::open(db, ro);
  EXPECT_THROW(Transaction tx(store), std::logic_error);
  EXPECT_THROW(store.put_image(bytes_of("x"), "jpg"), std::logic_error);
}

TEST(StoreFrames, ADatabaseNamedByARelativePathStoresImagesBesideIt) {
  // `aved replay LOG --db out.sqlite` from the working directory: the image store's parent
  // chain ends at "" rather than "/", which once recursed without end.
  ave::test::ScratchDir dir;
  const fs::path previous = fs::current_path();
  fs::current_path(dir.path());
  {
    Store store = Store::open("relative.db");
    const StoredImage img = store.put_image(bytes_of("a photo"), "jpg");
    EXPECT_TRUE(img.written);
    EXPECT_TRUE(fs::exists(dir / "relative.db.images" / img.sha256.substr(0, 2) / (img.sha256 + ".jpg")));
  }
  fs::current_path(previous);
}

TEST(StoreFrames, ImageIsContentAddressedAndFramesAreNotDuplicated) {
  ave::test::ScratchDir dir;
  Store store = Store::open(dir / "s.db");
  const auto sid = new_session(store);
  const auto data = bytes_of("the same photo");
  const StoredImage a = store.put_image(data, "JPG");
  EXPECT_TRUE(a.written);
  EXPECT_EQ(a.ext, "jpg");
  EXPECT_EQ(a.sha256, sha256_hex(data));
  const fs::path file = store.image_path(a.sha256, "jpg");
  EXPECT_EQ(file, dir / "s.db.images" / a.sha256.substr(0, 2) / (a.sha256 + ".jpg"));
  ASSERT_TRUE(fs::exists(file));
  EXPECT_EQ(sha256_file_hex(file), a.sha256);
  const StoredImage b = store.put_image(data, "jpg");
  EXPECT_FALSE(b.written);

  FrameInsert first, second;
  {
    Transaction tx(store);
    first = store.add_frame(frame_with(a, sid));
    second = store.add_frame(frame_with(a, sid));
    tx.commit();
  }
  EXPECT_TRUE(first.inserted);
  EXPECT_FALSE(second.inserted);
  EXPECT_EQ(first.frame_id, second.frame_id);
  EXPECT_EQ(count(store, "frames"), 1);

  const auto f = store.frame_by_image(a.sha256);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->session_id, sid);
  EXPECT_EQ(f->utc_ns, 1'700'000'000'500'000'000);
  EXPECT_FALSE(f->host_ns);
  ASSERT_TRUE(f->intrinsics);
  EXPECT_DOUBLE_EQ(f->intrinsics->cx_px, 2000);
  EXPECT_EQ(f->intrinsics->source, "focal_35mm_equivalent");
  EXPECT_EQ(f->meta["make"], "Test");
  EXPECT_EQ(store.frames_of_session(sid).size(), 1u);
}

TEST(StoreFrames, RowsNeedTheirImageAndATransaction) {
  ave::test::ScratchDir dir;
  Store store = Store::open(dir / "s.db");
  const auto sid = new_session(store);
  StoredImage ghost{sha256_hex(bytes_of("never stored")), "jpg", 12, false};
  {
    Transaction tx(store);
    EXPECT_THROW(store.add_frame(frame_with(ghost, sid)), std::logic_error);
  }
  const StoredImage img = store.put_image(bytes_of("stored"), "jpg");
  EXPECT_THROW(store.add_frame(frame_with(img, sid)), std::logic_error);  // no transaction
  FrameRecord bad = frame_with(img, sid);
  bad.image_sha256 = "XYZ";
  Transaction tx(store);
  EXPECT_THROW(store.add_frame(bad), ave::base::core::InputError);
}

TEST(StoreFrames, RollbackOnDestructionStoresNothing) {
  ave::test::ScratchDir dir;
  Store store = Store::open(dir / "s.db");
  const auto sid = new_session(store);
  const StoredImage img = store.put_image(bytes_of("rolled back"), "jpg");
  {
    Transaction tx(store);
    store.add_frame(frame_with(img, sid));
    // no commit: as if an exception left the scope
  }
  EXPECT_EQ(count(store, "frames"), 0);
  const StoreInfo info = store.info();
  EXPECT_EQ(info.orphan_images, 1);  // the file stays; db info reports it
  EXPECT_TRUE(info.ok());
}

TEST(StoreFrames, ConstraintsRejectBadRows) {
  ave::test::ScratchDir dir;
  Store store = Store::open(dir / "s.db");
  const auto sid = new_session(store);
  const StoredImage img = store.put_image(bytes_of("c"), "jpg");
  {
    Transaction tx(store);
    FrameRecord f = frame_with(img, sid);
    f.width_px = -4;
    EXPECT_THROW(store.add_frame(f), ave::base::core::InputError);
    f = frame_with(img, sid);
    f.session_id = 9999;  // foreign key
    EXPECT_THROW(store.add_frame(f), ave::base::core::InputError);
    f = frame_with(img, sid);
    f.utc_offset_min = 5000;
    EXPECT_THROW(store.add_frame(f), ave::base::core::InputError);
  }
  RawDb raw(dir / "s.db");
  raw.exec("PRAGMA foreign_keys = ON");
  EXPECT_FALSE(raw.try_exec("INSERT INTO sessions (kind, started_utc_ns) VALUES ('bogus', 0)"));
  EXPECT_FALSE(raw.try_exec("INSERT INTO sessions (kind, started_utc_ns, ended_utc_ns) VALUES ('live', 10, 5)"));
  EXPECT_FALSE(raw.try_exec("INSERT INTO sessions (kind, started_utc_ns, meta_json) VALUES ('live', 10, '{not json')"));
  EXPECT_TRUE(raw.try_exec("INSERT INTO sessions (kind, started_utc_ns) VALUES ('live', 10)"));
}

TEST(StorePoses, PoseRoundTripWithCovarianceAndChecks) {
  ave::test::ScratchDir dir;
  Store store = Store::open(dir / "s.db");
  const auto sid = new_session(store);
  const StoredImage img = store.put_image(bytes_of("posed"), "jpg");
  Transaction tx(store);
  const auto fid = store.add_frame(frame_with(img, sid)).frame_id;
  WorldRecord w;
  w.name = "town";
  w.anchor_lat_deg = 48.1;
  w.anchor_lon_deg = 11.5;
  w.anchor_h_msl_m = 520;
  w.utm_zone = 32;
  const auto wid = store.add_world(w);

  PoseRecord p;
  p.world_id = wid;
  p.frame_id = fid;
  p.session_id = sid;
  p.source = PoseSource::ekf;
  p.host_ns = 123;
  p.p_W_m = {1.5, -2.25, 3.0};
  p.q_W_C = {0.5, 0.5, -0.5, 0.5};
  std::array<double, 36> cov{};
  for (std::size_t i = 0; i < 36; ++i) cov[i] = static_cast<double>(i) * 0.125;
  p.covariance = cov;
  store.add_pose(p);

  PoseRecord bad = p;
  bad.q_W_C = {1, 1, 0, 0};  // not unit
  EXPECT_THROW(store.add_pose(bad), ave::base::core::InputError);
  bad = p;
  bad.world_id = 77;
  EXPECT_THROW(store.add_pose(bad), ave::base::core::InputError);
  bad = p;
  bad.frame_id.reset();
  bad.host_ns.reset();
  EXPECT_THROW(store.add_pose(bad), ave::base::core::InputError);  // a pose needs a frame or a time

  GeoPoseRecord g;
  g.frame_id = fid;
  g.lat_deg = 48.137;
  g.lon_deg = 11.575;
  g.h_msl_m = 519.5;
  g.heading_deg = 271.5;
  g.heading_true_north = true;
  store.add_geo_pose(g);
  GeoPoseRecord badg = g;
  badg.lat_deg = 91;
  EXPECT_THROW(store.add_geo_pose(badg), ave::base::core::InputError);
  badg = g;
  badg.heading_deg = 360.0;
  EXPECT_THROW(store.add_geo_pose(badg), ave::base::core::InputError);
  tx.commit();

  const auto poses = store.poses_of_frame(fid);
  ASSERT_EQ(poses.size(), 1u);
  EXPECT_EQ(poses[0].source, PoseSource::ekf);
  EXPECT_EQ(poses[0].p_W_m, p.p_W_m);
  EXPECT_EQ(poses[0].q_W_C, p.q_W_C);
  ASSERT_TRUE(poses[0].covariance);
  EXPECT_EQ(*poses[0].covariance, cov);
  EXPECT_EQ(poses[0].host_ns, 123);
  const auto geo = store.geo_poses_of_frame(fid);
  ASSERT_EQ(geo.size(), 1u);
  EXPECT_DOUBLE_EQ(geo[0].lat_deg, 48.137);
  EXPECT_EQ(geo[0].h_msl_m, 519.5);
  EXPECT_FALSE(geo[0].h_ellipsoid_m);
  EXPECT_EQ(geo[0].heading_true_north, true);
}

TEST(StoreTracks, DetectionsTracksAndPoints) {
  ave::test::ScratchDir dir;
  Store store = Store::open(dir / "s.db");
  const auto sid = new_session(store);
  const StoredImage img = store.put_image(bytes_of("tracked"), "png");
  Transaction tx(store);
  const auto fid = store.add_frame(frame_with(img, sid)).frame_id;
  WorldRecord w;
  w.name = "w";
  w.utm_zone = 33;
  const auto wid = store.add_world(w);
  DetectionRecord d;
  d.frame_id = fid;
  d.detector = "yolo";
  d.label = "car";
  d.score = 0.9;
  d.x_min_px = 10;
  d.y_min_px = 20;
  d.x_max_px = 110;
  d.y_max_px = 80;
  const auto did = store.add_detection(d);
  DetectionRecord bad = d;
  bad.score = 1.5;
  EXPECT_THROW(store.add_detection(bad), ave::base::core::InputError);
  bad = d;
  bad.x_max_px = 5;
  EXPECT_THROW(store.add_detection(bad), ave::base::core::InputError);
  TrackRecord t;
  t.session_id = sid;
  t.label = "car 1";
  const auto tid = store.add_track(t);
  TrackPointRecord tp;
  tp.track_id = tid;
  tp.world_id = wid;
  tp.detection_id = did;
  tp.utc_ns = 5;
  tp.p_W_m = {1, 2, 3};
  store.add_track_point(tp);
  tp.utc_ns.reset();
  EXPECT_THROW(store.add_track_point(tp), ave::base::core::InputError);  // needs a time
  tx.commit();
  EXPECT_EQ(count(store, "detections"), 1);
  EXPECT_EQ(count(store, "tracks"), 1);
  EXPECT_EQ(count(store, "track_points"), 1);
  EXPECT_EQ(store.info().foreign_key_violations, 0);
}

TEST(StoreInfoTest, CountsOrphansMissingAndCorruptImages) {
  ave::test::ScratchDir dir;
  Store store = Store::open(dir / "s.db");
  const auto sid = new_session(store);
  const StoredImage kept = store.put_image(bytes_of("kept image"), "jpg");
  const StoredImage lost = store.put_image(bytes_of("lost image"), "jpg");
  const StoredImage hurt = store.put_image(bytes_of("hurt image"), "jpg");
  store.put_image(bytes_of("orphan image"), "jpg");
  {
    Transaction tx(store);
    store.add_frame(frame_with(kept, sid));
    store.add_frame(frame_with(lost, sid));
    store.add_frame(frame_with(hurt, sid));
    EXPECT_THROW(Transaction again(store), std::logic_error);
    tx.commit();
  }
  StoreInfo info = store.info(true);
  EXPECT_TRUE(info.ok()) << info.to_json().dump();
  EXPECT_EQ(info.image_files, 4);
  EXPECT_EQ(info.orphan_images, 1);
  EXPECT_EQ(info.image_bytes, 10 + 10 + 10 + 12);
  ASSERT_EQ(info.sessions.size(), 1u);
  EXPECT_EQ(info.sessions[0].frames, 3);
  EXPECT_EQ(info.sessions[0].first_frame_utc_ns, 1'700'000'000'500'000'000);

  fs::remove(store.image_path(lost.sha256, "jpg"));
  {
    std::ofstream out(store.image_path(hurt.sha256, "jpg"), std::ios::binary | std::ios::trunc);
    out << "HURT image";  // same size, different content
  }
  fs::create_directories(store.images_dir() / "ab");
  std::ofstream(store.images_dir() / "ab" / ".tmp-leftover").put('x');  // an interrupted put_image
  info = store.info(false);
  EXPECT_EQ(info.missing_images, 1);
  EXPECT_EQ(info.corrupt_images, 0);  // not re-hashed
  EXPECT_FALSE(info.ok());
  info = store.info(true);
  EXPECT_EQ(info.corrupt_images, 1);
  EXPECT_EQ(info.temp_files, 1);
  EXPECT_EQ(info.integrity_check, "ok");
  const auto j = info.to_json();
  EXPECT_EQ(j["images"]["missing"], 1);
  EXPECT_EQ(j["counts"]["frames"], 3);
  EXPECT_EQ(j["ok"], false);
}

TEST(StoreSessions, DevicesAreUpsertedAndSessionsEnd) {
  ave::test::ScratchDir dir;
  Store store = Store::open(dir / "s.db");
  const auto sid = new_session(store);
  Transaction tx(store);
  DeviceRecord d;
  d.make = "Apple";
  d.model = "iPhone 12";
  const auto a = store.upsert_device(d);
  const auto b = store.upsert_device(d);
  d.model = "iPhone 13";
  const auto c = store.upsert_device(d);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  store.end_session(sid, 1'700'000'001'000'000'000);
  EXPECT_THROW(store.end_session(sid + 100, 1'700'000'001'000'000'000), ave::base::core::InputError);
  EXPECT_THROW(store.end_session(sid, 5), ave::base::core::InputError);  // before its start
  tx.commit();
  EXPECT_EQ(count(store, "devices"), 2);
  EXPECT_EQ(store.info().sessions.at(0).ended_utc_ns, 1'700'000'001'000'000'000);
}

} // namespace

namespace {

TEST(StoreTracks, DetectionsTracksAndPointsRoundTripInTimeOrder) {
  ave::test::ScratchDir dir;
  Store store = Store::open(dir / "s.db");
  const auto sid = new_session(store);
  const StoredImage img = store.put_image(bytes_of("people"), "jpg");
  Transaction tx(store);
  const auto fid = store.add_frame(frame_with(img, sid)).frame_id;
  WorldRecord w;
  w.name = "square";
  w.anchor_lat_deg = 43.7;
  w.anchor_lon_deg = 7.42;
  w.utm_zone = 32;
  const auto wid = store.add_world(w);

  DetectionRecord d;
  d.frame_id = fid;
  d.detector = "yolox_nano.onnx";
  d.label = "person";
  d.score = 0.8;
  d.x_min_px = 10, d.y_min_px = 20, d.x_max_px = 40, d.y_max_px = 110;
  d.meta = {{"placement", "placed"}};
  const auto did = store.add_detection(d);
  DetectionRecord inverted = d;
  inverted.x_max_px = 5;
  EXPECT_THROW(store.add_detection(inverted), ave::base::core::InputError);

  TrackRecord t;
  t.session_id = sid;
  t.label = "person";
  const auto tid = store.add_track(t);
  // Added out of time order; read back by time.
  for (const std::int64_t utc : {3'000, 1'000, 2'000}) {
    TrackPointRecord p;
    p.track_id = tid;
    p.world_id = wid;
    p.utc_ns = utc;
    p.p_W_m = {double(utc) / 1000, 0, 5};
    if (utc == 2'000) p.detection_id = did;
    p.meta = {{"cov_W_m2", {0.04, 0, 0, 0, 0.04, 0, 0, 0, 0.01}}, {"range_check", "consistent"}};
    store.add_track_point(p);
  }
  tx.commit();

  const auto dets = store.detections_of_frame(fid);
  ASSERT_EQ(dets.size(), 1u);
  EXPECT_EQ(dets[0].label, "person");
  EXPECT_DOUBLE_EQ(dets[0].y_max_px, 110);
  EXPECT_EQ(dets[0].meta["placement"], "placed");
  EXPECT_EQ(store.detection(did)->detector, "yolox_nano.onnx");
  EXPECT_FALSE(store.detection(did + 100).has_value());

  ASSERT_EQ(store.tracks().size(), 1u);
  EXPECT_EQ(store.tracks_of_session(sid).size(), 1u);
  EXPECT_TRUE(store.tracks_of_session(sid + 1).empty());
  const auto points = store.track_points(tid);
  ASSERT_EQ(points.size(), 3u);
  EXPECT_EQ(points[0].utc_ns, 1'000);
  EXPECT_EQ(points[1].utc_ns, 2'000);
  EXPECT_EQ(points[2].utc_ns, 3'000);
  EXPECT_EQ(points[1].detection_id, did);
  EXPECT_FALSE(points[0].detection_id.has_value());
  EXPECT_DOUBLE_EQ(points[2].p_W_m[0], 3.0);
  EXPECT_EQ(points[0].meta["cov_W_m2"].size(), 9u);
  EXPECT_EQ(points[0].meta["range_check"], "consistent");
}

} // namespace

namespace {

// Issue 14, case 10: a row whose JSON SQLite takes but a JSON reader refuses (a raw CR in a
// string) is bad input naming the store and the column, not a fault that ends the program.
TEST(StoreFrames, StoredJsonThatDoesNotParseIsBadInputNamingTheColumn) {
  ave::test::ScratchDir dir;
  {
    Store store = Store::open(dir / "s.db");
    const auto sid = new_session(store);
    const StoredImage img = store.put_image(bytes_of("a photo"), "jpg");
    Transaction tx(store);
    store.add_frame(frame_with(img, sid));
    tx.commit();
  }
  RawDb raw(dir / "s.db");
  // As a damaged or hand-edited file would hold it: past the CHECK that guards writes.
  raw.exec("PRAGMA ignore_check_constraints = ON");
  raw.exec("UPDATE frames SET meta_json = '{\"make\": \"A' || char(13) || 'B\"}'");
  const Store store = Store::open(dir / "s.db", {OpenMode::read_only});
  try {
    store.frames_after(0);
    FAIL() << "read a row whose JSON does not parse";
  } catch (const ave::base::core::InputError& e) {
    EXPECT_EQ(e.input(), (dir / "s.db").string());
    EXPECT_NE(std::string(e.what()).find("meta_json"), std::string::npos) << e.what();
  }
}

} // namespace
