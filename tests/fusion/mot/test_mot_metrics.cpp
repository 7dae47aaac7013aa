// CLEAR MOT and IDF1: tiny sequences whose counts are worked out by hand in the comments, the
// devkit's rules (kept matches, id switches only after a present previous frame), world mode, and
// the PETS09-S2L1 cross-check against figures computed independently with the devkit protocol.
#include "fusion/mot/mot_metrics.hpp"

#include "ave/base/core/error.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <stdexcept>
#include <string>

namespace {

using ave::fusion::mot::EvalOptions;
using ave::fusion::mot::evaluate_mot;
using ave::fusion::mot::MatchMode;
using ave::fusion::mot::MotMetrics;
using ave::fusion::mot::MotRow;
using ave::fusion::mot::MotSequence;

// A 10x10 px box at x = left (top 0). Two such boxes shifted by s px overlap with
// IoU = (10 - s) / (10 + s): s = 2.5 gives 0.6, s = 10/3 gives exactly 0.5.
MotRow box(int frame, int id, double left, double conf = 1.0) {
  MotRow r;
  r.frame = frame;
  r.id = id;
  r.left_px = left;
  r.top_px = 0.0;
  r.width_px = 10.0;
  r.height_px = 10.0;
  r.conf = conf;
  return r;
}

MotRow ground(int frame, int id, double x_m, double y_m) {
  MotRow r = box(frame, id, 0.0);
  r.x_m = x_m;
  r.y_m = y_m;
  r.z_m = 0.0;
  r.has_world = true;
  return r;
}

MotSequence seq(std::vector<MotRow> rows, std::string name = "seq") {
  int line = 0;
  for (auto& r : rows) r.line = ++line;
  return {std::move(name), std::move(rows)};
}

TEST(MotMetrics, BoxIou) {
  EXPECT_DOUBLE_EQ(box_iou(box(1, 1, 0), box(1, 1, 0)), 1.0);
  EXPECT_DOUBLE_EQ(box_iou(box(1, 1, 0), box(1, 1, 2.5)), 0.6);
  EXPECT_DOUBLE_EQ(box_iou(box(1, 1, 0), box(1, 1, 10)), 0.0);
  MotRow empty = box(1, 1, 0);
  empty.width_px = 0.0;
  EXPECT_DOUBLE_EQ(box_iou(empty, empty), 0.0);
}

TEST(MotMetrics, PerfectTracking) {
  const auto gt = seq({box(1, 1, 0), box(1, 2, 50), box(2, 1, 1), box(2, 2, 51), box(3, 2, 52)});
  const MotMetrics m = evaluate_mot(gt, gt);
  EXPECT_EQ(m.matches, 5);
  EXPECT_EQ(m.false_positives, 0);
  EXPECT_EQ(m.false_negatives, 0);
  EXPECT_EQ(m.id_switches, 0);
  EXPECT_DOUBLE_EQ(m.mota, 1.0);
  EXPECT_DOUBLE_EQ(m.motp, 1.0);
  EXPECT_DOUBLE_EQ(m.idf1, 1.0);
  EXPECT_EQ(m.mostly_tracked, 2);
  EXPECT_EQ(m.first_frame, 1);
  EXPECT_EQ(m.last_frame, 3);
}

TEST(MotMetrics, IdSwitchHalvesIdf1) {
  // One person in frames 1-4; the tracker calls it 7 in frames 1-2 and 8 in frames 3-4.
  // CLEAR: 4 matches, 1 switch (frame 3): MOTA = 1 - 1/4. IDF1: gt 1 <-> 7 shares 2 frames,
  // IDTP = 2 of 4 + 4 boxes: 2*2/8 = 0.5.
  const auto gt = seq({box(1, 1, 0), box(2, 1, 0), box(3, 1, 0), box(4, 1, 0)});
  const auto res = seq({box(1, 7, 0), box(2, 7, 0), box(3, 8, 0), box(4, 8, 0)});
  const MotMetrics m = evaluate_mot(gt, res);
  EXPECT_EQ(m.matches, 4);
  EXPECT_EQ(m.id_switches, 1);
  EXPECT_EQ(m.fragmentations, 0);
  EXPECT_DOUBLE_EQ(m.mota, 0.75);
  EXPECT_EQ(m.idtp, 2);
  EXPECT_EQ(m.idfn, 2);
  EXPECT_EQ(m.idfp, 2);
  EXPECT_DOUBLE_EQ(m.idf1, 0.5);
  EXPECT_EQ(m.result_ids, 2);
}

TEST(MotMetrics, MissFalsePositiveAndFragment) {
  // GT 1 in frames 1-5; the tracker follows it in 1, 2, 4, 5, loses it in 3 and puts a box far
  // away there. FN 1, FP 1, no switch (same id after the gap): MOTA = 1 - 2/5 = 0.6.
  // Tracked 4/5 = 80 %: mostly tracked. One tracked -> lost transition: 1 fragmentation.
  // IDF1: IDTP 4 of 5 GT and 5 result boxes: 0.8. MOTP: IoU 1, 1, 0.6, 1 -> 0.9.
  const auto gt = seq({box(1, 1, 0), box(2, 1, 0), box(3, 1, 0), box(4, 1, 0), box(5, 1, 0)});
  const auto res = seq({box(1, 3, 0), box(2, 3, 0), box(3, 4, 200), box(4, 3, 2.5), box(5, 3, 0)});
  const MotMetrics m = evaluate_mot(gt, res);
  EXPECT_EQ(m.matches, 4);
  EXPECT_EQ(m.false_negatives, 1);
  EXPECT_EQ(m.false_positives, 1);
  EXPECT_EQ(m.id_switches, 0);
  EXPECT_EQ(m.fragmentations, 1);
  EXPECT_EQ(m.mostly_tracked, 1);
  EXPECT_DOUBLE_EQ(m.mota, 0.6);
  EXPECT_NEAR(m.motp, 0.9, 1e-12);
  EXPECT_DOUBLE_EQ(m.recall, 0.8);
  EXPECT_DOUBLE_EQ(m.precision, 0.8);
  EXPECT_DOUBLE_EQ(m.idf1, 0.8);
  EXPECT_DOUBLE_EQ(m.false_alarms_per_frame, 0.2);
}

TEST(MotMetrics, KeepsPreviousMatchOverABetterOne) {
  // Frame 2: result 1 drifts to IoU 0.6 while result 2 sits exactly on the person. The devkit
  // keeps the still-valid match (1), so 2 is a false positive and there is no switch.
  const auto gt = seq({box(1, 1, 0), box(2, 1, 0)});
  const auto res = seq({box(1, 1, 0), box(2, 1, 2.5), box(2, 2, 0)});
  const MotMetrics m = evaluate_mot(gt, res);
  EXPECT_EQ(m.matches, 2);
  EXPECT_EQ(m.false_positives, 1);
  EXPECT_EQ(m.id_switches, 0);
  EXPECT_NEAR(m.motp, 0.8, 1e-12);  // (1 + 0.6) / 2
  // Once the kept match becomes invalid (IoU 0.5 - a bit), the person switches to result 2.
  const auto res2 = seq({box(1, 1, 0), box(2, 1, 3.4), box(2, 2, 0)});
  const MotMetrics m2 = evaluate_mot(gt, res2);
  EXPECT_EQ(m2.id_switches, 1);
  EXPECT_EQ(m2.false_positives, 1);
}

TEST(MotMetrics, AssignmentMaximisesMatches) {
  // A at 0, B at 3.5; R1 at 1, R2 at -2. A-R1 IoU 0.82 is the best pair but leaves B without a
  // partner (B-R2 and A... no); A-R2 (IoU 0.67) and B-R1 (IoU 0.6) match both.
  const auto gt = seq({box(1, 1, 0), box(1, 2, 3.5)});
  const auto res = seq({box(1, 11, 1), box(1, 12, -2)});
  const MotMetrics m = evaluate_mot(gt, res);
  EXPECT_EQ(m.matches, 2);
  EXPECT_EQ(m.false_negatives, 0);
  EXPECT_NEAR(m.motp, (8.0 / 12.0 + 7.5 / 12.5) / 2.0, 1e-12);
}

TEST(MotMetrics, SwitchAfterAGap) {
  // GT 1 is absent in frame 3 and comes back under a new result id: a switch (its last match was
  // 5, now 6): MOTA = 1 - 1/4. The devkit's rule wants the GT id in the previous frame and counts
  // none. IDF1 pays either way (IDTP 2 of 4 + 4), and the gap is a fragmentation (the devkit looks
  // at every frame between the first and last tracked one).
  const auto gt = seq({box(1, 1, 0), box(2, 1, 0), box(4, 1, 0), box(5, 1, 0)});
  const auto res = seq({box(1, 5, 0), box(2, 5, 0), box(4, 6, 0), box(5, 6, 0)});
  const MotMetrics m = evaluate_mot(gt, res);
  EXPECT_EQ(m.id_switches, 1);
  EXPECT_DOUBLE_EQ(m.mota, 0.75);
  EXPECT_DOUBLE_EQ(m.idf1, 0.5);
  EXPECT_EQ(m.fragmentations, 1);
  EvalOptions devkit;
  devkit.devkit_switch_rule = true;
  const MotMetrics d = evaluate_mot(gt, res, devkit);
  EXPECT_EQ(d.id_switches, 0);
  EXPECT_DOUBLE_EQ(d.mota, 1.0);
  // Present in frame 3 but missed there: a switch under both rules.
  const auto gt2 = seq({box(1, 1, 0), box(2, 1, 0), box(3, 1, 0), box(4, 1, 0), box(5, 1, 0)});
  for (const auto& o : {EvalOptions{}, devkit}) {
    const MotMetrics m2 = evaluate_mot(gt2, res, o);
    EXPECT_EQ(m2.id_switches, 1);
    EXPECT_EQ(m2.false_negatives, 1);
    EXPECT_DOUBLE_EQ(m2.mota, 1.0 - 2.0 / 5.0);
  }
}

TEST(MotMetrics, MostlyTrackedAndLost) {
  // Three people over 10 frames, tracked in 10, 5 and 1 of them: MT 1, PT 1, ML 1.
  std::vector<MotRow> g, r;
  for (int f = 1; f <= 10; ++f) {
    g.push_back(box(f, 1, 0));
    g.push_back(box(f, 2, 100));
    g.push_back(box(f, 3, 200));
    r.push_back(box(f, 1, 0));
    if (f <= 5) r.push_back(box(f, 2, 100));
    if (f == 1) r.push_back(box(f, 3, 200));
  }
  const MotMetrics m = evaluate_mot(seq(g), seq(r));
  EXPECT_EQ(m.mostly_tracked, 1);
  EXPECT_EQ(m.partially_tracked, 1);
  EXPECT_EQ(m.mostly_lost, 1);
  EXPECT_EQ(m.false_negatives, 14);
}

TEST(MotMetrics, FlagZeroAndFrameRange) {
  // GT 2 is flagged "ignore": removed before scoring, so the tracker's box on it is a false
  // positive (MOT15 has no distractor handling). Frame 3 is outside the range 1-2.
  const auto gt = seq({box(1, 1, 0), box(1, 2, 100, 0.0), box(2, 1, 0), box(3, 1, 0)});
  const auto res = seq({box(1, 1, 0), box(1, 2, 100), box(2, 1, 0), box(3, 1, 50)});
  EvalOptions o;
  o.last_frame = 2;
  const MotMetrics m = evaluate_mot(gt, res, o);
  EXPECT_EQ(m.gt_rows_flag_zero, 1);
  EXPECT_EQ(m.gt_rows_out_of_range, 1);
  EXPECT_EQ(m.result_rows_out_of_range, 1);
  EXPECT_EQ(m.gt_boxes, 2);
  EXPECT_EQ(m.result_boxes, 3);
  EXPECT_EQ(m.false_positives, 1);
  EXPECT_DOUBLE_EQ(m.mota, 0.5);
  // Without a range, frame 3 counts: its result box misses (FN 1, FP 2 in all).
  const MotMetrics all = evaluate_mot(gt, res);
  EXPECT_EQ(all.false_positives, 2);
  EXPECT_EQ(all.false_negatives, 1);
  // Results after the last GT frame are ignored, as the devkit clips them.
  const auto res_late = seq({box(1, 1, 0), box(2, 1, 0), box(3, 1, 0), box(9, 1, 0)});
  EXPECT_EQ(evaluate_mot(gt, res_late).result_rows_out_of_range, 1);
}

TEST(MotMetrics, ThresholdOption) {
  // IoU 0.6: a match at the default 0.5, not at 0.7.
  const auto gt = seq({box(1, 1, 0)});
  const auto res = seq({box(1, 1, 2.5)});
  EXPECT_EQ(evaluate_mot(gt, res).matches, 1);
  EvalOptions o;
  o.threshold = 0.7;
  EXPECT_EQ(evaluate_mot(gt, res, o).matches, 0);
  o.threshold = 1.5;
  EXPECT_THROW(evaluate_mot(gt, res, o), std::invalid_argument);
  o.threshold = 0.0;
  EXPECT_THROW(evaluate_mot(gt, res, o), std::invalid_argument);
}

TEST(MotMetrics, BadSequencesAreInputErrors) {
  const auto gt = seq({box(1, 1, 0), box(1, 1, 5)}, "gt.txt");
  try {
    (void)evaluate_mot(gt, seq({}));
    FAIL() << "duplicate id accepted";
  } catch (const ave::base::core::InputError& e) {
    EXPECT_EQ(e.input(), "gt.txt");
    EXPECT_NE(std::string(e.what()).find("line 2: id 1 appears twice in frame 1"), std::string::npos) << e.what();
  }
  EvalOptions w;
  w.mode = MatchMode::world;
  EXPECT_THROW(evaluate_mot(seq({box(1, 1, 0)}), seq({box(1, 1, 0)}), w), ave::base::core::InputError);
}

TEST(MotMetrics, EmptyInputs) {
  const MotMetrics m = evaluate_mot(seq({}), seq({}));
  EXPECT_EQ(m.gt_boxes, 0);
  EXPECT_TRUE(std::isnan(m.mota));
  EXPECT_TRUE(std::isnan(m.idf1));
  EXPECT_TRUE(metrics_json(m)["mota"].is_null());
  const MotMetrics only_fp = evaluate_mot(seq({}), seq({box(1, 1, 0)}));
  EXPECT_EQ(only_fp.false_positives, 1);
  EXPECT_DOUBLE_EQ(only_fp.precision, 0.0);
}

TEST(MotMetrics, WorldModeHandMade) {
  // Distances 0.3 m and 1.2 m: one match at the default 1 m, MOTP 0.3 m.
  const auto gt = seq({ground(1, 1, 0.0, 0.0), ground(1, 2, 10.0, 0.0)});
  const auto res = seq({ground(1, 5, 0.3, 0.0), ground(1, 6, 10.0, 1.2)});
  EvalOptions w;
  w.mode = MatchMode::world;
  const MotMetrics m = evaluate_mot(gt, res, w);
  EXPECT_EQ(m.matches, 1);
  EXPECT_NEAR(m.motp, 0.3, 1e-12);
  w.threshold = 1.5;
  EXPECT_EQ(evaluate_mot(gt, res, w).matches, 2);
}

ave::fusion::mot::MotSequence shifted(const MotSequence& s, double dx_m, double dy_m) {
  MotSequence out = s;
  for (auto& r : out.rows) {
    r.x_m += dx_m;
    r.y_m += dy_m;
  }
  return out;
}

TEST(MotMetrics, WorldModePetsGroundTruth) {
  AVE_REQUIRE_SHARED_FILE(gt_path, "data/tracking/pets09-s2l1/gt/gt.txt");
  const auto gt = ave::fusion::mot::read_mot_file(gt_path);
  EvalOptions w;
  w.mode = MatchMode::world;
  const MotMetrics self = evaluate_mot(gt, gt, w);
  // The result keeps its flag-0 rows (results have no flag): those 174 are false positives
  // against the filtered GT. Scoring against the filtered GT itself gives exactly 100 %.
  MotSequence evaluated = gt;
  std::erase_if(evaluated.rows, [](const MotRow& r) { return r.conf == 0.0; });
  const MotMetrics exact = evaluate_mot(gt, evaluated, w);
  EXPECT_EQ(exact.gt_boxes, 4476);
  EXPECT_DOUBLE_EQ(exact.mota, 1.0);
  EXPECT_DOUBLE_EQ(exact.idf1, 1.0);
  EXPECT_NEAR(exact.motp, 0.0, 1e-12);
  EXPECT_EQ(self.false_positives, 174);

  // 0.5 m off (diagonal, 0.3536 m in x and y): still every match, MOTP 0.5 m.
  const double d = 0.5 / std::sqrt(2.0);
  const MotMetrics half = evaluate_mot(gt, shifted(evaluated, d, d), w);
  EXPECT_DOUBLE_EQ(half.mota, 1.0);
  EXPECT_EQ(half.matches, 4476);
  EXPECT_NEAR(half.motp, 0.5, 1e-9);
  // 1.5 m off: no person matches their own shifted track. (The whole sequence still has some
  // matches: people walking side by side land within 1 m of a neighbour's shifted position.)
  for (int id = 1; id <= 30; ++id) {
    MotSequence one = evaluated;
    std::erase_if(one.rows, [id](const MotRow& r) { return r.id != id; });
    if (one.rows.empty()) continue;
    const MotMetrics own = evaluate_mot(one, shifted(one, 1.5, 0.0), w);
    EXPECT_EQ(own.matches, 0) << "id " << id;
    EXPECT_EQ(own.false_negatives, static_cast<int>(one.rows.size()));
    EXPECT_EQ(evaluate_mot(one, shifted(one, 0.0, -0.9), w).matches, static_cast<int>(one.rows.size()));
  }
  const MotMetrics far = evaluate_mot(gt, shifted(evaluated, 1.5, 0.0), w);
  EXPECT_LT(far.mota, 0.0);
  EXPECT_LT(far.idf1, 0.2);
  // The same shift with the threshold raised to 2 m matches again.
  w.threshold = 2.0;
  EXPECT_EQ(evaluate_mot(gt, shifted(evaluated, 1.5, 0.0), w).id_switches, 0);
}

// PETS09-S2L1, the CEM result shipped with the MOTChallenge devkit, against MOT15 gt.txt. The
// expected figures are the README's (computed there with separate code following the devkit);
// counts are asserted exactly, percentages to +-0.15.
TEST(MotMetrics, PetsCemCrossCheck) {
  AVE_REQUIRE_SHARED_FILE(gt_path, "data/tracking/pets09-s2l1/gt/gt.txt");
  AVE_REQUIRE_SHARED_FILE(res_path, "data/tracking/pets09-s2l1/reference/cem-devkit-result-PETS09-S2L1.txt");
  const auto gt = ave::fusion::mot::read_mot_file(gt_path);
  const auto res = ave::fusion::mot::read_mot_file(res_path);
  EXPECT_EQ(res.rows.size(), 4477u);

  const MotMetrics m = evaluate_mot(gt, res);
  std::cout << ave::fusion::mot::format_metrics_table(m);
  EXPECT_EQ(m.first_frame, 1);
  EXPECT_EQ(m.last_frame, 795);
  EXPECT_EQ(m.gt_boxes, 4476);
  EXPECT_EQ(m.gt_rows_flag_zero, 174);
  EXPECT_EQ(m.gt_ids, 19);
  EXPECT_EQ(m.result_ids, 44);
  EXPECT_EQ(m.false_positives, 368);
  EXPECT_EQ(m.false_negatives, 367);
  EXPECT_EQ(m.id_switches, 31);
  EXPECT_EQ(m.matches, 4109);
  EXPECT_NEAR(100.0 * m.mota, 82.9, 0.15);
  EXPECT_NEAR(100.0 * m.motp, 73.1, 0.15);
  EXPECT_NEAR(100.0 * m.idf1, 66.6, 0.15);
  EXPECT_NEAR(100.0 * m.recall, 91.8, 0.15);
  EXPECT_NEAR(100.0 * m.precision, 91.8, 0.15);
  // Internal consistency.
  EXPECT_EQ(m.matches + m.false_negatives, m.gt_boxes);
  EXPECT_EQ(m.matches + m.false_positives, m.result_boxes);
  EXPECT_EQ(m.mostly_tracked + m.partially_tracked + m.mostly_lost, m.gt_ids);
  // The devkit's own switch rule misses one: GT 12 comes back at frame 245 after its flag-0
  // frames 147-244 under another result id. Everything else is unchanged.
  EvalOptions devkit;
  devkit.devkit_switch_rule = true;
  const MotMetrics d = evaluate_mot(gt, res, devkit);
  EXPECT_EQ(d.id_switches, 30);
  EXPECT_EQ(d.false_positives, 368);
  EXPECT_EQ(d.idtp, m.idtp);

  EvalOptions first300;
  first300.first_frame = 1;
  first300.last_frame = 300;
  const MotMetrics p = evaluate_mot(gt, res, first300);
  std::cout << ave::fusion::mot::format_metrics_table(p);
  EXPECT_EQ(p.gt_boxes, 1700);
  EXPECT_NEAR(100.0 * p.mota, 73.7, 0.15);  // 1 - (229 FP + 205 FN + 13) / 1700 = 73.71
  // IDTP 1153: 2 * 1153 / (1700 + 1724) = 67.35, printed 67.3; the README's 67.4 is 0.05 away
  // (one more IDTP there would be 67.41), within the tolerance.
  EXPECT_NEAR(100.0 * p.idf1, 67.4, 0.15);
}

} // namespace
