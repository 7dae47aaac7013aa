#include "tool_runner.hpp"

#include "test_support.hpp"

#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace ave::base::geo::test {

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'')
      out += "'\\''";
    else
      out += c;
  }
  return out + "'";
}

std::vector<std::string> run_filter(const std::string& command, const std::vector<std::string>& input_lines) {
  ave::test::ScratchDir dir;
  const auto input_path = dir / "input.txt";
  {
    std::ofstream in(input_path);
    for (const auto& line : input_lines) in << line << '\n';
    if (!in) throw std::runtime_error("cannot write " + input_path.string());
  }
  const auto result = ave::test::run_process({"sh", "-c", command + " < " + shell_quote(input_path.string())});
  if (result.exit_code != 0)
    throw std::runtime_error("`" + command + "` exited with " + std::to_string(result.exit_code) + ": " + result.err);
  std::vector<std::string> lines;
  std::istringstream out(result.out);
  for (std::string line; std::getline(out, line);) lines.push_back(line);
  return lines;
}

std::vector<std::string> fields(const std::string& line) {
  std::vector<std::string> out;
  std::istringstream in(line);
  for (std::string f; in >> f;) out.push_back(f);
  return out;
}

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

} // namespace ave::base::geo::test
