#pragma once
// How far apart two names are, to suggest the known key closest to a misspelt one.
#include <cstddef>
#include <string_view>

namespace ave::base::core {

// Levenshtein distance: the fewest single-character insertions, deletions and substitutions that
// turn `a` into `b`. O(|a|·|b|) time, O(|b|) memory.
std::size_t edit_distance(std::string_view a, std::string_view b);

} // namespace ave::base::core
