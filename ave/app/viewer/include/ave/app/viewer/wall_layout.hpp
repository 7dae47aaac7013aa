#pragma once
// Wall displays: which part of the virtual desktop a viewer window covers. GL-free (the window
// code asks GLFW for the monitors and passes their rectangles here).
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace ave::app::viewer {

// A monitor's area on the virtual desktop in screen coordinates (GLFW: glfwGetMonitorPos and
// the video mode's size), pixels; width and height > 0.
struct MonitorRect {
  int x = 0, y = 0, width = 0, height = 0;
  bool operator==(const MonitorRect&) const = default;
};

// The smallest rectangle containing every monitor (a borderless window spanning them all);
// nullopt when there are none. Monitors with a non-positive size are ignored.
std::optional<MonitorRect> span_rectangle(std::span<const MonitorRect> monitors);

// The window rectangle for a wall layout: `span` gives the union of all monitors, otherwise the
// monitor with index `monitor` (0-based). Throws ave::base::core::InputError("--monitor", ...) naming the
// valid range when the index does not exist, or ("monitors", ...) when there are none.
MonitorRect wall_rectangle(std::span<const MonitorRect> monitors, bool span, int monitor);

std::string to_string(const MonitorRect& r);  // "1920x1080+0+0"

} // namespace ave::app::viewer
