// docs/CONFIG.md's option tables are the code's: each block between
// "<!-- options NAME -->" and "<!-- end options -->" must be base::options::markdown_table of that
// options struct's defaults. After a deliberate change, run this test with AVE_UPDATE_DOCS=1 to
// rewrite the blocks, and read the diff before committing.
#include "ave/base/options/options.hpp"
#include "fusion/navigation/pose_estimator.hpp"
#include "ingest/config/config.hpp"

#include "test_support.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

namespace {

namespace options = ave::base::options;

// The table of the daemon's keys for which `pick(key)` holds (docs/CONFIG.md gives a section to
// world, sources and devices).
template <class Pick>
std::string daemon_table(Pick&& pick) {
  ave::ingest::config::DaemonConfig config;
  options::Fields all;
  config.visit(all);
  options::Fields picked;
  for (const options::Field& f : all.list())
    if (pick(f.key)) picked.list().push_back(f);
  return options::markdown_table(picked);
}

bool starts_with(const std::string& key, const char* prefix) { return key.rfind(prefix, 0) == 0; }

std::map<std::string, std::string> generated_tables() {
  const auto section = [](const std::string& key) {
    return key == "world" || key == "devices" || starts_with(key, "sources.");
  };
  return {{"daemon", daemon_table([&](const std::string& key) { return !section(key); })},
          {"world", daemon_table([](const std::string& key) { return key == "world"; })},
          {"sources", daemon_table([](const std::string& key) { return starts_with(key, "sources."); })},
          {"devices", daemon_table([](const std::string& key) { return key == "devices"; })},
          {"pose_estimator", options::markdown_table(ave::fusion::navigation::PoseEstimatorOptions{})}};
}

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(ConfigDocs, OptionTablesMatchTheCode) {
  const auto doc_path = ave::test::source_dir() / "docs" / "CONFIG.md";
  std::string doc = read_file(doc_path);
  ASSERT_FALSE(doc.empty()) << doc_path;
  const auto tables = generated_tables();
  const bool update = std::getenv("AVE_UPDATE_DOCS") != nullptr;
  std::size_t found = 0;
  for (const auto& [name, table] : tables) {
    const std::string open = "<!-- options " + name + " -->\n", close = "<!-- end options -->";
    const auto begin = doc.find(open);
    ASSERT_NE(begin, std::string::npos) << doc_path << " has no block " << open;
    const auto body = begin + open.size();
    const auto end = doc.find(close, body);
    ASSERT_NE(end, std::string::npos) << doc_path << ": block " << name << " is not closed";
    ++found;
    if (update) doc.replace(body, end - body, table);
    else EXPECT_EQ(doc.substr(body, end - body), table) << "docs/CONFIG.md's table '" << name
                                                        << "' differs from the code (AVE_UPDATE_DOCS=1 rewrites it)";
  }
  EXPECT_EQ(found, tables.size());
  if (update) std::ofstream(doc_path) << doc;
}

} // namespace
