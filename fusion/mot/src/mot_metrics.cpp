#include "fusion/mot/mot_metrics.hpp"

#include "fusion/assignment/assignment.hpp"
#include "ave/base/core/error.hpp"

#include <Eigen/Core>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>
#include <utility>
#include <vector>

namespace ave::fusion::mot {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double ratio(double num, double den) { return den == 0.0 ? kNaN : num / den; }

// One sequence cut to the scored frames: per frame the rows (indices into seq.rows) sorted by id,
// and the ids renumbered 0..n-1 in increasing order.
struct FrameIndex {
  std::vector<std::vector<int>> rows_by_frame;  // [frame - first] -> row indices, by id
  std::vector<int> dense_id;                    // row index -> 0..n-1 (-1: not scored)
  int num_ids = 0;
  int num_rows = 0;
};

FrameIndex index_frames(const MotSequence& seq, const std::vector<char>& keep, int first, int last, bool world) {
  FrameIndex fi;
  fi.dense_id.assign(seq.rows.size(), -1);
  if (last < first) return fi;
  fi.rows_by_frame.resize(static_cast<std::size_t>(last - first) + 1);
  std::map<int, int> ids;
  for (std::size_t i = 0; i < seq.rows.size(); ++i) {
    if (!keep[i]) continue;
    const MotRow& r = seq.rows[i];
    if (world && !r.has_world)
      throw base::core::InputError(seq.source, fmt::format("line {}: frame {} id {} has no world position (x, y), needed in world mode",
                                               r.line, r.frame, r.id));
    ids.emplace(r.id, 0);
    fi.rows_by_frame[static_cast<std::size_t>(r.frame - first)].push_back(static_cast<int>(i));
    ++fi.num_rows;
  }
  int next = 0;
  for (auto& [id, dense] : ids) dense = next++;
  fi.num_ids = next;
  for (auto& frame_rows : fi.rows_by_frame) {
    std::stable_sort(frame_rows.begin(), frame_rows.end(),
                     [&](int a, int b) { return seq.rows[a].id < seq.rows[b].id; });
    for (std::size_t k = 1; k < frame_rows.size(); ++k) {
      const MotRow& a = seq.rows[frame_rows[k - 1]];
      const MotRow& b = seq.rows[frame_rows[k]];
      if (a.id == b.id)
        throw base::core::InputError(seq.source, fmt::format("line {}: id {} appears twice in frame {} (also line {})", b.line, b.id,
                                                 b.frame, a.line));
    }
    for (int row : frame_rows) fi.dense_id[row] = ids.at(seq.rows[row].id);
  }
  return fi;
}

} // namespace

double box_iou(const MotRow& a, const MotRow& b) {
  const double area_a = a.width_px * a.height_px;
  const double area_b = b.width_px * b.height_px;
  const double ix = std::max(0.0, std::min(a.left_px + a.width_px, b.left_px + b.width_px) - std::max(a.left_px, b.left_px));
  const double iy = std::max(0.0, std::min(a.top_px + a.height_px, b.top_px + b.height_px) - std::max(a.top_px, b.top_px));
  const double inter = ix * iy;
  const double uni = area_a + area_b - inter;
  return uni > 0.0 ? inter / uni : 0.0;
}

