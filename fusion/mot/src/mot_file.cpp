#include "fusion/mot/mot_file.hpp"

#include "ave/base/core/atomic_file.hpp"
#include "ave/base/core/error.hpp"
#include "ave/base/core/text.hpp"

#include <fmt/format.h>

#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <system_error>

namespace ave::fusion::mot {
namespace {

constexpr std::size_t kMinFields = 6;
constexpr std::size_t kMaxFields = 10;

// Blanks between and around fields (lines are split at '\n' first).
constexpr std::string_view kFieldBlanks = " \t\r\v\f";
bool is_blank(char c) { return kFieldBlanks.find(c) != std::string_view::npos; }

// Splits one line into fields: commas when the line has any (blanks around them ignored; one
// trailing comma tolerated), else runs of blanks. Returns false for an empty field.
bool split_fields(std::string_view line, std::vector<std::string_view>& fields) {
  fields.clear();
  if (line.find(',') != std::string_view::npos) {
    std::size_t start = 0;
    while (true) {
      const std::size_t comma = line.find(',', start);
      const std::size_t len = comma == std::string_view::npos ? std::string_view::npos : comma - start;
      const std::string_view field = base::core::trim(line.substr(start, len), kFieldBlanks);
      if (comma == std::string_view::npos) {
        if (!field.empty()) fields.push_back(field);
        else if (fields.empty()) return false;
        break;
      }
      if (field.empty()) return false;
      // A field holding blanks inside ("1 2,3") is two numbers where one is expected.
      for (char c : field)
        if (is_blank(c)) return false;
      fields.push_back(field);
      start = comma + 1;
    }
    return true;
  }
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_blank(line[i])) ++i;
    const std::size_t begin = i;
    while (i < line.size() && !is_blank(line[i])) ++i;
    if (i > begin) fields.push_back(line.substr(begin, i - begin));
  }
  return true;
}

bool parse_double(std::string_view s, double& out) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const char* end = s.data() + s.size();
  const auto [ptr, ec] = std::from_chars(s.data(), end, out);
  return ec == std::errc() && ptr == end;
}

} // namespace

MotSequence parse_mot_text(std::string_view text, const std::string& source) {
  MotSequence seq;
  seq.source = source;
  std::vector<std::string_view> fields;
  int line_no = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::string_view raw = text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    pos = nl == std::string_view::npos ? text.size() : nl + 1;
    ++line_no;
    const std::string_view line = base::core::trim(raw, kFieldBlanks);
    if (line.empty() || line.front() == '#') continue;
    auto fail = [&](const std::string& why) -> base::core::InputError {
      return base::core::InputError(source, fmt::format("line {}: {} (\"{}\")", line_no, why,
                                            line.size() > 80 ? std::string(line.substr(0, 80)) + "..." : std::string(line)));
    };
    if (!split_fields(line, fields)) throw fail("empty or malformed field");
    if (fields.size() < kMinFields || fields.size() > kMaxFields)
      throw fail(fmt::format("{} fields, expected 6 to 10 (frame, id, left, top, width, height[, conf, x, y, z])",
                             fields.size()));
    std::array<double, kMaxFields> v{};
    for (std::size_t k = 0; k < fields.size(); ++k) {
      if (!parse_double(fields[k], v[k]) || !std::isfinite(v[k]))
        throw fail(fmt::format("field {} \"{}\" is not a finite number", k + 1, fields[k]));
    }
    auto whole = [&](double d, const char* what) {
      if (d != std::floor(d) || d < static_cast<double>(std::numeric_limits<int>::min()) ||
          d > static_cast<double>(std::numeric_limits<int>::max()))
        throw fail(fmt::format("{} {} is not a whole number", what, d));
      return static_cast<int>(d);
    };
    MotRow r;
    r.frame = whole(v[0], "frame");
    r.id = whole(v[1], "id");
    if (r.frame < 1) throw fail(fmt::format("frame {} is before frame 1", r.frame));
    r.left_px = v[2];
    r.top_px = v[3];
    r.width_px = v[4];
    r.height_px = v[5];
    if (r.width_px < 0.0 || r.height_px < 0.0) throw fail("negative box width or height");
    if (fields.size() >= 7) r.conf = v[6];
    if (fields.size() >= 9) {
      r.x_m = v[7];
      r.y_m = v[8];
      r.z_m = fields.size() >= 10 ? v[9] : 0.0;
      // -1 in every world column is the MOT format's "no world position".
      r.has_world = !(r.x_m == -1.0 && r.y_m == -1.0 && (fields.size() < 10 || r.z_m == -1.0));
      if (!r.has_world) r.z_m = -1.0;
    }
    r.line = line_no;
    seq.rows.push_back(r);
  }
  return seq;
}

MotSequence read_mot_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw base::core::InputError(path.string(), "cannot open MOT file");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw base::core::InputError(path.string(), "read error");
  return parse_mot_text(ss.str(), path.string());
}

std::string format_mot_text(const std::vector<MotRow>& rows) {
  std::string out;
  out.reserve(rows.size() * 64);
  for (const auto& r : rows) {
    fmt::format_to(std::back_inserter(out), "{},{},{:.2f},{:.2f},{:.2f},{:.2f},{:g},", r.frame, r.id, r.left_px,
                   r.top_px, r.width_px, r.height_px, r.conf);
    if (r.has_world)
      fmt::format_to(std::back_inserter(out), "{:.3f},{:.3f},{:.3f}\n", r.x_m, r.y_m, r.z_m);
    else
      out += "-1,-1,-1\n";
  }
  return out;
}

void write_mot_file(const std::filesystem::path& path, const std::vector<MotRow>& rows) {
  const std::string text = format_mot_text(rows);
  base::core::AtomicFile file(path);
  file.write(text.data(), text.size());
  file.commit();
}

} // namespace ave::fusion::mot
