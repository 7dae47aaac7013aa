#include "ave/perception/detect/detection.hpp"

#include <algorithm>

namespace ave::perception::detect {

double intersection_over_union(const BoxPx& a, const BoxPx& b) {
  if (!(a.w_px > 0 && a.h_px > 0 && b.w_px > 0 && b.h_px > 0)) return 0.0;
  const double iw = std::min(a.right_px(), b.right_px()) - std::max(a.x_px, b.x_px);
  const double ih = std::min(a.bottom_px(), b.bottom_px()) - std::max(a.y_px, b.y_px);
  if (iw <= 0 || ih <= 0) return 0.0;
  const double inter = iw * ih;
  return inter / (a.area_px2() + b.area_px2() - inter);
}

} // namespace ave::perception::detect
