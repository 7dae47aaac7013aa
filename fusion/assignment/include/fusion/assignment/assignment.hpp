#pragma once
// Minimum-cost rectangular assignment with forbidden pairs.
#include <Eigen/Core>

#include <limits>
#include <vector>

namespace ave::fusion::assignment {

// Assigns rows of `cost` to columns, each column to at most one row, and returns for each row its
// column or -1.
//
// A pair (r, c) is allowed when cost(r, c) is finite and cost(r, c) <= max_cost; a forbidden pair
// is never returned. Among the allowed pairs the result is, first, a matching with the largest
// number of pairs and, second, among those, one of least total cost. This is what the
// MOTChallenge devkit and scipy's linear_sum_assignment do with gated (infinite) entries: a row
// stays unassigned only when no allowed column is left for it without costing another row its
// match.
//
// Forbidden pairs are kept in the matrix but cost one unit of a separate "forbidden count" that is
// compared before the real cost (a lexicographic cost), instead of a large finite penalty that
// would swamp the real costs' precision; the optimum therefore uses as few forbidden pairs as
// possible, and those are reported as -1.
//
// O(n^2 m) for n = min(rows, cols), m = max(rows, cols): shortest augmenting paths with
// potentials (Hungarian / Jonker-Volgenant). Deterministic: ties are broken by row and column order.
std::vector<int> solve_min_cost_assignment(const Eigen::MatrixXd& cost,
                                           double max_cost = std::numeric_limits<double>::infinity());

// The total cost of an assignment as returned above (sum of cost(r, a[r]) over assigned rows).
double assignment_cost(const Eigen::MatrixXd& cost, const std::vector<int>& assignment);

} // namespace ave::fusion::assignment
