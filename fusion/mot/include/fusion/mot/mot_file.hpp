#pragma once
// MOTChallenge text files (2DMOT2015 / MOT16 layout): one box per line,
//   frame, id, bb_left, bb_top, bb_width, bb_height, conf, x, y, z
// Boxes are image pixels (left/top of the box, origin at the image's top-left corner); x, y, z are
// world (ground-plane) coordinates in metres. In ground truth `conf` is a flag (1 evaluate,
// 0 ignore); in results it is a confidence or -1. Results without world coordinates write -1
// for x, y, z.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace ave::fusion::mot {

struct MotRow {
  int frame = 0;  // 1-based frame number
  int id = 0;     // track / identity id
  double left_px = 0.0;
  double top_px = 0.0;
  double width_px = 0.0;
  double height_px = 0.0;
  double conf = -1.0;  // ground truth: flag (1 evaluate, 0 ignore); result: confidence or -1
  // World position in metres; valid only when has_world (a file gives 9 or 10 columns that are
  // not all -1, the MOT "absent" value).
  double x_m = -1.0;
  double y_m = -1.0;
  double z_m = -1.0;
  bool has_world = false;
  int line = 0;  // 1-based line in the source file (0: not read from a file)
};

struct MotSequence {
  std::string source;  // the file it came from (for messages)
  std::vector<MotRow> rows;
};

// Parses MOT text. Fields are separated by commas and/or blanks (spaces, tabs); 6 to 10 fields
// per line; blank lines and lines starting with '#' are skipped; a missing conf is -1 (kept by
// the ground-truth flag filter, which drops only conf == 0), missing world columns leave
// has_world false. frame and id must be whole numbers (written as 12 or 12.0), frame >= 1; box
// sizes finite and >= 0. Throws ave::base::core::InputError naming `source` and the line number otherwise.
MotSequence parse_mot_text(std::string_view text, const std::string& source);

// Reads a file through parse_mot_text. Throws ave::base::core::InputError when it cannot be read.
MotSequence read_mot_file(const std::filesystem::path& path);

// One line per row, no spaces, fixed formatting: frame,id,left,top,width,height (boxes %.2f),
// conf (%g style, so -1, 0, 1 stay integers), x,y,z (%.3f, or -1,-1,-1 without world).
std::string format_mot_text(const std::vector<MotRow>& rows);

// Writes format_mot_text(rows) through a temporary file and a rename (ave::base::core::OutputError on failure).
void write_mot_file(const std::filesystem::path& path, const std::vector<MotRow>& rows);

} // namespace ave::fusion::mot