MotMetrics evaluate_mot(const MotSequence& gt, const MotSequence& result, const EvalOptions& options) {
  const bool world = options.mode == MatchMode::world;
  const double threshold = options.threshold.value_or(world ? 1.0 : 0.5);
  if (!std::isfinite(threshold) || threshold <= 0.0 || (!world && threshold > 1.0))
    throw std::invalid_argument(fmt::format("MOT match threshold {} must be in (0, {}]", threshold, world ? "inf" : "1"));
  // Everything is matched on a distance: 1 - IoU in image mode (as the devkit does), metres in
  // world mode; a pair matches when its distance is <= max_distance.
  const double max_distance = world ? threshold : 1.0 - threshold;
  auto distance = [&](const MotRow& g, const MotRow& r) {
    return world ? std::hypot(g.x_m - r.x_m, g.y_m - r.y_m) : 1.0 - box_iou(g, r);
  };

  MotMetrics m;
  m.mode = options.mode;
  m.threshold = threshold;

  // Frame range. Without an explicit end, scoring stops at the last ground-truth frame (the devkit
  // clips results there).
  const int first = options.first_frame.value_or(1);
  std::vector<char> gt_keep(gt.rows.size(), 0), res_keep(result.rows.size(), 0);
  int last_gt = 0, last_res = 0;
  for (const auto& r : gt.rows)
    if (r.conf != 0.0 && r.frame >= first) last_gt = std::max(last_gt, r.frame);
  for (const auto& r : result.rows)
    if (r.frame >= first) last_res = std::max(last_res, r.frame);
  const int last = options.last_frame.value_or(last_gt > 0 ? last_gt : last_res);
  if (options.first_frame && options.last_frame && first > last)
    throw std::invalid_argument(fmt::format("MOT frame range {}-{} is empty", first, last));
  for (std::size_t i = 0; i < gt.rows.size(); ++i) {
    const MotRow& r = gt.rows[i];
    if (r.conf == 0.0)
      ++m.gt_rows_flag_zero;  // the devkit drops flag-0 ("ignore") rows before scoring
    else if (r.frame < first || r.frame > last)
      ++m.gt_rows_out_of_range;
    else
      gt_keep[i] = 1;
  }
  for (std::size_t i = 0; i < result.rows.size(); ++i) {
    const MotRow& r = result.rows[i];
    if (r.frame < first || r.frame > last)
      ++m.result_rows_out_of_range;
    else
      res_keep[i] = 1;
  }
  const FrameIndex gi = index_frames(gt, gt_keep, first, last, world);
  const FrameIndex ri = index_frames(result, res_keep, first, last, world);
  m.gt_boxes = gi.num_rows;
  m.result_boxes = ri.num_rows;
  m.gt_ids = gi.num_ids;
  m.result_ids = ri.num_ids;
  const int num_frames = last >= first ? last - first + 1 : 0;
  if (num_frames > 0) {
    m.first_frame = first;
    m.last_frame = last;
  }

  const auto G = static_cast<std::size_t>(gi.num_ids);
  const auto P = static_cast<std::size_t>(ri.num_ids);
  std::vector<int> prev_match(G, -1);   // result id matched in the previous frame
  std::vector<int> last_match(G, -1);   // result id matched most recently (any earlier frame)
  std::vector<char> present_prev(G, 0); // ground-truth id present in the previous frame
  std::vector<int> gt_frames(G, 0), tracked_frames(G, 0), last_tracked(G, -1);
  // id_overlap(g, p): frames where ground-truth id g and result id p are both present and match.
  Eigen::MatrixXd id_overlap = Eigen::MatrixXd::Zero(gi.num_ids, ri.num_ids);
  std::vector<int> col_of_result(P, -1);
  double distance_sum = 0.0;

  for (int t = 0; t < num_frames; ++t) {
    const auto& grows = gi.rows_by_frame[static_cast<std::size_t>(t)];
    const auto& rrows = ri.rows_by_frame[static_cast<std::size_t>(t)];
    const auto ng = static_cast<Eigen::Index>(grows.size());
    const auto nr = static_cast<Eigen::Index>(rrows.size());
    Eigen::MatrixXd dist(ng, nr);
    for (Eigen::Index i = 0; i < ng; ++i)
      for (Eigen::Index j = 0; j < nr; ++j) {
        dist(i, j) = distance(gt.rows[grows[i]], result.rows[rrows[j]]);
        if (dist(i, j) <= max_distance) id_overlap(gi.dense_id[grows[i]], ri.dense_id[rrows[j]]) += 1.0;
      }
    for (Eigen::Index j = 0; j < nr; ++j) col_of_result[ri.dense_id[rrows[j]]] = static_cast<int>(j);

    // Keep last frame's matches that are still valid, then assign the rest.
    std::vector<int> match_col(static_cast<std::size_t>(ng), -1);
    std::vector<char> col_used(static_cast<std::size_t>(nr), 0);
    for (Eigen::Index i = 0; i < ng; ++i) {
      const int p = prev_match[gi.dense_id[grows[i]]];
      if (p < 0 || col_of_result[p] < 0) continue;
      const int j = col_of_result[p];
      if (dist(i, j) <= max_distance) {
        match_col[i] = j;
        col_used[j] = 1;
      }
    }
    std::vector<Eigen::Index> free_rows, free_cols;
    for (Eigen::Index i = 0; i < ng; ++i)
      if (match_col[i] < 0) free_rows.push_back(i);
    for (Eigen::Index j = 0; j < nr; ++j)
      if (!col_used[j]) free_cols.push_back(j);
    if (!free_rows.empty() && !free_cols.empty()) {
      Eigen::MatrixXd sub(static_cast<Eigen::Index>(free_rows.size()), static_cast<Eigen::Index>(free_cols.size()));
      for (std::size_t a = 0; a < free_rows.size(); ++a)
        for (std::size_t b = 0; b < free_cols.size(); ++b)
          sub(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)) = dist(free_rows[a], free_cols[b]);
      const auto assigned = fusion::assignment::solve_min_cost_assignment(sub, max_distance);
      for (std::size_t a = 0; a < free_rows.size(); ++a)
        if (assigned[a] >= 0) match_col[free_rows[a]] = static_cast<int>(free_cols[assigned[a]]);
    }

    int matched = 0;
    std::vector<int> cur_match(G, -1);
    for (Eigen::Index i = 0; i < ng; ++i) {
      const int g = gi.dense_id[grows[i]];
      ++gt_frames[g];
      const int j = match_col[i];
      if (j < 0) continue;
      const int p = ri.dense_id[rrows[j]];
      // A switch: matched before, to another result id (the devkit also wants the ground-truth id
      // in the previous frame).
      if (last_match[g] >= 0 && last_match[g] != p && (present_prev[g] || !options.devkit_switch_rule))
        ++m.id_switches;
      last_match[g] = p;
      cur_match[g] = p;
      ++matched;
      ++tracked_frames[g];
      if (last_tracked[g] >= 0 && t > last_tracked[g] + 1) ++m.fragmentations;
      last_tracked[g] = t;
      distance_sum += dist(i, j);
    }
    m.matches += matched;
    m.false_positives += static_cast<int>(nr) - matched;
    m.false_negatives += static_cast<int>(ng) - matched;

    prev_match = std::move(cur_match);
    std::fill(present_prev.begin(), present_prev.end(), 0);
    for (int row : grows) present_prev[gi.dense_id[row]] = 1;
    for (Eigen::Index j = 0; j < nr; ++j) col_of_result[ri.dense_id[rrows[j]]] = -1;
  }

  for (std::size_t g = 0; g < G; ++g) {
    const double share = ratio(tracked_frames[g], gt_frames[g]);
    if (share < 0.2)
      ++m.mostly_lost;
    else if (share >= 0.8)
      ++m.mostly_tracked;
    else
      ++m.partially_tracked;
  }

  const double n_gt = m.gt_boxes;
  const double n_res = m.result_boxes;
  m.recall = ratio(m.matches, n_gt);
  m.precision = ratio(m.matches, n_res);
  m.mota = n_gt == 0.0 ? kNaN : 1.0 - (m.false_negatives + m.false_positives + m.id_switches) / n_gt;
  m.motp = m.matches == 0 ? kNaN : world ? distance_sum / m.matches : 1.0 - distance_sum / m.matches;
  m.false_alarms_per_frame = ratio(m.false_positives, num_frames);

  // Identities: the one-to-one id matching with the most co-matched frames. Pairs that never match
  // are left out (cost 0, forbidden by max_cost -0.5): they add nothing to IDTP.
  if (G > 0 && P > 0) {
    const auto assigned = fusion::assignment::solve_min_cost_assignment(-id_overlap, -0.5);
    for (std::size_t g = 0; g < G; ++g)
      if (assigned[g] >= 0) m.idtp += static_cast<int>(id_overlap(static_cast<Eigen::Index>(g), assigned[g]));
  }
  m.idfn = m.gt_boxes - m.idtp;
  m.idfp = m.result_boxes - m.idtp;
  m.idf1 = ratio(2.0 * m.idtp, n_gt + n_res);
  m.idp = ratio(m.idtp, n_res);
  m.idr = ratio(m.idtp, n_gt);
  return m;
}

