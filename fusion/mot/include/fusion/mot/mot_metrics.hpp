#pragma once
// CLEAR MOT (Bernardin & Stiefelhagen 2008) and identity (Ristani et al. 2016) metrics, computed
// as the MOTChallenge devkit does (motchallenge-devkit: clearMOTMex.cpp, CLEAR_MOT_HUN.m,
// IDmeasures.m):
//  - ground-truth rows with flag (conf) 0 are removed first; MOT15 has no distractor classes;
//  - per frame, each ground-truth id matched in the previous frame keeps its result id if both are
//    present and still within the threshold; the remaining ones are matched by minimum-cost
//    assignment (largest matching, then least total distance) over pairs within the threshold;
//  - an id switch is a ground-truth id matched to a result id other than the one it was last
//    matched to (Bernardin & Stiefelhagen; py-motmetrics). The devkit's clearMOTMex.cpp counts
//    one only when the ground-truth id was also present in the previous frame, so a person coming
//    back after a gap (or after flag-0 frames) under a new id is not counted there; set
//    EvalOptions::devkit_switch_rule for that. On PETS09-S2L1 / CEM: 31 switches, 30 with it;
//  - a fragmentation is a tracked -> untracked transition between a ground-truth id's first and
//    last tracked frame;
//  - mostly tracked: tracked in >= 80 % of its frames; mostly lost: < 20 %; partially tracked:
//    the rest (py-motmetrics' boundaries; the devkit files exactly 80 % under partially tracked);
//  - MOTA = 1 - (FN + FP + IDSW) / GT boxes; MOTP = mean IoU of the matches (image) or mean
//    ground distance in metres (world; the devkit prints a rescaled percentage instead);
//  - IDF1 = 2 IDTP / (GT boxes + result boxes), IDTP from the one-to-one ground-truth id x
//    result id matching that maximises the number of frames in which the two are within the
//    threshold (no per-frame assignment involved).
#include "fusion/mot/mot_file.hpp"

#include <nlohmann/json.hpp>

#include <optional>
#include <string>

namespace ave::fusion::mot {

enum class MatchMode {
  image,  // boxes: a match needs IoU >= threshold (default 0.5)
  world,  // ground positions (x, y): a match needs distance <= threshold metres (default 1 m)
};

struct EvalOptions {
  MatchMode mode = MatchMode::image;
  // IoU (image) or metres (world); unset: 0.5 IoU or 1 m, the MOTChallenge 2D and 3D protocols.
  std::optional<double> threshold;
  // Only frames first_frame..last_frame (inclusive) of both files are scored, e.g. the frames whose
  // pixels exist. Without last_frame the range ends at the last ground-truth frame, and result
  // rows after it are ignored, as the devkit does.
  std::optional<int> first_frame;
  std::optional<int> last_frame;
  // Count an id switch only when the ground-truth id was present in the previous frame, as the
  // devkit's clearMOTMex.cpp does (see above).
  bool devkit_switch_rule = false;
};

struct MotMetrics {
  MatchMode mode = MatchMode::image;
  double threshold = 0.0;  // as applied (IoU or metres)
  int first_frame = 0;     // the frames scored (0, 0 when there were none)
  int last_frame = 0;

  // What was scored.
  int gt_boxes = 0;      // ground-truth rows after filtering (the denominator of MOTA, recall)
  int result_boxes = 0;  // result rows after filtering
  int gt_ids = 0;
  int result_ids = 0;
  int gt_rows_flag_zero = 0;       // ground-truth rows removed for flag 0
  int gt_rows_out_of_range = 0;    // ground-truth rows outside the frame range
  int result_rows_out_of_range = 0;

  // CLEAR MOT.
  int matches = 0;  // true positives
  int false_positives = 0;
  int false_negatives = 0;
  int id_switches = 0;
  int fragmentations = 0;
  int mostly_tracked = 0;
  int partially_tracked = 0;
  int mostly_lost = 0;
  double recall = 0.0;     // matches / gt_boxes
  double precision = 0.0;  // matches / result_boxes
  double mota = 0.0;
  double motp = 0.0;  // image: mean IoU of matches (0..1); world: mean distance of matches in metres
  double false_alarms_per_frame = 0.0;

  // Identity measures.
  int idtp = 0;
  int idfp = 0;
  int idfn = 0;
  double idf1 = 0.0;
  double idp = 0.0;  // IDTP / result_boxes
  double idr = 0.0;  // IDTP / gt_boxes
  // Ratios with a zero denominator are NaN (JSON null).
};

// Scores `result` against `gt`. Throws ave::base::core::InputError (naming the sequence's source and line)
// when one id appears twice in a frame of either sequence, or, in world mode, a row in range has
// no world position; std::invalid_argument for a threshold that is not positive and finite (or an
// IoU above 1) or first_frame > last_frame.
MotMetrics evaluate_mot(const MotSequence& gt, const MotSequence& result, const EvalOptions& options = {});

// The intersection over union of two boxes (0 when both are empty).
double box_iou(const MotRow& a, const MotRow& b);

// A MOTChallenge-style table (percentages with one decimal, counts as integers), two lines plus a
// line saying what was scored.
std::string format_metrics_table(const MotMetrics& m);

// All fields; ratios as fractions (0..1), NaN as null; "mode": "image" | "world",
// "motp_unit": "iou" | "m".
nlohmann::json metrics_json(const MotMetrics& m);

} // namespace ave::fusion::mot
