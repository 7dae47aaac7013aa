// Key bindings; see key_bindings.hpp.
#include "ave/app/viewer/key_bindings.hpp"

namespace ave::app::viewer {

KeyAction key_action(int key, int mods, bool kiosk, bool ui_wants_keyboard) {
  if (key == keys::q && (mods & keys::mod_control) != 0) return KeyAction::quit;
  if (kiosk || ui_wants_keyboard) return KeyAction::none;
  switch (key) {
  case keys::escape: return KeyAction::quit;
  case keys::f: return KeyAction::fit;
  case keys::n: return KeyAction::next_camera;
  case keys::p: return KeyAction::previous_camera;
  case keys::h: return KeyAction::toggle_ui;
  case keys::t: return KeyAction::toggle_tour;
  case keys::space: return KeyAction::play_pause;
  default: return KeyAction::none;
  }
}

} // namespace ave::app::viewer