std::string format_metrics_table(const MotMetrics& m) {
  const bool world = m.mode == MatchMode::world;
  auto pct = [](double v) { return std::isnan(v) ? std::string("-") : fmt::format("{:.1f}", 100.0 * v); };
  std::string s;
  s += fmt::format("{} mode, match at {}; frames {}-{}: {} GT boxes ({} ids), {} result boxes ({} ids)",
                   world ? "world" : "image",
                   world ? fmt::format("distance <= {:g} m", m.threshold) : fmt::format("IoU >= {:g}", m.threshold),
                   m.first_frame, m.last_frame, m.gt_boxes, m.gt_ids, m.result_boxes, m.result_ids);
  if (m.gt_rows_flag_zero > 0) s += fmt::format("; {} GT rows with flag 0 ignored", m.gt_rows_flag_zero);
  if (m.gt_rows_out_of_range + m.result_rows_out_of_range > 0)
    s += fmt::format("; out of range: {} GT, {} result rows", m.gt_rows_out_of_range, m.result_rows_out_of_range);
  s += "\n";
  const std::string motp = std::isnan(m.motp) ? "-" : world ? fmt::format("{:.3f}", m.motp) : pct(m.motp);
  s += fmt::format("{:>6}{:>6}{:>6}{:>6}{:>6}{:>5}{:>4}{:>4}{:>4}{:>7}{:>7}{:>6}{:>6}{:>7}{:>9}\n", "IDF1", "IDP", "IDR",
                   "Rcll", "Prcn", "GT", "MT", "PT", "ML", "FP", "FN", "IDs", "FM", "MOTA", world ? "MOTP[m]" : "MOTP");
  s += fmt::format("{:>6}{:>6}{:>6}{:>6}{:>6}{:>5}{:>4}{:>4}{:>4}{:>7}{:>7}{:>6}{:>6}{:>7}{:>9}\n", pct(m.idf1),
                   pct(m.idp), pct(m.idr), pct(m.recall), pct(m.precision), m.gt_ids, m.mostly_tracked,
                   m.partially_tracked, m.mostly_lost, m.false_positives, m.false_negatives, m.id_switches,
                   m.fragmentations, pct(m.mota), motp);
  return s;
}

