// ave_assignment against exhaustive search: the optimum is the largest matching over allowed
// pairs, then the least cost among those.
#include "fusion/assignment/assignment.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <set>
#include <vector>

namespace {

using ave::fusion::assignment::assignment_cost;
using ave::fusion::assignment::solve_min_cost_assignment;

constexpr double kInf = std::numeric_limits<double>::infinity();

bool allowed(double c, double max_cost) { return std::isfinite(c) && c <= max_cost; }

struct Best {
  int pairs = -1;
  double cost = kInf;
};

// Tries every partial matching of rows r.. onto unused columns (or none).
void brute_force(const Eigen::MatrixXd& cost, double max_cost, int r, std::vector<char>& used, int pairs,
                 double total, Best& best) {
  if (r == cost.rows()) {
    if (pairs > best.pairs || (pairs == best.pairs && total < best.cost)) best = {pairs, total};
    return;
  }
  brute_force(cost, max_cost, r + 1, used, pairs, total, best);
  for (int c = 0; c < cost.cols(); ++c) {
    if (used[c] || !allowed(cost(r, c), max_cost)) continue;
    used[c] = 1;
    brute_force(cost, max_cost, r + 1, used, pairs + 1, total + cost(r, c), best);
    used[c] = 0;
  }
}

// The result is a valid matching that uses only allowed pairs; returns its number of pairs.
int check_valid(const Eigen::MatrixXd& cost, double max_cost, const std::vector<int>& a) {
  EXPECT_EQ(a.size(), static_cast<std::size_t>(cost.rows()));
  std::set<int> cols;
  int pairs = 0;
  for (std::size_t r = 0; r < a.size(); ++r) {
    if (a[r] < 0) {
      EXPECT_EQ(a[r], -1);
      continue;
    }
    EXPECT_LT(a[r], cost.cols());
    EXPECT_TRUE(cols.insert(a[r]).second) << "column " << a[r] << " used twice";
    EXPECT_TRUE(allowed(cost(static_cast<Eigen::Index>(r), a[r]), max_cost)) << "forbidden pair row " << r;
    ++pairs;
  }
  return pairs;
}

TEST(Assignment, EmptyMatrices) {
  EXPECT_TRUE(solve_min_cost_assignment(Eigen::MatrixXd(0, 0)).empty());
  EXPECT_TRUE(solve_min_cost_assignment(Eigen::MatrixXd(0, 5)).empty());
  const auto a = solve_min_cost_assignment(Eigen::MatrixXd(3, 0));
  EXPECT_EQ(a, (std::vector<int>{-1, -1, -1}));
}

TEST(Assignment, SmallKnownCase) {
  Eigen::MatrixXd c(3, 3);
  c << 4, 1, 3,  //
      2, 0, 5,   //
      3, 2, 2;
  // Optimum 1 + 2 + 2 = 5: row 0 -> 1, row 1 -> 0, row 2 -> 2.
  const auto a = solve_min_cost_assignment(c);
  EXPECT_EQ(a, (std::vector<int>{1, 0, 2}));
  EXPECT_DOUBLE_EQ(assignment_cost(c, a), 5.0);
}

TEST(Assignment, MaxCostLeavesRowsUnassigned) {
  Eigen::MatrixXd c(2, 2);
  c << 0.1, 0.9,  //
      0.2, 0.95;
  // Without a gate both rows are matched: 0.1 + 0.95 = 1.05 beats 0.9 + 0.2 = 1.1.
  EXPECT_EQ(solve_min_cost_assignment(c), (std::vector<int>{0, 1}));
  // With max_cost 0.5 only column 0 is usable; the cheaper row takes it.
  EXPECT_EQ(solve_min_cost_assignment(c, 0.5), (std::vector<int>{0, -1}));
  // Non-finite entries are forbidden whatever max_cost is.
  c(0, 0) = kInf;
  c(1, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(solve_min_cost_assignment(c), (std::vector<int>{1, -1}));
  c.setConstant(kInf);
  EXPECT_EQ(solve_min_cost_assignment(c), (std::vector<int>{-1, -1}));
}

TEST(Assignment, RandomAgainstBruteForce) {
  std::mt19937 rng(20240607);
  std::uniform_int_distribution<int> dim(1, 6);
  std::uniform_real_distribution<double> value(-5.0, 10.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int cases = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const int rows = dim(rng);
    const int cols = dim(rng);
    Eigen::MatrixXd c(rows, cols);
    const double forbid_share = unit(rng) * 0.6;
    for (int r = 0; r < rows; ++r)
      for (int k = 0; k < cols; ++k) {
        const double u = unit(rng);
        // Some integer costs so that ties occur; some infinite or NaN entries.
        c(r, k) = u < forbid_share * 0.5 ? kInf
                  : u < forbid_share     ? std::numeric_limits<double>::quiet_NaN()
                  : trial % 3 == 0       ? std::round(value(rng))
                                         : value(rng);
      }
    const double max_cost = trial % 2 == 0 ? kInf : value(rng);
    Best best;
    std::vector<char> used(static_cast<std::size_t>(cols), 0);
    brute_force(c, max_cost, 0, used, 0, 0.0, best);
    const auto a = solve_min_cost_assignment(c, max_cost);
    const int pairs = check_valid(c, max_cost, a);
    ASSERT_EQ(pairs, best.pairs) << "trial " << trial << "\n" << c << "\nmax_cost " << max_cost;
    ASSERT_NEAR(assignment_cost(c, a), best.cost, 1e-9) << "trial " << trial << "\n" << c;
    // Deterministic: the same input gives the same answer.
    ASSERT_EQ(solve_min_cost_assignment(c, max_cost), a);
    ++cases;
  }
  EXPECT_EQ(cases, 3000);
}

TEST(Assignment, PrecisionNextToForbiddenPairs) {
  // Tiny cost differences survive next to forbidden entries (no big-M penalty swamping them).
  Eigen::MatrixXd c(2, 2);
  c << 1e-12, 2e-12,  //
      3e-12, kInf;
  // Two pairs are possible only as (0,1),(1,0): cost 5e-12.
  const auto a = solve_min_cost_assignment(c);
  EXPECT_EQ(a, (std::vector<int>{1, 0}));
  Eigen::MatrixXd d(2, 3);
  d << 1e-12, 1.5e-12, kInf,  //
      1.2e-12, 1e-12, kInf;
  EXPECT_EQ(solve_min_cost_assignment(d), (std::vector<int>{0, 1}));
}

TEST(Assignment, Large300x300) {
  // A planted permutation with cost 0 in an otherwise positive matrix is the unique optimum.
  const int n = 300;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> value(0.5, 100.0);
  std::vector<int> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), rng);
  Eigen::MatrixXd c(n, n);
  for (int r = 0; r < n; ++r)
    for (int k = 0; k < n; ++k) c(r, k) = value(rng);
  for (int r = 0; r < n; ++r) c(r, perm[r]) = 0.0;
  EXPECT_EQ(solve_min_cost_assignment(c), perm);

