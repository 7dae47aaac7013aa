#pragma once
// One degree in radians, for the viewer's angles written in degrees (`89.0 * deg`).
#include <numbers>

namespace ave::app::viewer {

inline constexpr double deg = std::numbers::pi / 180.0;

} // namespace ave::app::viewer