nlohmann::json metrics_json(const MotMetrics& m) {
  auto num = [](double v) { return std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v); };
  const bool world = m.mode == MatchMode::world;
  return {{"mode", world ? "world" : "image"},
          {"threshold", m.threshold},
          {"threshold_unit", world ? "m" : "iou"},
          {"first_frame", m.first_frame},
          {"last_frame", m.last_frame},
          {"gt_boxes", m.gt_boxes},
          {"result_boxes", m.result_boxes},
          {"gt_ids", m.gt_ids},
          {"result_ids", m.result_ids},
          {"gt_rows_flag_zero", m.gt_rows_flag_zero},
          {"gt_rows_out_of_range", m.gt_rows_out_of_range},
          {"result_rows_out_of_range", m.result_rows_out_of_range},
          {"matches", m.matches},
          {"false_positives", m.false_positives},
          {"false_negatives", m.false_negatives},
          {"id_switches", m.id_switches},
          {"fragmentations", m.fragmentations},
          {"mostly_tracked", m.mostly_tracked},
          {"partially_tracked", m.partially_tracked},
          {"mostly_lost", m.mostly_lost},
          {"recall", num(m.recall)},
          {"precision", num(m.precision)},
          {"mota", num(m.mota)},
          {"motp", num(m.motp)},
          {"motp_unit", world ? "m" : "iou"},
          {"false_alarms_per_frame", num(m.false_alarms_per_frame)},
          {"idtp", m.idtp},
          {"idfp", m.idfp},
          {"idfn", m.idfn},
          {"idf1", num(m.idf1)},
          {"idp", num(m.idp)},
          {"idr", num(m.idr)}};
}

} // namespace ave::fusion::mot
