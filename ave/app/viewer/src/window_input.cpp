// The windowed viewer's input: GLFW's key and scroll callbacks queue into the InputState that the
// window user pointer names; once per frame handle_keys maps the queued presses to actions
// (key_bindings) and handle_mouse_and_fly turns the cursor, buttons, wheel and held WASD/QE into
// camera motion.
#include "window_viewer.hpp"

#include "ave/app/viewer/key_bindings.hpp"

#include <cmath>
#include <utility>

namespace ave::app::viewer::window_detail {

void on_key(GLFWwindow* window, int key, int /*scancode*/, int action, int mods) {
  auto* input = static_cast<InputState*>(glfwGetWindowUserPointer(window));
  if (input != nullptr && action == GLFW_PRESS) input->presses.push_back({key, mods});
}

void on_scroll(GLFWwindow* window, double /*x*/, double y) {
  auto* input = static_cast<InputState*>(glfwGetWindowUserPointer(window));
  if (input != nullptr) input->scroll_y += y;
}

void WindowViewer::handle_keys(bool ui_wants_keyboard, int fb_w, int fb_h) {
  for (const KeyPress& k : input_.presses) {
    switch (key_action(k.key, k.mods, o_.kiosk, ui_wants_keyboard)) {
    case KeyAction::none: break;
    case KeyAction::quit: quit_ = true; break;
    case KeyAction::fit: fit(fb_w, fb_h); break;
    case KeyAction::next_camera: step_camera(+1); break;
    case KeyAction::previous_camera: step_camera(-1); break;
    case KeyAction::toggle_ui: show_ui_ = !show_ui_; break;
    case KeyAction::toggle_tour:
      tour_active_ = !tour_active_;
      tour_start_s_ = glfwGetTime();
      break;
    case KeyAction::play_pause:
      if (playback_.playing()) playback_.pause();
      else playback_.play(feed_->timeline());
      break;
    }
  }
  input_.presses.clear();
}

void WindowViewer::handle_mouse_and_fly(double dt_s) {
  const ImGuiIO& io = ImGui::GetIO();
  double x = 0, y = 0;
  glfwGetCursorPos(window_.get(), &x, &y);
  const double dx = have_last_cursor_ ? x - last_x_ : 0.0;
  const double dy = have_last_cursor_ ? y - last_y_ : 0.0;
  last_x_ = x;
  last_y_ = y;
  have_last_cursor_ = true;
  const double scroll = std::exchange(input_.scroll_y, 0.0);
  if (o_.kiosk || tour_active_) return;
  if (!io.WantCaptureMouse) {
    const bool shift = glfwGetKey(window_.get(), GLFW_KEY_LEFT_SHIFT) == GLFW_PRESS;
    const bool left = glfwGetMouseButton(window_.get(), GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
    const bool right = glfwGetMouseButton(window_.get(), GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS;
    const bool middle = glfwGetMouseButton(window_.get(), GLFW_MOUSE_BUTTON_MIDDLE) == GLFW_PRESS;
    if ((dx != 0 || dy != 0)) {
      if (middle || (left && shift)) {
        const double m_per_px = camera_.distance_m() * 0.0015;
        camera_.pan(-dx * m_per_px, dy * m_per_px);
      } else if (left) {
        camera_.orbit(dx * 0.005, dy * 0.005);
      } else if (right) {
        camera_.look(dx * 0.003, -dy * 0.003);
      }
    }
    if (scroll != 0) camera_.zoom(std::pow(0.88, scroll));
  }
  if (!io.WantCaptureKeyboard) {
    const auto down = [&](int key) { return glfwGetKey(window_.get(), key) == GLFW_PRESS ? 1.0 : 0.0; };
    const double fwd = down(GLFW_KEY_W) - down(GLFW_KEY_S);
    const double side = down(GLFW_KEY_D) - down(GLFW_KEY_A);
    const double up = down(GLFW_KEY_E) - down(GLFW_KEY_Q);
    if (fwd != 0 || side != 0 || up != 0) {
      const double speed = fly_speed_mps_ * (glfwGetKey(window_.get(), GLFW_KEY_LEFT_SHIFT) == GLFW_PRESS ? 4.0 : 1.0);
      camera_.fly(fwd * speed * dt_s, side * speed * dt_s, up * speed * dt_s);
    }
  }
}

} // namespace ave::app::viewer::window_detail
