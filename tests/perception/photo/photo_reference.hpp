#pragma once
// Constants the photo tests share when they compare with exiftool's reading.

namespace ave::perception::photo::test {

// The diagonal of a 36 x 24 mm frame, mm: the "35 mm equivalent" focal length is f · 43.27 / d.
inline constexpr double diag35 = 43.266615305567875;

// exiftool prints rationals with 10 significant digits and other numbers with 15 (%.10g /
// %.15g); rounding to 10 digits moves a value by at most 5e-10 of itself, so that is "agreeing
// to the precision exiftool prints".
inline constexpr double print_rel_tol = 5.1e-10;

} // namespace ave::perception::photo::test
