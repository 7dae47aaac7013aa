#pragma once
// A tensor's shape as text for error messages ("1x25200x85"; "empty").
#include <opencv2/core/mat.hpp>

#include <string>

namespace ave::perception::detect {

inline std::string shape_text(const cv::Mat& m) {
  std::string s;
  for (int i = 0; i < m.dims; ++i) s += (i ? "x" : "") + std::to_string(m.size[i]);
  return s.empty() ? "empty" : s;
}

} // namespace ave::perception::detect
