#pragma once
// simulate() converts heights with the EGM96 grid that Debian's proj-data ships.
#include "ave/base/geo/geoid.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#define AVE_REQUIRE_EGM96_GRID()                                                  \
  if (!std::filesystem::exists(::ave::base::geo::default_egm96_grid_path()))            \
  GTEST_SKIP() << ::ave::base::geo::default_egm96_grid_path() << " is absent (Debian package proj-data)"

namespace ave::fusion::sim::test {

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void spit(const std::filesystem::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << text;
}

} // namespace ave::fusion::sim::test
