// `ingest photos` and `db info|check` through the command-line code: exit codes, the summary,
// --json output of db info, and db check failing on a damaged image store.
#include "jpeg_fixture.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>

namespace {

namespace fs = std::filesystem;

ave::test::ProcessResult cli(const std::vector<std::string>& args) {
  std::vector<std::string> argv;
  argv.reserve(args.size() + 1);
  argv.emplace_back(AVE_STORE_CLI);
  for (const auto& a : args) argv.push_back(a);
  return ave::test::run_process(argv);
}

TEST(StoreCli, IngestInfoAndCheck) {
  ave::test::ScratchDir dir;
  for (int i = 0; i < 4; ++i) {
    ave::test::JpegSpec s;
    s.comment = std::string("cli ") + std::to_string(i);
    s.offset_time = "+00:00";
    s.lat_deg = 10.0;
    s.lon_deg = 20.0;
    ave::test::write_file(dir / (std::string("in/sub/p") + std::to_string(i) + ".JPG"), ave::test::make_jpeg(s));
  }
  const std::string db = (dir / "ave.db").string();
  auto r = cli({"ingest", "photos", (dir / "in").string(), "--db", db, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["stored"], 4);
  EXPECT_EQ(j["with_gps"], 4);

  ave::test::write_file(dir / "in/bad.jpg", {'x', 'y'});
  r = cli({"ingest", "photos", (dir / "in").string(), "--db", db, "--json"});
  EXPECT_EQ(r.exit_code, 3) << r.err;  // some files bad
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["already_present"], 4);
  EXPECT_EQ(j["failed"], 1);
  EXPECT_NE(r.err.find("bad.jpg"), std::string::npos) << r.err;

  r = cli({"db", "info", "--db", db, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["schema_version"], 3);  // v3: track point meta and device
  EXPECT_EQ(j["counts"]["frames"], 4);
  EXPECT_EQ(j["counts"]["geo_poses"], 4);
  EXPECT_EQ(j["counts"]["sessions"], 2);
  EXPECT_EQ(j["integrity_check"], "ok");
  EXPECT_EQ(j["images"]["files"], 4);
  EXPECT_EQ(j["sessions"][0]["frames"], 4);
  r = cli({"db", "info", "--db", db});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("integrity_check: ok"), std::string::npos) << r.out;

  r = cli({"db", "check", "--db", db});
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  // Damage one image: check must say so.
  for (const auto& e : fs::recursive_directory_iterator(dir / "ave.db.images")) {
    if (e.is_regular_file()) {
      std::ofstream(e.path(), std::ios::binary | std::ios::app) << "damage";
      break;
    }
  }
  r = cli({"db", "check", "--db", db, "--json"});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_EQ(nlohmann::json::parse(r.out)["images"]["corrupt"], 1);

  r = cli({"db", "info", "--db", (dir / "absent.db").string()});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("absent.db"), std::string::npos);
}

} // namespace
