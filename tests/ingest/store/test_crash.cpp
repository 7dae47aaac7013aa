// kill -9 at random moments during an ingest: afterwards the database opens, passes
// integrity_check and foreign_key_check, every frame's image exists and hashes to its name, and the
// frames are exactly a prefix of the (deterministic) ingest order containing every photo the
// victim reported done.
#include "ingest/store/photos/photo_ingest.hpp"
#include "ingest/store/sha256.hpp"
#include "ingest/store/store.hpp"

#include "jpeg_fixture.hpp"
#include "test_support.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

extern char** environ;

namespace {

namespace fs = std::filesystem;
using namespace ave;

struct VictimRun {
  bool killed = false;  // SIGKILL arrived while it ran (it had not exited)
  int exit_code = -1;
  std::vector<std::string> done_hashes;
  bool finished = false;
};

VictimRun run_victim(const fs::path& db, const fs::path& photos, const fs::path& out_file,
                     std::optional<std::chrono::microseconds> kill_after) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  const std::string victim = AVE_INGEST_VICTIM;
  std::vector<std::string> args{victim, db.string(), photos.string()};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, victim.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) throw std::runtime_error(std::string("cannot spawn ") + victim);
  if (kill_after) {
    std::this_thread::sleep_for(*kill_after);
    ::kill(pid, SIGKILL);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
  }
  VictimRun run;
  run.killed = WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
  if (WIFEXITED(status)) run.exit_code = WEXITSTATUS(status);
  std::ifstream in(out_file);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string word, index, hash, outcome;
    ls >> word;
    if (word == "done") {
      ls >> index >> hash >> outcome;
      if (outcome == "ok") run.done_hashes.push_back(hash);
    } else if (word == "finished") {
      run.finished = true;
    }
  }
  return run;
}

// What must hold after any crash; returns the number of frames.
std::size_t check_store(const fs::path& db, const std::vector<std::string>& order, const std::vector<std::string>& reported,
                        const std::string& context) {
  ingest::store::Store st = ingest::store::Store::open(db);  // what the next ingest would do: recover the WAL, migrate
  const ingest::store::StoreInfo info = st.info(true);
  EXPECT_EQ(info.integrity_check, "ok") << context;
  EXPECT_EQ(info.foreign_key_violations, 0) << context;
  EXPECT_EQ(info.missing_images, 0) << context;
  EXPECT_EQ(info.corrupt_images, 0) << context;
  const std::vector<std::string> frames = st.frame_image_hashes();
  EXPECT_LE(frames.size(), order.size()) << context;
  for (std::size_t i = 0; i < frames.size() && i < order.size(); ++i)
    EXPECT_EQ(frames[i], order[i]) << context << ": frame " << i << " is not the next photo in order";
  for (const auto& h : reported)
    EXPECT_NE(std::find(frames.begin(), frames.end(), h), frames.end()) << context << ": reported " << h << " is missing";
  return frames.size();
}

TEST(StoreCrash, KillNineAtRandomMomentsLosesNothingCommitted) {
  ave::test::ScratchDir dir;
  const fs::path photos = dir / "photos";
  constexpr int n_photos = 60;
  for (int i = 0; i < n_photos; ++i) {
    ave::test::JpegSpec s;
    s.comment = std::string("crash photo ") + std::to_string(i);
    s.padding_bytes = 8'000 + 97 * static_cast<std::size_t>(i);
    if (i % 2 == 0) {
      s.lat_deg = 45.0 + i * 1e-4;
      s.lon_deg = 7.0;
      s.alt_m = 250;
      s.offset_time = "+01:00";
    }
    char name[32];
    std::snprintf(name, sizeof name, "d%d/img_%03d.jpg", i % 3, i);
    ave::test::write_file(photos / name, ave::test::make_jpeg(s));
  }
  std::vector<std::string> order;
  for (const auto& f : ingest::store::photos::list_photo_files({photos}).files) order.push_back(ingest::store::sha256_file_hex(f));
  ASSERT_EQ(order.size(), static_cast<std::size_t>(n_photos));

  // Calibrate: a whole uninterrupted run, to spread the kills over its duration.
  const auto t0 = std::chrono::steady_clock::now();
  const VictimRun full = run_victim(dir / "calib.db", photos, dir / "calib.out", std::nullopt);
  const auto full_us = std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - t0);
  ASSERT_TRUE(full.finished) << "exit " << full.exit_code;
  ASSERT_EQ(full.done_hashes.size(), order.size());
  EXPECT_EQ(check_store(dir / "calib.db", order, full.done_hashes, "calibration"), order.size());

  std::mt19937 rng(20240601);
  std::uniform_int_distribution<long long> delay_us(0, full_us.count() * 11 / 10);
  int kills = 0, mid_ingest = 0, generation = 0, attempts = 0;
  std::vector<std::string> reported;  // every hash reported done into the current database
  fs::path db = dir / "g0.db";
  int runs_on_db = 0;
  while (kills < 20 && attempts < 200) {
    ++attempts;
    const std::chrono::microseconds delay(delay_us(rng));
    const VictimRun run = run_victim(db, photos, dir / "victim.out", delay);
    reported.insert(reported.end(), run.done_hashes.begin(), run.done_hashes.end());
    const std::string context = std::string("attempt ") + std::to_string(attempts) + " (kill after " +
                                std::to_string(delay.count() / 1000) + " ms)";
    std::size_t frames = 0;
    if (fs::exists(db)) frames = check_store(db, order, reported, context);
    else EXPECT_TRUE(reported.empty()) << context;
    if (run.killed) {
      ++kills;
      if (!run.done_hashes.empty() && frames < order.size()) ++mid_ingest;
    }
    // Resume the same database a few times (a resumed ingest after a crash), then start afresh so
    // that most kills land in the middle of a long ingest rather than after a short remainder.
    if (frames == order.size() || ++runs_on_db == 3) {
      runs_on_db = 0;
      db = dir / (std::string("g") + std::to_string(++generation) + ".db");
      reported.clear();
    }
  }
  EXPECT_EQ(kills, 20);
  EXPECT_GE(mid_ingest, 8) << "too few kills landed in the middle of an ingest to mean anything";

  // Finishing the interrupted database gives every photo exactly once.
  const VictimRun rest = run_victim(db, photos, dir / "rest.out", std::nullopt);
  EXPECT_TRUE(rest.finished);
  EXPECT_EQ(check_store(db, order, rest.done_hashes, "final run"), order.size());
  std::printf("[ crash    ] %d kills (%d mid-ingest) in %d attempts over %d databases; full run %lld ms\n", kills,
              mid_ingest, attempts, generation + 1, static_cast<long long>(full_us.count() / 1000));
}

} // namespace