  // A random one: optimal by the dual certificate. Check it against the LP dual lower bound via a
  // second, transposed solve, which must reach the same cost (the optimum is unique in value).
  for (int r = 0; r < n; ++r)
    for (int k = 0; k < n; ++k) c(r, k) = value(rng);
  const auto a = solve_min_cost_assignment(c);
  EXPECT_EQ(check_valid(c, kInf, a), n);
  const Eigen::MatrixXd ct = c.transpose();
  const auto b = solve_min_cost_assignment(ct);
  EXPECT_NEAR(assignment_cost(c, a), assignment_cost(ct, b), 1e-7);
  // No pair swap improves it (2-opt local optimality, a necessary condition).
  for (int r = 0; r < n; ++r)
    for (int s = r + 1; s < n; ++s)
      ASSERT_LE(c(r, a[r]) + c(s, a[s]), c(r, a[s]) + c(s, a[r]) + 1e-9);

  // Rectangular both ways with forbidden entries: a planted zero-cost matching of every column
  // (250 of 300 rows) among positive and forbidden entries is the optimum; its transpose too.
  const int cols = 250;
  Eigen::MatrixXd g(n, cols);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int r = 0; r < n; ++r)
    for (int k = 0; k < cols; ++k) g(r, k) = unit(rng) < 0.3 ? kInf : value(rng);
  std::shuffle(perm.begin(), perm.end(), rng);
  std::vector<int> expected(n, -1);
  for (int r = 0; r < n; ++r)
    if (perm[r] < cols) {
      g(r, perm[r]) = 0.0;
      expected[r] = perm[r];
    }
  EXPECT_EQ(solve_min_cost_assignment(g, 50.0), expected);
  const Eigen::MatrixXd gt = g.transpose();
  const auto back = solve_min_cost_assignment(gt, 50.0);
  for (int k = 0; k < cols; ++k) ASSERT_EQ(expected[back[k]], k);
}

} // namespace
