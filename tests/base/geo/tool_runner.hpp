#pragma once
// Runs the reference command-line tools (GeoConvert, gdaltransform) as filters: input lines go
// into a file in a scratch directory, which the shell redirects to the tool's standard input
// (ave::test::run_process gives programs /dev/null as stdin).
#include <string>
#include <vector>

namespace ave::base::geo::test {

// `s` quoted for sh, so paths with spaces or quotes survive.
std::string shell_quote(const std::string& s);

// Runs `command` (a sh command line) with `input_lines` on its stdin and returns its stdout,
// split into lines. Throws std::runtime_error with the tool's stderr when it exits non-zero.
std::vector<std::string> run_filter(const std::string& command, const std::vector<std::string>& input_lines);

// The whitespace-separated fields of a line.
std::vector<std::string> fields(const std::string& line);

// A decimal number printed with enough digits to round-trip a double.
std::string num(double v);

} // namespace ave::base::geo::test
