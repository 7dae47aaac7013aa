// The bundled replay logs (replay_logs/*.mcap, made by `ave log synth`) replayed by `aved replay`
// as change-indication goldens: the store's tables and the published stream must hash to what
// replay_logs/<name>.expected.json says, so any change in behaviour shows as a diff there.
// AVE_UPDATE_GOLDENS=1 rewrites the expected files (then review the diff and commit it).
// The poses are also checked against the simulator's truth (<name>.truth.json).
#include "ingest/store/store.hpp"
#include "test_support.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <numbers>

namespace ave::ingest::pipeline {
namespace {

namespace fs = std::filesystem;

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

std::vector<std::string> bundled_logs() {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(test::source_dir() / "replay_logs"))
    if (e.path().extension() == ".mcap") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

class ReplayLogs : public ::testing::TestWithParam<std::string> {};

TEST_P(ReplayLogs, ReplayMatchesItsGoldenDigestAndTheTruth) {
  const fs::path dir = test::source_dir() / "replay_logs";
  const fs::path log = dir / (GetParam() + ".mcap");
  const fs::path expected_file = dir / (GetParam() + ".expected.json");
  test::ScratchDir scratch;
  const auto r = test::run_process({(test::binary_dir() / "ingest/pipeline/aved").string(), "replay", log.string(), "--db",
                                    (scratch / "replay.db").string(), "--fast", "--digest", (scratch / "digest.json").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto digest = read_json(scratch / "digest.json");
  if (std::getenv("AVE_UPDATE_GOLDENS")) {
    std::ofstream(expected_file) << digest.dump(2) << "\n";
    GTEST_SKIP() << "wrote " << expected_file;
  }
  ASSERT_TRUE(fs::exists(expected_file)) << "no golden " << expected_file << " (AVE_UPDATE_GOLDENS=1 writes it)";
  const auto expected = read_json(expected_file);
  EXPECT_EQ(digest.at("messages"), expected.at("messages"));
  EXPECT_EQ(digest.at("poses_stored"), expected.at("poses_stored"));
  EXPECT_EQ(digest.at("published_sha256"), expected.at("published_sha256")) << "the published posed frames changed";
  for (const auto& [table, sha] : expected.at("store_tables_sha256").items())
    EXPECT_EQ(digest.at("store_tables_sha256").at(table), sha) << "store table " << table << " changed";

  // Against the truth: the poses the replay stored, per device frame number.
  const auto truth = read_json(dir / (GetParam() + ".truth.json"));
  std::map<std::uint64_t, nlohmann::json> by_frame;
  for (const auto& t : truth) by_frame[t.at("device_frame_number").get<std::uint64_t>()] = t;
  auto store = ingest::store::Store::open(scratch / "replay.db", {ingest::store::OpenMode::read_only});
  double sum_p2 = 0, sum_r2 = 0;
  std::size_t n = 0;
  for (const auto& f : store.frames_after(0)) {
    const auto poses = store.poses_of_frame(f.id);
    ASSERT_EQ(poses.size(), 1u);
    const auto& t = by_frame.at(f.meta.at("device_frame_number").get<std::uint64_t>());
    const auto tp = t.at("p_W_m").get<std::vector<double>>();
    const auto tq = t.at("q_W_C").get<std::vector<double>>();
    const Eigen::Vector3d dp = Eigen::Vector3d(poses[0].p_W_m[0], poses[0].p_W_m[1], poses[0].p_W_m[2]) - Eigen::Vector3d(tp[0], tp[1], tp[2]);
    const Eigen::Quaterniond q(poses[0].q_W_C[0], poses[0].q_W_C[1], poses[0].q_W_C[2], poses[0].q_W_C[3]);
    const double a = q.angularDistance(Eigen::Quaterniond(tq[0], tq[1], tq[2], tq[3]));
    sum_p2 += dp.squaredNorm();
    sum_r2 += a * a;
    ++n;
  }
  ASSERT_EQ(n, truth.size());
  const double rms_p = std::sqrt(sum_p2 / static_cast<double>(n));
  const double rms_deg = std::sqrt(sum_r2 / static_cast<double>(n)) * 180 / std::numbers::pi;
  RecordProperty("rms_position_m", std::to_string(rms_p));
  RecordProperty("rms_rotation_deg", std::to_string(rms_deg));
  std::printf("%s: %zu posed frames, RMS %.2f m / %.2f deg against the truth\n", GetParam().c_str(), n, rms_p, rms_deg);
  EXPECT_LT(rms_p, 6.0);
  EXPECT_LT(rms_deg, 4.0);
}

INSTANTIATE_TEST_SUITE_P(Bundled, ReplayLogs, ::testing::ValuesIn(bundled_logs()),
                         [](const ::testing::TestParamInfo<std::string>& p) {
                           std::string s = p.param;
                           for (auto& c : s)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return s;
                         });

} // namespace
} // namespace ave::ingest::pipeline
