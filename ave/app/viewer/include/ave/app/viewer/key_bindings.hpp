#pragma once
// What a key press does in the viewer, GL-free (so the kiosk's rules are unit-tested). Key and
// modifier codes are GLFW's (printable keys are their upper-case ASCII codes); window.cpp checks
// these constants against GLFW's headers at compile time.
namespace ave::app::viewer {

namespace keys {
inline constexpr int space = 32, escape = 256;
inline constexpr int f = 'F', h = 'H', n = 'N', p = 'P', q = 'Q', t = 'T';
inline constexpr int mod_control = 0x0002;
} // namespace keys

enum class KeyAction { none, quit, fit, next_camera, previous_camera, toggle_ui, toggle_tour, play_pause };

// A kiosk ignores every key but Ctrl+Q (stray keys on a wall display never quit or change it);
// otherwise keys the UI is typing into (ui_wants_keyboard) are ignored too, Ctrl+Q excepted.
KeyAction key_action(int key, int mods, bool kiosk, bool ui_wants_keyboard);

} // namespace ave::app::viewer
