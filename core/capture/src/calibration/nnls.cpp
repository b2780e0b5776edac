// Lawson–Hanson non-negative least squares (Lawson & Hanson 1974, algorithm NNLS, ch. 23).
#include "perfuse/capture/nnls.h"

#include <limits>
#include <vector>

#include <fmt/format.h>

#include "perfuse/base/error.h"

namespace perfuse::capture {

namespace {

// Least squares on the passive columns only; zero elsewhere.
Eigen::VectorXd passive_solution(const Eigen::MatrixXd& A, const Eigen::VectorXd& b,
                                 const std::vector<bool>& passive) {
  std::vector<int> columns;
  for (int j = 0; j < static_cast<int>(passive.size()); ++j)
    if (passive[j]) columns.push_back(j);
  Eigen::MatrixXd sub(A.rows(), columns.size());
  for (std::size_t k = 0; k < columns.size(); ++k)
    sub.col(k) = A.col(columns[k]);
  const Eigen::VectorXd z_passive = sub.colPivHouseholderQr().solve(b);
  Eigen::VectorXd z = Eigen::VectorXd::Zero(A.cols());
  for (std::size_t k = 0; k < columns.size(); ++k)
    z[columns[k]] = z_passive[k];
  return z;
}

}  // namespace

Eigen::VectorXd nnls(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, int max_iterations) {
  if (A.rows() != b.size())
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("nnls: A has {} rows but b has {} entries", A.rows(), b.size()));
  if (!A.allFinite() || !b.allFinite())
    throw Error(ErrorCode::kInvalidArgument, "nnls: A and b must be finite");
  const int n = static_cast<int>(A.cols());
  if (max_iterations <= 0) max_iterations = 3 * n + 10;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  std::vector<bool> passive(n, false);
  const double tolerance = 10 * std::numeric_limits<double>::epsilon() * A.norm() * std::max(1.0, b.norm());
  for (int iteration = 0; iteration < max_iterations; ++iteration) {
    // Dual vector; the most positive entry among active variables enters the passive set.
    const Eigen::VectorXd w = A.transpose() * (b - A * x);
    int entering = -1;
    double best = tolerance;
    for (int j = 0; j < n; ++j)
      if (!passive[j] && w[j] > best) best = w[j], entering = j;
    if (entering < 0) break;  // Karush–Kuhn–Tucker conditions hold
    passive[entering] = true;
    // Inner loop: step towards the passive-set solution until it is feasible.
    for (int inner = 0; inner <= n; ++inner) {
      const Eigen::VectorXd z = passive_solution(A, b, passive);
      bool feasible = true;
      for (int j = 0; j < n; ++j)
        if (passive[j] && z[j] <= 0) feasible = false;
      if (feasible) {
        x = z;
        break;
      }
      double alpha = 1.0;
      for (int j = 0; j < n; ++j)
        if (passive[j] && z[j] <= 0) alpha = std::min(alpha, x[j] / (x[j] - z[j]));
      x += alpha * (z - x);
      for (int j = 0; j < n; ++j)
        if (passive[j] && x[j] <= tolerance) passive[j] = false, x[j] = 0;
    }
  }
  return x;
}

}  // namespace perfuse::capture
