// ave_track_export: tracks from a real store (made here) to CoT and GeoJSON, checked against
// WorldFrame, GeographicLib's geodesic azimuths, the geoid, expat and nlohmann::json; and the CLI.
#include "ingest/track_export/cot.hpp"
#include "ingest/track_export/geojson.hpp"
#include "ingest/track_export/track_export.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/geo/geoid.hpp"
#include "ave/base/geo/world_frame.hpp"
#include "ingest/store/store.hpp"
#include "test_support.hpp"

#include <GeographicLib/Geodesic.hpp>
#include <expat.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
namespace te = ave::ingest::track_export;
using ave::ingest::store::Store;

// ---- a small DOM over expat, so "valid XML" is what a real parser accepts -------------------

struct XmlNode {
  std::string name;
  std::map<std::string, std::string> attrs;
  std::string text;
  std::vector<XmlNode> children;
  const XmlNode* child(const std::string& n) const {
    for (const auto& c : children)
      if (c.name == n) return &c;
    return nullptr;
  }
};

struct XmlBuilder {
  XmlNode root;
  std::vector<XmlNode*> stack;
};

void on_start(void* user, const XML_Char* name, const XML_Char** attrs) {
  auto* b = static_cast<XmlBuilder*>(user);
  XmlNode node;
  node.name = name;
  for (int k = 0; attrs[k]; k += 2) node.attrs[attrs[k]] = attrs[k + 1];
  if (b->stack.empty()) {
    b->root = std::move(node);
    b->stack.push_back(&b->root);
  } else {
    b->stack.back()->children.push_back(std::move(node));
    b->stack.push_back(&b->stack.back()->children.back());
  }
}

void on_end(void* user, const XML_Char*) { static_cast<XmlBuilder*>(user)->stack.pop_back(); }

void on_text(void* user, const XML_Char* s, int len) {
  auto* b = static_cast<XmlBuilder*>(user);
  if (!b->stack.empty()) b->stack.back()->text.append(s, static_cast<std::size_t>(len));
}

