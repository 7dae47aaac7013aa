#pragma once
// `ave track score --gt GT.txt --result RES.txt [--world] [--threshold X] [--frames FIRST-LAST]
//                  [--devkit-switches] [--json]`
// Scores a MOTChallenge result file against ground truth (ave::fusion::mot::evaluate_mot: CLEAR MOT,
// IDF1, the MOTChallenge devkit protocol; ground-truth rows with flag 0 are ignored).
//   --world       match ground positions (columns x, y, metres; default threshold 1 m) instead of
//                 boxes (IoU, default 0.5)
//   --threshold   IoU (image) or metres (world)
//   --frames      only frames FIRST..LAST of both files, e.g. 1-200
//   --devkit-switches  count an id switch only when the person was in the previous frame
//   --json        one JSON object (ave::fusion::mot::metrics_json: ratios as fractions) instead of a table
// Exit code: 0 scored, 2 bad option values, 3 (ExitCode::bad_input) a file unreadable or invalid.
#include <CLI/CLI.hpp>

namespace ave::app::cli {
// Adds `score` to the given `track` subcommand.
void register_track_score_command(CLI::App& track_cmd);
}
