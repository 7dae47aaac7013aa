#include "recording_test_util.hpp"

#include "test_support.hpp"

#include <fstream>
#include <iterator>

namespace ave::ingest::recording::test {

std::vector<std::uint8_t> read_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const std::filesystem::path& p, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

Written write_sample(const std::filesystem::path& p, const McapWriterOptions& o, int n) {
  Written w;
  McapWriter writer(p, o);
  const auto s1 = writer.add_schema("test.A", "jsonschema", R"({"type":"object"})");
  const auto c0 = writer.add_channel(s1, "/a", "json", {{"k", "v"}});
  const auto c1 = writer.add_channel(s1, "/b", "json");
  const auto c2 = writer.add_channel(0, "/raw", "application/octet-stream");
  const std::uint16_t chans[3] = {c0, c1, c2};
  std::uint32_t seq[3] = {0, 0, 0};
  for (int i = 0; i < n; ++i) {
    Message m;
    const int k = (i * 7) % 3;
    m.channel_id = chans[k];
    m.sequence = seq[k]++;
    // Mostly increasing, with a few equal and out-of-order times.
    m.log_time = 1'000'000'000ULL + static_cast<std::uint64_t>(i / 2) * 1'000'000ULL - (i % 11 == 0 ? 3'000'000ULL : 0);
    m.publish_time = m.log_time + 5;
    const std::string text = k == 2 ? std::string(static_cast<std::size_t>(i % 37), static_cast<char>(i))
                                    : "{\"i\":" + std::to_string(i) + ",\"pad\":\"" + std::string(static_cast<std::size_t>(i % 50), 'x') + "\"}";
    m.data.assign(text.begin(), text.end());
    writer.write(m.channel_id, m.log_time, m.publish_time, m.data);
    w.messages.push_back(m);
  }
  writer.close();
  return w;
}

std::vector<Message> read_all(const std::filesystem::path& p, McapReaderOptions o) {
  McapReader r(p, o);
  std::vector<Message> out;
  while (auto m = r.next()) out.push_back(std::move(*m));
  return out;
}

std::string compression_test_name(const ::testing::TestParamInfo<Compression>& info) {
  return info.param == Compression::none ? std::string("none") : std::string(compression_name(info.param));
}

std::optional<Validation> validate_with_mcap_core(const std::filesystem::path& file, std::string& skip) {
  const auto dir = ave::test::source_dir() / "tools" / "mcap-validate";
  if (!ave::test::program_available("node")) {
    skip = "node is not installed";
    return std::nullopt;
  }
  if (!std::filesystem::exists(dir / "node_modules" / "@mcap" / "core")) {
    skip = "tools/mcap-validate/node_modules is absent (run tools/setup_node_tools.sh)";
    return std::nullopt;
  }
  const auto r = ave::test::run_process({"node", (dir / "validate.mjs").string(), file.string()});
  Validation v;
  v.exit_code = r.exit_code;
  v.raw = r.out + r.err;
  v.result = nlohmann::json::parse(r.out, nullptr, false);
  return v;
}

} // namespace ave::ingest::recording::test