// Parses one complete XML document; fails the test (and returns an empty node) when expat rejects it.
XmlNode parse_xml(const std::string& doc) {
  XmlBuilder b;
  std::unique_ptr<std::remove_pointer_t<XML_Parser>, decltype(&XML_ParserFree)> parser(XML_ParserCreate("UTF-8"),
                                                                                       &XML_ParserFree);
  XML_SetUserData(parser.get(), &b);
  XML_SetElementHandler(parser.get(), on_start, on_end);
  XML_SetCharacterDataHandler(parser.get(), on_text);
  if (XML_Parse(parser.get(), doc.data(), static_cast<int>(doc.size()), 1) != XML_STATUS_OK) {
    ADD_FAILURE() << "expat: " << XML_ErrorString(XML_GetErrorCode(parser.get())) << " at line "
                  << XML_GetCurrentLineNumber(parser.get()) << " in\n" << doc;
    return {};
  }
  return b.root;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

// 2026-12-18T10:00:00Z from the C library, independently of the code under test.
std::int64_t t0_ns() {
  std::tm tm{};
  tm.tm_year = 2026 - 1900;
  tm.tm_mon = 11;
  tm.tm_mday = 18;
  tm.tm_hour = 10;
  return static_cast<std::int64_t>(timegm(&tm)) * 1'000'000'000;
}

constexpr double anchor_lat = 43.7384, anchor_lon = 7.4246;  // Monaco
constexpr std::int64_t s_ns = 1'000'000'000;

nlohmann::json cov_json(const std::array<double, 9>& c) { return nlohmann::json(c); }

struct Fixture {
  ave::test::ScratchDir dir;
  fs::path db = dir / "tracks.db";
  std::int64_t session_a = 0, session_b = 0, world = 0, device = 0;
  std::int64_t person = 0, car = 0, bus = 0, truck = 0;
  std::int64_t t0 = t0_ns();
  ave::base::geo::UtmZone zone = ave::base::geo::UtmProjection::standard_zone({anchor_lat, anchor_lon});
  ave::base::geo::WorldFrame frame{ave::base::geo::Geodetic{anchor_lat, anchor_lon}, zone};
  std::array<double, 9> person_cov{4, 0, 0, 0, 1, 0, 0, 0, 9};
  std::array<double, 9> car_cov{2, 0.5, 0, 0.5, 1, 0, 0, 0, 4};

  Fixture() {
    Store store = Store::open(db);
    ave::ingest::store::Transaction tx(store);
    ave::ingest::store::SessionRecord s;
    s.kind = ave::ingest::store::SessionKind::replay;
    s.started_utc_ns = t0;
    session_a = store.add_session(s);
    session_b = store.add_session(s);
    ave::ingest::store::WorldRecord w;
    w.name = "monaco";
    w.anchor_lat_deg = anchor_lat;
    w.anchor_lon_deg = anchor_lon;
    w.anchor_h_msl_m = 50;
    w.utm_zone = zone.zone;
    w.northern = zone.northern;
    world = store.add_world(w);
    ave::ingest::store::DeviceRecord d;
    d.kind = ave::ingest::store::DeviceKind::phone;
    d.make = "acme";
    d.model = "p1";
    d.serial = "42";
    device = store.upsert_device(d);

    person = add_track(store, session_a, "person");
    for (int k = 0; k < 5; ++k) {
      nlohmann::json meta = {{"cov_W_m2", cov_json(person_cov)},
                             {"v_W_mps", {0.0, 1.5, 0.0}},
                             {"placement", "terrain"},
                             {"range_check", "consistent"},
                             {"confidence", 0.8}};
      add_point(store, person, t0 + k * s_ns, {10, 20 + 1.5 * k, 15}, meta, device);
    }
    // Only a host time: no UTC to export it at.
    ave::ingest::store::TrackPointRecord host_only;
    host_only.track_id = person;
    host_only.world_id = world;
    host_only.host_ns = 123;
    host_only.p_W_m = {0, 0, 0};
    store.add_track_point(host_only);

    car = add_track(store, session_a, "car");
    for (int k = 0; k < 3; ++k)
      add_point(store, car, t0 + s_ns / 2 + k * s_ns, {-200 + 10.0 * k, 300, 8},
                {{"cov_W_m2", cov_json(car_cov)}, {"v_W_mps", {10.0, 0.0, 0.0}}}, std::nullopt);

    bus = add_track(store, session_b, "bus");
    add_point(store, bus, t0 + 10 * s_ns, {1000, -500, 30}, nlohmann::json::object(), std::nullopt);

    truck = add_track(store, session_b, "truck 3");
    add_point(store, truck, t0 + 11 * s_ns, {-1000, 500, 20},
              {{"cov_W_m2", {1.0, 2.0, 3.0}}, {"v_W_mps", {0.0, -3.0, 0.0}}}, std::nullopt);  // cov malformed
    tx.commit();
  }

  static std::int64_t add_track(Store& store, std::int64_t session, const std::string& label) {
    ave::ingest::store::TrackRecord t;
    t.session_id = session;
    t.label = label;
    return store.add_track(t);
  }

  void add_point(Store& store, std::int64_t track, std::int64_t utc_ns, std::array<double, 3> p, nlohmann::json meta,
                 std::optional<std::int64_t> dev) const {
    ave::ingest::store::TrackPointRecord r;
    r.track_id = track;
    r.world_id = world;
    r.utc_ns = utc_ns;
    r.p_W_m = p;
    r.device_id = dev;
    r.meta = std::move(meta);
    store.add_track_point(r);
  }

  te::ExportData load(const te::LoadOptions& o = {}, te::LoadReport* report = nullptr) const {
    ave::ingest::store::OpenOptions open;
    open.mode = ave::ingest::store::OpenMode::read_only;
    const Store store = Store::open(db, open);
    return te::load_tracks(store, o, report);
  }

  ave::base::geo::Geodetic geodetic(const std::array<double, 3>& p) const { return frame.to_geodetic({p[0], p[1]}); }
};

std::unique_ptr<ave::base::geo::Egm96Geoid> system_geoid() {
  if (!fs::exists(ave::base::geo::default_egm96_grid_path())) return nullptr;
  return std::make_unique<ave::base::geo::Egm96Geoid>();
}

const te::Track& track_by_id(const te::ExportData& data, std::int64_t id) {
  for (const auto& t : data.tracks)
    if (t.id == id) return t;
  throw std::runtime_error("no track " + std::to_string(id));
}

// The true azimuth of the W direction `dir` at `p`, from GeographicLib's geodesic between p and p
// + 1 m·dir: an independent truth for the grid-to-true rotation.
double geodesic_azimuth_deg(const Fixture& f, const std::array<double, 3>& p, double dx, double dy) {
  const double n = std::hypot(dx, dy);
  const auto a = f.geodetic(p);
  const auto b = f.geodetic({p[0] + dx / n, p[1] + dy / n, p[2]});
  double s12 = 0, azi1 = 0, azi2 = 0;
  GeographicLib::Geodesic::WGS84().Inverse(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg, s12, azi1, azi2);
  return azi1 < 0 ? azi1 + 360.0 : azi1;
}

double angle_diff_deg(double a, double b) { return std::abs(std::remainder(a - b, 360.0)); }

// ---- loading ---------------------------------------------------------------------------------

TEST(TrackExportLoad, ReadsTracksPointsAndMeta) {
  Fixture f;
  te::LoadReport r;
  const auto data = f.load({}, &r);
  EXPECT_EQ(r.tracks_read, 4u);
  EXPECT_EQ(r.tracks_kept, 4u);
  EXPECT_EQ(r.points_kept, 10u);
  EXPECT_EQ(r.points_without_utc, 1u);
  EXPECT_EQ(r.points_with_bad_meta, 1u);
  ASSERT_EQ(data.worlds.size(), 1u);
  EXPECT_EQ(data.worlds[0].id, f.world);
  const auto& person = track_by_id(data, f.person);
  ASSERT_EQ(person.points.size(), 5u);
  for (std::size_t k = 1; k < person.points.size(); ++k) EXPECT_LT(person.points[k - 1].utc_ns, person.points[k].utc_ns);
  const auto& p = person.points.back();
  ASSERT_TRUE(p.cov_W_m2 && p.v_W_mps && p.confidence);
  EXPECT_EQ(*p.cov_W_m2, f.person_cov);
  EXPECT_DOUBLE_EQ((*p.v_W_mps)[1], 1.5);
  EXPECT_DOUBLE_EQ(*p.confidence, 0.8);
  EXPECT_EQ(p.placement, "terrain");
  EXPECT_EQ(p.range_check, "consistent");
  EXPECT_EQ(p.device_id, f.device);
  const auto& truck = track_by_id(data, f.truck);
  EXPECT_FALSE(truck.points[0].cov_W_m2.has_value());  // malformed: left out
  EXPECT_TRUE(truck.points[0].v_W_mps.has_value());     // the rest of its meta is kept
}

TEST(TrackExportLoad, SessionAndTimeFilters) {
  Fixture f;
  te::LoadOptions by_session;
  by_session.session_id = f.session_b;
  const auto b = f.load(by_session);
  ASSERT_EQ(b.tracks.size(), 2u);
  EXPECT_EQ(b.tracks[0].id, f.bus);
  EXPECT_EQ(b.tracks[1].id, f.truck);

  te::LoadOptions range;
  range.from_utc_ns = f.t0 + 1 * s_ns;
  range.to_utc_ns = f.t0 + 3 * s_ns;
  te::LoadReport r;
  const auto d = f.load(range, &r);
  ASSERT_EQ(d.tracks.size(), 2u);  // person and car; bus and truck are later
  EXPECT_EQ(track_by_id(d, f.person).points.size(), 3u);  // t0+1, +2, +3 (inclusive)
  EXPECT_EQ(track_by_id(d, f.car).points.size(), 2u);     // t0+1.5, +2.5
  EXPECT_EQ(r.points_outside_range, 5u);

  te::LoadOptions reversed;
  reversed.from_utc_ns = f.t0 + 5 * s_ns;
  reversed.to_utc_ns = f.t0;
  EXPECT_THROW(f.load(reversed), ave::base::core::InputError);
}

// ---- figures -----------------------------------------------------------------------------------

TEST(TrackExportFigures, Ce90MatchesClosedFormsAndMonteCarlo) {
  // Circular: r = σ sqrt(-2 ln 0.1).
  const double sigma = 3.0;
  EXPECT_NEAR(*te::ce90_m({sigma * sigma, 0, 0, 0, sigma * sigma, 0, 0, 0, 1}), sigma * std::sqrt(-2 * std::log(0.1)),
              1e-9);
  // Degenerate (a line): the 1-D 90 % half-interval, 1.6449σ.
  EXPECT_NEAR(*te::ce90_m({sigma * sigma, 0, 0, 0, 0, 0, 0, 0, 1}), 1.6448536269514722 * sigma, 1e-7);
  EXPECT_EQ(*te::ce90_m({0, 0, 0, 0, 0, 0, 0, 0, 1}), 0.0);

  // Elliptical and correlated: the fraction of samples inside the radius is 90 %.
  const std::array<double, 9> cov{2, 0.5, 0, 0.5, 1, 0, 0, 0, 4};
  const double r = *te::ce90_m(cov);
  // Rotation does not change it: the same ellipse turned 30 degrees.
  const double c = std::cos(std::numbers::pi / 6), s = std::sin(std::numbers::pi / 6);
  const double a = cov[0], b = cov[1], d = cov[4];
  const std::array<double, 9> turned{c * c * a - 2 * c * s * b + s * s * d, c * s * (a - d) + (c * c - s * s) * b, 0,
                                     c * s * (a - d) + (c * c - s * s) * b, s * s * a + 2 * c * s * b + c * c * d, 0,
                                     0, 0, 4};
  EXPECT_NEAR(*te::ce90_m(turned), r, 1e-9);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01;
  // Cholesky of the x, y block.
  const double l11 = std::sqrt(a), l21 = b / l11, l22 = std::sqrt(d - l21 * l21);
  const int samples = 2'000'000;
  int inside = 0;
  for (int k = 0; k < samples; ++k) {
    const double u = n01(rng), v = n01(rng);
    const double x = l11 * u, y = l21 * u + l22 * v;
    if (x * x + y * y <= r * r) ++inside;
  }
  EXPECT_NEAR(static_cast<double>(inside) / samples, 0.9, 7e-4);  // 3.3 binomial sigma

  EXPECT_NEAR(*te::le90_m(cov), 1.6448536269514722 * 2.0, 1e-12);
  EXPECT_NEAR(*te::sigma_major_m({4, 0, 0, 0, 1, 0, 0, 0, 9}), 2.0, 1e-12);
  EXPECT_FALSE(te::ce90_m({1, 0, 0, 0, -1, 0, 0, 0, 1}).has_value());  // not a covariance
  EXPECT_FALSE(te::le90_m({1, 0, 0, 0, 1, 0, 0, 0, -1}).has_value());
}

TEST(TrackExportFigures, CourseIsTrueNorthThroughTheConvergence) {
  Fixture f;
  for (const auto& [dx, dy] : {std::pair{0.0, 1.0}, std::pair{1.0, 0.0}, std::pair{-1.0, -1.0}, std::pair{-0.2, 1.0}}) {
    const std::array<double, 3> p{10, 20, 15};
    const double gamma = f.frame.grid_convergence_rad(f.geodetic(p));
    const double course = te::course_true_deg({dx * 3, dy * 3, 0.5}, gamma);
    EXPECT_NEAR(angle_diff_deg(course, geodesic_azimuth_deg(f, p, dx, dy)), 0.0, 1e-5) << dx << "," << dy;
    EXPECT_GE(course, 0.0);
    EXPECT_LT(course, 360.0);
  }
  // West of zone 32's central meridian grid north lies west of true north: heading grid north
  // is a course just below 360.
  const double gamma = f.frame.grid_convergence_rad(f.geodetic({0, 0, 0}));
  ASSERT_LT(gamma, 0.0);
  EXPECT_NEAR(te::course_true_deg({0, 2, 0}, gamma), 360.0 + gamma * 180 / std::numbers::pi, 1e-9);
  EXPECT_DOUBLE_EQ(te::ground_speed_mps({3, 4, 12}), 5.0);
  EXPECT_EQ(te::course_true_deg({0, 0, 1}, gamma), 0.0);
}

TEST(TrackExportFigures, TypeStrings) {
  EXPECT_EQ(te::cot_type_for_label("person"), "a-u-G");
  EXPECT_EQ(te::cot_type_for_label("car"), "a-u-G-E-V-C");
  EXPECT_EQ(te::cot_type_for_label("Truck 3"), "a-u-G-E-V-C");
  EXPECT_EQ(te::cot_type_for_label("motorbike"), "a-u-G-E-V-C");
  EXPECT_EQ(te::cot_type_for_label("bicycle"), "a-u-G-E-V-C");
  EXPECT_EQ(te::cot_type_for_label(" BUS "), "a-u-G-E-V-U-B");
  EXPECT_EQ(te::cot_type_for_label("zeppelin"), "a-u-G");
  EXPECT_EQ(te::cot_type_for_label("car", 'h'), "a-h-G-E-V-C");
}

TEST(TrackExportText, IsoTimes) {
  const std::int64_t t0 = t0_ns();
  EXPECT_EQ(te::iso8601_utc_ms(t0), "2026-12-18T10:00:00.000Z");
  EXPECT_EQ(te::iso8601_utc_ms(t0 + 1'234'567'891), "2026-12-18T10:00:01.234Z");  // rounded down
  EXPECT_EQ(te::iso8601_utc_ms(-1), "1969-12-31T23:59:59.999Z");
  EXPECT_EQ(te::iso8601_utc_ms(0), "1970-01-01T00:00:00.000Z");
  EXPECT_EQ(te::parse_iso8601_utc_ns("2026-12-18T10:00:00Z"), t0);
  EXPECT_EQ(te::parse_iso8601_utc_ns("2026-12-18T11:30:00.5+01:30"), t0 + 500'000'000);
  EXPECT_EQ(te::parse_iso8601_utc_ns("2026-12-18T10:00:00.000000001Z"), t0 + 1);
  EXPECT_EQ(te::parse_iso8601_utc_ns("2024-02-29T00:00:00Z") + 86'400 * s_ns, te::parse_iso8601_utc_ns("2024-03-01T00:00:00Z"));
  for (const char* bad : {"2026-12-18T10:00:00", "2026-13-01T00:00:00Z", "2025-02-29T00:00:00Z", "2026-12-18 10:00:00Z",
                          "2026-12-18T24:00:00Z", "2026-12-18T10:00:00.Z", "2026-12-18T10:00:00Zx", "yesterday",
                          "2026-12-18T10:00:00.1234567890Z", "9999-01-01T00:00:00Z"})
    EXPECT_THROW(te::parse_iso8601_utc_ns(bad), ave::base::core::InputError) << bad;
  for (std::int64_t t : {t0, t0 + 999 * 1'000'000, std::int64_t{-86'400'000'000'000}})
    EXPECT_EQ(te::parse_iso8601_utc_ns(te::iso8601_utc_ms(t)), t);
}

TEST(TrackExportText, XmlEscapingRoundTripsThroughExpat) {
  const std::string nasty = "a<b>&\"c\" 'd'\t\n\x01\xff\xc3\xa9";
  const std::string doc = "<x v=\"" + te::xml_escape(nasty) + "\">" + te::xml_escape(nasty) + "</x>";
  const XmlNode x = parse_xml(doc);
  // \x01 (not allowed in XML 1.0) and the stray \xff become U+FFFD; the rest comes back as it was.
  const std::string expected = "a<b>&\"c\" 'd'\t\n\xef\xbf\xbd\xef\xbf\xbd\xc3\xa9";
  EXPECT_EQ(x.attrs.at("v"), expected);
  EXPECT_EQ(x.text, expected);
}

// ---- CoT -------------------------------------------------------------------------------------

void check_event_structure(const XmlNode& e) {
  EXPECT_EQ(e.name, "event");
  EXPECT_EQ(e.attrs.at("version"), "2.0");
  EXPECT_EQ(e.attrs.at("how"), "m-a");
  ASSERT_NE(e.child("point"), nullptr);
  ASSERT_NE(e.child("detail"), nullptr);
  ASSERT_EQ(e.children.front().name, "point");  // the schema's order: point, then detail
  EXPECT_NE(e.child("detail")->child("contact"), nullptr);
  EXPECT_NE(e.child("detail")->child("remarks"), nullptr);
  EXPECT_EQ(e.attrs.at("time"), e.attrs.at("start"));
}

TEST(TrackExportCot, LatestEventsPlaceTypeAndMoveEachTrack) {
  Fixture f;
  const auto data = f.load();
  const auto geoid = system_geoid();
  const te::Geolocator geo(data, geoid.get());
  te::CotOptions options;
  options.stale_s = 45;
  const auto events = te::cot_events(data, geo, options);
  ASSERT_EQ(events.size(), 4u);
  std::map<std::string, XmlNode> by_uid;
  for (const auto& ev : events) {
    EXPECT_EQ(ev.find('\n'), std::string::npos);
    XmlNode e = parse_xml(ev);
    check_event_structure(e);
    by_uid[e.attrs.at("uid")] = e;
  }
  ASSERT_EQ(by_uid.size(), 4u);

  const XmlNode& person = by_uid.at("AVE.track." + std::to_string(f.person));
  EXPECT_EQ(person.attrs.at("type"), "a-u-G");
  const std::int64_t t_last = f.t0 + 4 * s_ns;
  EXPECT_EQ(te::parse_iso8601_utc_ns(person.attrs.at("time")), t_last);
  EXPECT_EQ(te::parse_iso8601_utc_ns(person.attrs.at("stale")), t_last + 45 * s_ns);
  const std::array<double, 3> p_last{10, 26, 15};
  const auto g = f.geodetic(p_last);
  const XmlNode& pt = *person.child("point");
  EXPECT_NEAR(std::stod(pt.attrs.at("lat")), g.lat_deg, 1e-7);
  EXPECT_NEAR(std::stod(pt.attrs.at("lon")), g.lon_deg, 1e-7);
  EXPECT_NEAR(std::stod(pt.attrs.at("ce")), *te::ce90_m(f.person_cov), 0.006);
  if (geoid) {
    EXPECT_NEAR(std::stod(pt.attrs.at("hae")), 15 + geoid->undulation_m(g.lat_deg, g.lon_deg), 1e-3);
    EXPECT_NEAR(std::stod(pt.attrs.at("le")), 1.6448536269514722 * 3.0, 0.006);
  }
  const XmlNode& track = *person.child("detail")->child("track");
  EXPECT_NEAR(angle_diff_deg(std::stod(track.attrs.at("course")), geodesic_azimuth_deg(f, p_last, 0, 1)), 0.0, 0.006);
  EXPECT_NEAR(std::stod(track.attrs.at("speed")), 1.5, 1e-3);
  EXPECT_EQ(person.child("detail")->child("contact")->attrs.at("callsign"), "person " + std::to_string(f.person));

  const XmlNode& car = by_uid.at("AVE.track." + std::to_string(f.car));
  EXPECT_EQ(car.attrs.at("type"), "a-u-G-E-V-C");
  const XmlNode& car_track = *car.child("detail")->child("track");
  EXPECT_NEAR(angle_diff_deg(std::stod(car_track.attrs.at("course")), geodesic_azimuth_deg(f, {-180, 300, 8}, 1, 0)),
              0.0, 0.006);
  EXPECT_NEAR(std::stod(car_track.attrs.at("speed")), 10.0, 1e-3);

  // No covariance, no velocity: ce unknown and no <track>.
  const XmlNode& bus = by_uid.at("AVE.track." + std::to_string(f.bus));
  EXPECT_EQ(bus.attrs.at("type"), "a-u-G-E-V-U-B");
  EXPECT_EQ(bus.child("point")->attrs.at("ce"), "9999999.0");
  EXPECT_EQ(bus.child("point")->attrs.at("le"), "9999999.0");
  EXPECT_EQ(bus.child("detail")->child("track"), nullptr);
}

TEST(TrackExportCot, WithoutGeoidHaeAndLeAreUnknown) {
  Fixture f;
  const auto data = f.load();
  const te::Geolocator geo(data, nullptr);
  for (const auto& ev : te::cot_events(data, geo)) {
    const XmlNode e = parse_xml(ev);
    EXPECT_EQ(e.child("point")->attrs.at("hae"), "9999999.0");
    EXPECT_EQ(e.child("point")->attrs.at("le"), "9999999.0");
    // The horizontal error needs no geoid.
    if (e.attrs.at("uid") == "AVE.track." + std::to_string(f.person)) {
      EXPECT_NEAR(std::stod(e.child("point")->attrs.at("ce")), *te::ce90_m(f.person_cov), 0.006);
    }
  }
}

TEST(TrackExportCot, HistoryIsOneEventPerPointInTimeOrder) {
  Fixture f;
  const auto data = f.load();
  const te::Geolocator geo(data, nullptr);
  te::CotOptions options;
  options.mode = te::CotMode::history;
  options.type_overrides["person"] = "a-u-G-U-C-I";
  const auto events = te::cot_events(data, geo, options);
  ASSERT_EQ(events.size(), 10u);
  std::map<std::string, std::vector<std::int64_t>> times;
  for (const auto& ev : events) {
    const XmlNode e = parse_xml(ev);
    times[e.attrs.at("uid")].push_back(te::parse_iso8601_utc_ns(e.attrs.at("time")));
    EXPECT_EQ(te::parse_iso8601_utc_ns(e.attrs.at("stale")) - te::parse_iso8601_utc_ns(e.attrs.at("time")), 60 * s_ns);
    if (e.attrs.at("uid") == "AVE.track." + std::to_string(f.person)) {
      EXPECT_EQ(e.attrs.at("type"), "a-u-G-U-C-I");
    }
  }
  const auto& person_times = times.at("AVE.track." + std::to_string(f.person));
  ASSERT_EQ(person_times.size(), 5u);
  for (int k = 0; k < 5; ++k) EXPECT_EQ(person_times[static_cast<std::size_t>(k)], f.t0 + k * s_ns);
  EXPECT_EQ(times.at("AVE.track." + std::to_string(f.car)).size(), 3u);
}

TEST(TrackExportCot, LabelsAreEscaped) {
  ave::test::ScratchDir dir;
  {
    Store store = Store::open(dir / "s.db");
    ave::ingest::store::Transaction tx(store);
    ave::ingest::store::SessionRecord s;
    const auto sid = store.add_session(s);
    ave::ingest::store::WorldRecord w;
    w.name = "w";
    w.anchor_lat_deg = anchor_lat;
    w.anchor_lon_deg = anchor_lon;
    w.utm_zone = 32;
    const auto wid = store.add_world(w);
    ave::ingest::store::TrackRecord t;
    t.session_id = sid;
    t.label = "car <\"&'> \x02";
    const auto tid = store.add_track(t);
    ave::ingest::store::TrackPointRecord p;
    p.track_id = tid;
    p.world_id = wid;
    p.utc_ns = t0_ns();
    p.meta = {{"placement", "roof</remarks><x>"}};
    store.add_track_point(p);
    tx.commit();
  }
  const Store store = Store::open(dir / "s.db");
  const auto data = te::load_tracks(store);
  const te::Geolocator geo(data, nullptr);
  const auto events = te::cot_events(data, geo);
  ASSERT_EQ(events.size(), 1u);
  const XmlNode e = parse_xml(events[0]);
  EXPECT_EQ(e.child("detail")->child("contact")->attrs.at("callsign"),
            "car <\"&'> \xef\xbf\xbd " + std::to_string(data.tracks[0].id));
  EXPECT_NE(e.child("detail")->child("remarks")->text.find("roof</remarks><x>"), std::string::npos);
  EXPECT_EQ(e.attrs.at("type"), "a-u-G-E-V-C");
}

TEST(TrackExportCot, FileIsOneDocumentPerLine) {
  Fixture f;
  const auto data = f.load();
  const te::Geolocator geo(data, nullptr);
  const fs::path out = f.dir / "tracks.cot";
  const auto summary = te::write_cot(out, data, geo);
  EXPECT_EQ(summary.events, 4u);
  EXPECT_EQ(summary.events_without_hae, 4u);
  const auto lines = lines_of(read_text(out));
  ASSERT_EQ(lines.size(), 4u);
  for (const auto& l : lines) check_event_structure(parse_xml(l));
}

TEST(TrackExportCot, BadOptionsAreRefused) {
  Fixture f;
  const auto data = f.load();
  const te::Geolocator geo(data, nullptr);
  te::CotOptions o;
  o.stale_s = 0;
  EXPECT_THROW(te::cot_events(data, geo, o), std::invalid_argument);
  o.stale_s = std::nan("");
  EXPECT_THROW(te::cot_events(data, geo, o), std::invalid_argument);
}

// ---- GeoJSON ---------------------------------------------------------------------------------

TEST(TrackExportGeoJson, FeatureCollectionLonLatOrderAndProperties) {
  Fixture f;
  const auto data = f.load();
  const auto geoid = system_geoid();
  const te::Geolocator geo(data, geoid.get());
  const fs::path out = f.dir / "tracks.geojson";
  te::GeoJsonOptions options;
  options.sightings = true;
  const auto summary = te::write_geojson(out, data, geo, options);
  EXPECT_EQ(summary.track_features, 4u);
  EXPECT_EQ(summary.sighting_features, 10u);

  const nlohmann::json j = nlohmann::json::parse(read_text(out));
  EXPECT_EQ(j.at("type"), "FeatureCollection");
  const auto& features = j.at("features");
  ASSERT_EQ(features.size(), 14u);
  const nlohmann::json* person = nullptr;
  const nlohmann::json* bus = nullptr;
  std::size_t sightings = 0;
  for (const auto& feat : features) {
    EXPECT_EQ(feat.at("type"), "Feature");
    const auto& props = feat.at("properties");
    if (props.at("kind") == "sighting") {
      ++sightings;
      if (props.at("track_id") == f.person) {
        EXPECT_EQ(feat.at("geometry").at("type"), "Point");
        EXPECT_NEAR(props.at("sigma_m").get<double>(), 2.0, 1e-9);
        EXPECT_EQ(props.at("device_id"), f.device);
        EXPECT_EQ(props.at("placement"), "terrain");
      }
      continue;
    }
    if (props.at("track_id") == f.person) person = &feat;
    if (props.at("track_id") == f.bus) bus = &feat;
  }
  EXPECT_EQ(sightings, 10u);
  ASSERT_NE(person, nullptr);
  ASSERT_NE(bus, nullptr);

  EXPECT_EQ(person->at("geometry").at("type"), "LineString");
  const auto& coords = person->at("geometry").at("coordinates");
  const auto& props = person->at("properties");
  ASSERT_EQ(coords.size(), 5u);
  EXPECT_EQ(props.at("point_count"), 5);
  EXPECT_EQ(props.at("label"), "person");
  EXPECT_EQ(props.at("session_id"), f.session_a);
  ASSERT_EQ(props.at("times").size(), 5u);
  EXPECT_EQ(props.at("first_time"), te::iso8601_utc_ms(f.t0));
  EXPECT_EQ(props.at("last_time"), te::iso8601_utc_ms(f.t0 + 4 * s_ns));
  for (std::size_t k = 0; k < 5; ++k) {
    const std::array<double, 3> p{10, 20 + 1.5 * static_cast<double>(k), 15};
    const auto g = f.geodetic(p);
    // RFC 7946: [longitude, latitude(, height above the ellipsoid)].
    EXPECT_NEAR(coords[k][0].get<double>(), g.lon_deg, 1e-7);
    EXPECT_NEAR(coords[k][1].get<double>(), g.lat_deg, 1e-7);
    EXPECT_EQ(te::parse_iso8601_utc_ns(props.at("times")[k].get<std::string>()), f.t0 + static_cast<std::int64_t>(k) * s_ns);
    EXPECT_NEAR(props.at("h_msl_m")[k].get<double>(), 15.0, 1e-9);
    if (geoid) {
      ASSERT_EQ(coords[k].size(), 3u);
      EXPECT_NEAR(coords[k][2].get<double>(), 15 + geoid->undulation_m(g.lat_deg, g.lon_deg), 1e-3);
    } else {
      EXPECT_EQ(coords[k].size(), 2u);
    }
  }
  EXPECT_EQ(props.at("height"), geoid ? "ellipsoidal" : "none");
  // One sighting: a Point (a LineString needs two positions).
  EXPECT_EQ(bus->at("geometry").at("type"), "Point");
  EXPECT_NEAR(bus->at("geometry").at("coordinates")[0].get<double>(), f.geodetic({1000, -500, 30}).lon_deg, 1e-7);
}

TEST(TrackExportGeoJson, WithoutGeoidPositionsAreTwoDimensional) {
  Fixture f;
  const auto data = f.load();
  const te::Geolocator geo(data, nullptr);
  const auto j = te::geojson(data, geo);
  ASSERT_EQ(j.at("features").size(), 4u);
  for (const auto& feat : j.at("features")) {
    EXPECT_EQ(feat.at("properties").at("height"), "none");
    const auto& g = feat.at("geometry");
    if (g.at("type") == "LineString")
      for (const auto& c : g.at("coordinates")) EXPECT_EQ(c.size(), 2u);
    else
      EXPECT_EQ(g.at("coordinates").size(), 2u);
  }
}

// ---- empty and failing outputs ---------------------------------------------------------------

TEST(TrackExportFiles, EmptyStoreGivesEmptyOutputs) {
  ave::test::ScratchDir dir;
  { Store::open(dir / "empty.db"); }
  const Store store = Store::open(dir / "empty.db");
  const auto data = te::load_tracks(store);
  EXPECT_TRUE(data.tracks.empty());
  const te::Geolocator geo(data, nullptr);
  te::write_geojson(dir / "e.geojson", data, geo);
  const nlohmann::json j = nlohmann::json::parse(read_text(dir / "e.geojson"));
  EXPECT_EQ(j.at("type"), "FeatureCollection");
  EXPECT_TRUE(j.at("features").is_array());
  EXPECT_TRUE(j.at("features").empty());
  EXPECT_EQ(te::write_cot(dir / "e.cot", data, geo).events, 0u);
  EXPECT_TRUE(fs::exists(dir / "e.cot"));
  EXPECT_EQ(fs::file_size(dir / "e.cot"), 0u);
}

TEST(TrackExportFiles, UnwritableOutputIsAnOutputErrorNamingIt) {
  Fixture f;
  const auto data = f.load();
  const te::Geolocator geo(data, nullptr);
  { std::ofstream(f.dir / "plain_file") << "x"; }
  // A directory that is a regular file: refused whoever runs the test (root included).
  for (const fs::path& out : {f.dir / "plain_file" / "out.geojson", f.dir / "missing_dir" / "out.geojson"}) {
    try {
      te::write_geojson(out, data, geo);
      ADD_FAILURE() << "no error for " << out;
    } catch (const ave::base::core::OutputError& e) {
      EXPECT_NE(e.output().find(out.string()), std::string::npos) << e.what();
    }
    EXPECT_THROW(te::write_cot(out, data, geo), ave::base::core::OutputError);
  }
}

// ---- the CLI -------------------------------------------------------------------------------------

ave::test::ProcessResult cli(const std::vector<std::string>& args) {
  std::vector<std::string> argv{AVE_TRACK_EXPORT_CLI, "track", "export"};
  argv.insert(argv.end(), args.begin(), args.end());
  return ave::test::run_process(argv);
}

TEST(TrackExportCli, ExportsBothFormatsAndMapsErrorsToExitCodes) {
  Fixture f;
  const std::string db = f.db.string();
  const fs::path gj = f.dir / "cli.geojson", cot = f.dir / "cli.cot";
  auto r = cli({"--db", db, "--format", "geojson", "--out", gj.string(), "--session", std::to_string(f.session_a),
                "--history"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(read_text(gj));
  EXPECT_EQ(j.at("features").size(), 2u + 5u + 3u);  // person and car, and their sightings

  r = cli({"--db", db, "--format", "cot", "--out", cot.string(), "--from", "2026-12-18T10:00:01Z", "--to",
           "2026-12-18T10:00:02.9Z", "--history", "--stale-s", "30"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto lines = lines_of(read_text(cot));
  ASSERT_EQ(lines.size(), 2u + 2u);  // person at +1, +2; car at +1.5, +2.5
  for (const auto& l : lines) {
    const XmlNode e = parse_xml(l);
    EXPECT_EQ(te::parse_iso8601_utc_ns(e.attrs.at("stale")) - te::parse_iso8601_utc_ns(e.attrs.at("time")), 30 * s_ns);
  }

  EXPECT_EQ(cli({"--db", db, "--format", "kml", "--out", gj.string()}).exit_code, 2);
  EXPECT_EQ(cli({"--db", db, "--format", "cot"}).exit_code, 2);
  EXPECT_EQ(cli({"--db", db, "--format", "cot", "--out", cot.string(), "--from", "noon"}).exit_code, 3);
  EXPECT_EQ(cli({"--db", db, "--format", "cot", "--out", cot.string(), "--from", "2026-12-18T11:00:00Z", "--to",
                 "2026-12-18T10:00:00Z"})
                .exit_code,
            3);
  EXPECT_EQ(cli({"--db", (f.dir / "absent.db").string(), "--format", "cot", "--out", cot.string()}).exit_code, 3);
  r = cli({"--db", db, "--format", "cot", "--out", (f.dir / "no_dir" / "x.cot").string()});
  EXPECT_EQ(r.exit_code, 4);
  EXPECT_NE(r.err.find("x.cot"), std::string::npos) << r.err;
  // A geoid path that does not load: heights unknown, said so, and still an export.
  r = cli({"--db", db, "--format", "cot", "--out", cot.string(), "--geoid", (f.dir / "absent.gtx").string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("unknown"), std::string::npos) << r.err;
  for (const auto& l : lines_of(read_text(cot))) EXPECT_EQ(parse_xml(l).child("point")->attrs.at("hae"), "9999999.0");
}

} // namespace
