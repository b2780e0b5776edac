// NNLS (Lawson–Hanson) against exhaustive enumeration of active sets on small problems.
#include "perfuse/capture/nnls.h"

#include <gtest/gtest.h>

#include "perfuse/base/error.h"

#include <limits>
#include <random>

namespace perfuse::capture {
namespace {

// The exact NNLS minimiser by brute force: for every subset of free variables, the unconstrained least
// squares on it; keep the feasible one with the smallest residual.
Eigen::VectorXd brute_force_nnls(const Eigen::MatrixXd& A, const Eigen::VectorXd& b) {
  const int n = static_cast<int>(A.cols());
  Eigen::VectorXd best = Eigen::VectorXd::Zero(n);
  double best_residual = (b).squaredNorm();
  for (int mask = 1; mask < (1 << n); ++mask) {
    std::vector<int> columns;
    for (int j = 0; j < n; ++j)
      if (mask & (1 << j)) columns.push_back(j);
    Eigen::MatrixXd sub(A.rows(), columns.size());
    for (std::size_t k = 0; k < columns.size(); ++k)
      sub.col(k) = A.col(columns[k]);
    const Eigen::VectorXd z = sub.colPivHouseholderQr().solve(b);
    if ((z.array() < 0).any()) continue;
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    for (std::size_t k = 0; k < columns.size(); ++k)
      x[columns[k]] = z[k];
    const double residual = (A * x - b).squaredNorm();
    if (residual < best_residual) best_residual = residual, best = x;
  }
  return best;
}

TEST(Nnls, MatchesBruteForceOnSmallProblems) {
  std::mt19937 random(7);
  std::normal_distribution<double> normal(0, 1);
  int constrained = 0;
  for (int trial = 0; trial < 40; ++trial) {
    Eigen::MatrixXd A(7, 4);
    Eigen::VectorXd b(7);
    for (int i = 0; i < 7; ++i) {
      b[i] = normal(random);
      for (int j = 0; j < 4; ++j)
        A(i, j) = normal(random);
    }
    const Eigen::VectorXd x = nnls(A, b);
    const Eigen::VectorXd expected = brute_force_nnls(A, b);
    EXPECT_TRUE((x.array() >= 0).all());
    EXPECT_LT((x - expected).norm(), 1e-9) << "trial " << trial;
    constrained += (expected.array() == 0).any();
  }
  EXPECT_GT(constrained, 10);  // the bound was active in many trials, so they test the constraint
}

TEST(Nnls, UnconstrainedSolutionWhenPositive) {
  Eigen::MatrixXd A(3, 2);
  A << 1, 0, 0, 1, 1, 1;
  const Eigen::Vector2d truth(2, 3);
  const Eigen::VectorXd x = nnls(A, A * truth);
  EXPECT_NEAR(x[0], 2, 1e-12);
  EXPECT_NEAR(x[1], 3, 1e-12);
}

TEST(Nnls, RejectsMismatchedSizes) {
  EXPECT_THROW(nnls(Eigen::MatrixXd::Ones(3, 2), Eigen::VectorXd::Ones(4)), perfuse::Error);
}

}  // namespace
}  // namespace perfuse::capture
