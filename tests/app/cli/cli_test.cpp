// The `ave` program as a user runs it: exit codes, messages naming the input, outputs.
#include "test_support.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

namespace {

namespace fs = std::filesystem;
using ave::test::ProcessResult;
using ave::test::run_process;
using ave::test::ScratchDir;

ProcessResult ave_cli(std::vector<std::string> args) {
  args.insert(args.begin(), AVE_CLI_PATH);
  return run_process(args);
}

// Runs the Khronos glTF validator on a file; nullopt when the tool is not installed.
std::optional<ProcessResult> validate_gltf(const fs::path& glb) {
  const fs::path script = ave::test::source_dir() / "tools/gltf-validator/validate.mjs";
  if (!ave::test::program_available("node") || !fs::exists(ave::test::source_dir() / "tools/gltf-validator/node_modules"))
    return std::nullopt;
  return run_process({"node", script.string(), glb.string()});
}

TEST(Cli, HelpAndUsageErrors) {
  EXPECT_EQ(ave_cli({"--help"}).exit_code, 0);
  for (const auto& sub : std::vector<std::vector<std::string>>{{"world", "--help"}, {"world", "build", "--help"},
                                                                {"world", "synth", "--help"}, {"world", "fetch-overpass", "--help"},
                                                                {"demo", "--help"}, {"version"}}) {
    const ProcessResult r = ave_cli(sub);
    EXPECT_EQ(r.exit_code, 0) << sub[0] << ": " << r.err;
    EXPECT_FALSE(r.out.empty()) << sub[0];
  }
  EXPECT_EQ(ave_cli({}).exit_code, 2);
  EXPECT_EQ(ave_cli({"no-such-command"}).exit_code, 2);
  EXPECT_EQ(ave_cli({"world", "build", "--out", "x.glb"}).exit_code, 2);  // --osm missing
  const ProcessResult bad_bbox = ave_cli({"world", "build", "--osm", "a.osm", "--bbox", "1,2,3", "--out", "x.glb"});
  EXPECT_EQ(bad_bbox.exit_code, 3);
  EXPECT_NE(bad_bbox.err.find("--bbox"), std::string::npos) << bad_bbox.err;
}

TEST(Cli, MissingInputIsNamedAndNothingIsWritten) {
  ScratchDir dir;
  const fs::path out = dir / "world.glb";
  const ProcessResult r = ave_cli({"world", "build", "--osm", (dir / "nothing.osm.pbf").string(), "--out", out.string()});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("nothing.osm.pbf"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST(Cli, TruncatedPbfIsAnErrorAndNoWorldIsWritten) {
  AVE_REQUIRE_SHARED_FILE(pbf, "data/geo/monaco-latest.osm.pbf");
  ScratchDir dir;
  const fs::path truncated = dir / "truncated.osm.pbf";
  {
    std::ifstream in(pbf, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    std::ofstream(truncated, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
  }
  const fs::path out = dir / "world.glb";
  const ProcessResult r = ave_cli({"world", "build", "--osm", truncated.string(), "--out", out.string()});
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("truncated.osm.pbf"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
  for (const auto& entry : fs::directory_iterator(dir.path())) EXPECT_NE(entry.path().extension(), ".glb") << entry.path();
}

TEST(Cli, UnwritableOutputIsExitCode4) {
  ScratchDir dir;
  ASSERT_EQ(ave_cli({"world", "synth", "--out-dir", dir.path().string()}).exit_code, 0);
  const ProcessResult r = ave_cli({"world", "build", "--osm", (dir / "town.osm").string(), "--out",
                                   (dir / "no-such-dir" / "world.glb").string()});
  EXPECT_EQ(r.exit_code, 4) << r.err;
  EXPECT_NE(r.err.find("world.glb"), std::string::npos) << r.err;
}

void expect_stats_json(const fs::path& stats_path) {
  std::ifstream in(stats_path);
  const nlohmann::json stats = nlohmann::json::parse(in);
  for (const char* key : {"buildings", "building_parts", "skipped", "triangles", "anchor", "timings"})
    EXPECT_TRUE(stats.contains(key)) << key;
  EXPECT_TRUE(stats["anchor"].contains("lat"));
  EXPECT_TRUE(stats["anchor"].contains("lon"));
  EXPECT_TRUE(stats["anchor"].contains("utm_zone"));
  for (const char* stage : {"read_s", "assemble_s", "mesh_s", "terrain_s", "export_s"})
    EXPECT_TRUE(stats["timings"].contains(stage)) << stage;
  EXPECT_GT(stats["buildings"].get<int>(), 0);
  EXPECT_GT(stats["triangles"].get<int>(), 0);
}

TEST(Cli, SyntheticTownBuildsAValidGltfWithStats) {
  ScratchDir dir;
  ASSERT_EQ(ave_cli({"world", "synth", "--out-dir", dir.path().string()}).exit_code, 0);
  const fs::path out = dir / "world.glb", stats = dir / "stats.json", cache = dir / "world.aveworld";
  const ProcessResult r = ave_cli({"world", "build", "--osm", (dir / "town.osm").string(), "--dem", (dir / "town_dem.tif").string(),
                                   "--out", out.string(), "--stats", stats.string(), "--cache", cache.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(out));
  EXPECT_TRUE(fs::exists(cache));
  expect_stats_json(stats);
  const auto v = validate_gltf(out);
  if (!v) GTEST_SKIP() << "glTF validator not installed (tools/setup_node_tools.sh)";
  EXPECT_EQ(v->exit_code, 0) << v->out << v->err;
}

TEST(Cli, MonacoBuildsAValidGltf) {
  AVE_REQUIRE_SHARED_FILE(pbf, "data/geo/monaco-latest.osm.pbf");
  AVE_REQUIRE_SHARED_FILE(dem, "data/geo/N43E007.hgt");
  ScratchDir dir;
  const fs::path out = dir / "monaco.glb", stats = dir / "stats.json";
  const ProcessResult r =
      ave_cli({"world", "build", "--osm", pbf.string(), "--dem", dem.string(), "--out", out.string(), "--stats", stats.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_stats_json(stats);
  const auto v = validate_gltf(out);
  if (!v) GTEST_SKIP() << "glTF validator not installed (tools/setup_node_tools.sh)";
  EXPECT_EQ(v->exit_code, 0) << v->out << v->err;
  std::printf("gltf-validator: %s\n", v->out.c_str());
}

TEST(Cli, DemoRunsTheDaemonOnTheBundledLogIntoTheViewer) {
  ScratchDir dir;
  // --headless: the README's main command on a machine without a display, whatever this one has.
  const ProcessResult r = ave_cli({"demo", "--out-dir", dir.path().string(), "--headless"});
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_TRUE(fs::exists(dir / "world.glb"));
  EXPECT_TRUE(fs::exists(dir / "world-stats.json"));
  EXPECT_TRUE(fs::exists(dir / "demo.db"));
  EXPECT_TRUE(fs::exists(dir / "snapshots" / "fit.png")) << r.out << r.err;
  // The daemon replayed the log (its log lines), published the 7 posed photos over its socket, and
  // the viewer got them from the stream: one camera-view snapshot each.
  EXPECT_NE(r.err.find("7 frames stored, 7 posed"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("stream: 7 posed frames received live"), std::string::npos) << r.out;
  std::size_t camera_views = 0;
  for (const auto& e : fs::directory_iterator(dir / "snapshots"))
    camera_views += e.path().filename().string().rfind("camera_", 0) == 0 ? 1 : 0;
  EXPECT_EQ(camera_views, 7u) << r.out;
  // A second run starts the demo store afresh instead of piling sessions up.
  const ProcessResult again = ave_cli({"demo", "--out-dir", dir.path().string(), "--headless"});
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.out.find("stream: 7 posed frames received live"), std::string::npos) << again.out;
}

} // namespace

namespace {

// `ave log info` on the bundled replay log, and `ave log recover` on a copy cut short as kill -9
// would leave it: the recovered log replays in `aved` up to the cut.
TEST(Cli, LogInfoAndRecover) {
  ScratchDir dir;
  const fs::path log = ave::test::source_dir() / "replay_logs/town-pan.mcap";
  const ProcessResult info = ave_cli({"log", "info", log.string(), "--json"});
  ASSERT_EQ(info.exit_code, 0) << info.err;
  const auto j = nlohmann::json::parse(info.out);
  std::uint64_t messages = 0;
  for (const auto& c : j.at("channels")) messages += c.at("messages").get<std::uint64_t>();
  EXPECT_EQ(messages, 13540u);

  const fs::path cut = dir / "cut.mcap";
  fs::copy_file(log, cut);
  fs::resize_file(cut, fs::file_size(log) * 6 / 10);
  const ProcessResult cut_info = ave_cli({"log", "info", cut.string()});
  EXPECT_EQ(cut_info.exit_code, 0) << cut_info.err;
  EXPECT_NE(cut_info.out.find("MISSING"), std::string::npos) << cut_info.out;
  const fs::path fixed = dir / "fixed.mcap";
  const ProcessResult rec = ave_cli({"log", "recover", cut.string(), "--out", fixed.string()});
  ASSERT_EQ(rec.exit_code, 0) << rec.err;
  const ProcessResult fixed_info = ave_cli({"log", "info", fixed.string(), "--json"});
  ASSERT_EQ(fixed_info.exit_code, 0) << fixed_info.err;
  EXPECT_NE(fixed_info.out.find("\"summary_intact\": true"), std::string::npos) << fixed_info.out.substr(0, 400);

  std::ofstream(dir / "junk.mcap") << "not a log";
  EXPECT_EQ(ave_cli({"log", "info", (dir / "junk.mcap").string()}).exit_code, 3);
}

// Issue 14, case 7: a FIFO where a file is expected is refused at once (exit 3, naming it), never
// waited on. `timeout` turns a hang into exit 124.
TEST(Cli, FifosAreRefusedNotWaitedOn) {
  ScratchDir dir;
  const fs::path fifo = dir / "input.fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  ASSERT_EQ(ave_cli({"world", "synth", "--out-dir", dir.path().string()}).exit_code, 0);
  const std::vector<std::vector<std::string>> commands{
      {"log", "info", fifo.string()},
      {"log", "recover", fifo.string(), "--out", (dir / "fixed.mcap").string()},
      {"world", "build", "--osm", (dir / "town.osm").string(), "--dem", fifo.string(), "--out", (dir / "w.glb").string()},
      {"world", "build", "--osm", fifo.string(), "--out", (dir / "w2.glb").string()},
  };
  for (const auto& c : commands) {
    std::vector<std::string> argv{"timeout", "20", AVE_CLI_PATH};
    argv.insert(argv.end(), c.begin(), c.end());
    const ProcessResult r = run_process(argv);
    EXPECT_EQ(r.exit_code, 3) << c[0] << " " << c[1] << ": " << r.err;
    EXPECT_NE(r.err.find("input.fifo"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("FIFO"), std::string::npos) << r.err;
  }
}

// A JPEG whose EXIF Make is `make`: SOI, APP1 with a one-entry IFD0, a frame and scan header, EOI.
std::string jpeg_with_make(const std::string& make) {
  std::string tiff("II*\0\x08\0\0\0", 8);
  const auto u16 = [](std::string& s, unsigned v) { s += static_cast<char>(v & 0xff), s += static_cast<char>(v >> 8); };
  const auto u32 = [&](std::string& s, unsigned v) { u16(s, v & 0xffff), u16(s, v >> 16); };
  u16(tiff, 1);                                  // one entry
  u16(tiff, 0x010F), u16(tiff, 2);               // Make, ASCII
  u32(tiff, static_cast<unsigned>(make.size() + 1)), u32(tiff, 26);
  u32(tiff, 0);                                  // no next IFD
  tiff += make + '\0';
  const std::string app1 = std::string("Exif\0\0", 6) + tiff;
  std::string jpeg("\xFF\xD8\xFF\xE1", 4);
  jpeg += static_cast<char>((app1.size() + 2) >> 8), jpeg += static_cast<char>((app1.size() + 2) & 0xff);
  jpeg += app1;
  jpeg += std::string("\xFF\xC0\x00\x0B\x08\x00\x10\x00\x10\x01\x01\x11\x00", 13);
  jpeg += std::string("\xFF\xDA\x00\x08\x01\x01\x00\x00\x3F\x00", 10);
  jpeg += std::string(64, '\x55') + "\xFF\xD9";
  return jpeg;
}

// Issue 14, case 13: text a file carries is printed without its terminal escapes.
TEST(Cli, ExifTextOutputEscapesTerminalControls) {
  ScratchDir dir;
  const fs::path photo = dir / "evil.jpg";
  std::ofstream(photo, std::ios::binary) << jpeg_with_make("Evil\x1b]0;owned\x07\x1b[2JCam");
  const ProcessResult r = ave_cli({"exif", photo.string()});
  EXPECT_EQ(r.out.find('\x1b'), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find('\x07'), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Evil\\x1b]0;owned\\x07\\x1b[2JCam"), std::string::npos) << r.out << r.err;
  // JSON output is escaped by JSON itself, and keeps the exact value.
  const ProcessResult j = ave_cli({"exif", "--json", photo.string()});
  EXPECT_EQ(j.out.find('\x1b'), std::string::npos) << j.out;
}

// An OSM XML file with one square building (about 10 m) at each of `centres` (lat, lon).
std::string osm_buildings(const std::vector<std::pair<double, double>>& centres) {
  std::string nodes, ways;
  int id = 1;
  for (std::size_t b = 0; b < centres.size(); ++b) {
    const auto [lat, lon] = centres[b];
    std::string refs;
    const int first = id;
    for (const auto& [dlat, dlon] : std::vector<std::pair<double, double>>{{0, 0}, {0, 1e-4}, {1e-4, 1e-4}, {1e-4, 0}}) {
      nodes += fmt::format("  <node id=\"{}\" version=\"1\" lat=\"{:.7f}\" lon=\"{:.7f}\"/>\n", id, lat + dlat, lon + dlon);
      refs += fmt::format("    <nd ref=\"{}\"/>\n", id++);
    }
    refs += fmt::format("    <nd ref=\"{}\"/>\n", first);
    ways += fmt::format("  <way id=\"{}\" version=\"1\">\n{}    <tag k=\"building\" v=\"yes\"/>\n  </way>\n", 1000 + b, refs);
  }
  return "<?xml version='1.0' encoding='UTF-8'?>\n<osm version=\"0.6\" generator=\"test\">\n" + nodes + ways + "</osm>\n";
}

// Issue 14, case 10: data no single UTM zone can hold is bad input naming the file, not a fault.
TEST(Cli, BuildingsAcrossTheAntimeridianAreBadInput) {
  ScratchDir dir;
  const fs::path osm = dir / "fiji.osm";
  std::ofstream(osm) << osm_buildings({{-16.7, 179.99}, {-16.7, -179.99}});
  const ProcessResult r = ave_cli({"world", "build", "--osm", osm.string(), "--out", (dir / "w.glb").string()});
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("fiji.osm"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("antimeridian"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "w.glb"));
}

} // namespace
