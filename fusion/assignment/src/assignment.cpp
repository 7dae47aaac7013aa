#include "fusion/assignment/assignment.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace ave::fusion::assignment {
namespace {

// A cost in the ordered group Z x R, compared lexicographically: `forbidden` counts forbidden pairs
// (whole numbers, exact in double), `value` sums the real costs of allowed pairs. The Hungarian
// method only adds, subtracts and compares costs, so it stays exact in the forbidden part.
struct LexCost {
  double forbidden = 0.0;
  double value = 0.0;
};

LexCost operator+(LexCost a, LexCost b) { return {a.forbidden + b.forbidden, a.value + b.value}; }
LexCost operator-(LexCost a, LexCost b) { return {a.forbidden - b.forbidden, a.value - b.value}; }
bool operator<(LexCost a, LexCost b) {
  return a.forbidden < b.forbidden || (a.forbidden == b.forbidden && a.value < b.value);
}

const LexCost kInfinite{std::numeric_limits<double>::infinity(), 0.0};

// Rows <= columns. Returns for each row its column (every row gets one; forbidden ones included).
std::vector<int> hungarian(const std::vector<std::vector<LexCost>>& a, int n, int m) {
  // 1-based potentials and column owners, as in the classic formulation: p[j] is the row owning
  // column j (0: none), column 0 is the virtual start of each augmenting path.
  std::vector<LexCost> u(static_cast<std::size_t>(n) + 1), v(static_cast<std::size_t>(m) + 1);
  std::vector<int> p(static_cast<std::size_t>(m) + 1, 0), way(static_cast<std::size_t>(m) + 1, 0);
  std::vector<LexCost> minv(static_cast<std::size_t>(m) + 1);
  std::vector<char> used(static_cast<std::size_t>(m) + 1);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::fill(minv.begin(), minv.end(), kInfinite);
    std::fill(used.begin(), used.end(), 0);
    do {
      used[j0] = 1;
      const int i0 = p[j0];
      LexCost delta = kInfinite;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const LexCost cur = a[i0 - 1][j - 1] - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (used[j]) {
          u[p[j]] = u[p[j]] + delta;
          v[j] = v[j] - delta;
        } else {
          minv[j] = minv[j] - delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  std::vector<int> row_to_col(static_cast<std::size_t>(n), -1);
  for (int j = 1; j <= m; ++j)
    if (p[j] != 0) row_to_col[p[j] - 1] = j - 1;
  return row_to_col;
}

} // namespace

std::vector<int> solve_min_cost_assignment(const Eigen::MatrixXd& cost, double max_cost) {
  const int rows = static_cast<int>(cost.rows());
  const int cols = static_cast<int>(cost.cols());
  std::vector<int> result(static_cast<std::size_t>(rows), -1);
  if (rows == 0 || cols == 0) return result;

  // The classic method wants rows <= columns; solve the transpose otherwise.
  const bool transposed = rows > cols;
  const int n = transposed ? cols : rows;
  const int m = transposed ? rows : cols;
  auto allowed = [max_cost](double c) { return std::isfinite(c) && c <= max_cost; };
  std::vector<std::vector<LexCost>> a(static_cast<std::size_t>(n), std::vector<LexCost>(static_cast<std::size_t>(m)));
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < m; ++j) {
      const double c = transposed ? cost(j, i) : cost(i, j);
      a[i][j] = allowed(c) ? LexCost{0.0, c} : LexCost{1.0, 0.0};
    }
  }
  const std::vector<int> match = hungarian(a, n, m);
  for (int i = 0; i < n; ++i) {
    const int j = match[i];
    if (j < 0 || a[i][j].forbidden != 0.0) continue;
    if (transposed)
      result[j] = i;
    else
      result[i] = j;
  }
  return result;
}

double assignment_cost(const Eigen::MatrixXd& cost, const std::vector<int>& assignment) {
  double total = 0.0;
  for (std::size_t r = 0; r < assignment.size(); ++r)
    if (assignment[r] >= 0) total += cost(static_cast<Eigen::Index>(r), assignment[r]);
  return total;
}

} // namespace ave::fusion::assignment
