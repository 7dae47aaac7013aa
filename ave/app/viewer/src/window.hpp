#pragma once
// The windowed viewer (GLFW + Dear ImGui); run_viewer chooses between it and the snapshots.
#include "ave/app/scene/posed_frame.hpp"
#include "ave/app/viewer/viewer.hpp"

#include <stdexcept>

namespace ave::app::viewer {

// No window could be made (no display server, GLFW or GL 3.3 unavailable): the caller falls back
// to headless snapshots.
class WindowUnavailable : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

// Opens the window per `options` (resolved) and runs until it closes. `source` may be null.
ViewerResult run_window(const ViewerOptions& options, const world::model::WorldModel& world, app::scene::FrameSource* source);

} // namespace ave::app::viewer
