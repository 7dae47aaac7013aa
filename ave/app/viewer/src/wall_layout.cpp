// Wall display rectangles; see wall_layout.hpp.
#include "ave/app/viewer/wall_layout.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace ave::app::viewer {

std::optional<MonitorRect> span_rectangle(std::span<const MonitorRect> monitors) {
  std::optional<MonitorRect> out;
  // Accumulate in 64 bits: monitors may sit at large offsets and x + width must not overflow.
  long long x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  for (const MonitorRect& m : monitors) {
    if (m.width <= 0 || m.height <= 0) continue;
    const long long mx1 = static_cast<long long>(m.x) + m.width;
    const long long my1 = static_cast<long long>(m.y) + m.height;
    if (!out) {
      x0 = m.x;
      y0 = m.y;
      x1 = mx1;
      y1 = my1;
      out = MonitorRect{};
    } else {
      x0 = std::min<long long>(x0, m.x);
      y0 = std::min<long long>(y0, m.y);
      x1 = std::max(x1, mx1);
      y1 = std::max(y1, my1);
    }
  }
  if (out) *out = MonitorRect{static_cast<int>(x0), static_cast<int>(y0), static_cast<int>(x1 - x0), static_cast<int>(y1 - y0)};
  return out;
}

MonitorRect wall_rectangle(std::span<const MonitorRect> monitors, bool span, int monitor) {
  if (monitors.empty()) throw base::core::InputError("monitors", "no monitor is connected");
  if (span) {
    const auto r = span_rectangle(monitors);
    if (!r) throw base::core::InputError("monitors", "no monitor has a usable video mode");
    return *r;
  }
  if (monitor < 0 || static_cast<std::size_t>(monitor) >= monitors.size())
    throw base::core::InputError("--monitor", fmt::format("monitor {} does not exist (there are {}: 0..{})", monitor,
                                               monitors.size(), monitors.size() - 1));
  return monitors[static_cast<std::size_t>(monitor)];
}

std::string to_string(const MonitorRect& r) { return fmt::format("{}x{}{:+d}{:+d}", r.width, r.height, r.x, r.y); }

} // namespace ave::app::viewer
