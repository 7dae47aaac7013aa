#pragma once
// Text from files and devices (EXIF Make/Model, device ids in a log, session labels) can carry
// terminal escapes: printed raw, ESC [ ... rewrites the operator's screen or title. What a command
// prints as text goes through terminal_safe first (JSON output is escaped by JSON itself).
#include <string>
#include <string_view>

namespace ave::base::core {

// `text` with every control character but newline and tab (C0, DEL, and the C1 range
// U+0080..U+009F), and every byte that is not part of valid UTF-8, written as \xNN. Printable
// text, UTF-8 included, is unchanged.
std::string terminal_safe(std::string_view text);

} // namespace ave::base::core
