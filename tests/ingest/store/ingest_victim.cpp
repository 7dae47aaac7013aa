// The crash test's victim: `ingest_victim DB DIR` ingests DIR into DB and, after each photo's
// transaction has committed, writes "done <index> <sha256> <outcome>" with write(2) (no user-space
// buffer, so a line the test reads was really reported before the kill). "finished" at the end.
#include "ingest/store/photos/photo_ingest.hpp"
#include "ingest/store/store.hpp"

#include <unistd.h>

#include <cstdio>
#include <exception>
#include <string>

namespace {
void say(const std::string& line) {
  std::string s = line + "\n";
  std::size_t done = 0;
  while (done < s.size()) {
    const ssize_t n = ::write(1, s.data() + done, s.size() - done);
    if (n <= 0) return;
    done += static_cast<std::size_t>(n);
  }
}
} // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: ingest_victim DB DIR\n");
    return 2;
  }
  try {
    ave::ingest::store::Store store = ave::ingest::store::Store::open(argv[1]);
    const auto listing = ave::ingest::store::photos::list_photo_files({argv[2]});
    const auto summary = ave::ingest::store::photos::ingest_photos(
        store, listing.files, {}, [](const ave::ingest::store::photos::PhotoItemResult& item, std::size_t index, std::size_t) {
          say(std::string("done ") + std::to_string(index) + std::string(" ") + item.sha256 + " " +
              (item.outcome == ave::ingest::store::photos::PhotoOutcome::failed ? "failed" : "ok"));
        });
    say(std::string("finished ") + std::to_string(summary.stored) + std::string(" ") + std::to_string(summary.failed));
    return summary.failed == 0 && !summary.fatal_error ? 0 : 3;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ingest_victim: %s\n", e.what());
    return 1;
  }
}
