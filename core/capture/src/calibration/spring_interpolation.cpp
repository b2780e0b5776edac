// Spring interpolation over a grid (docs/science.md §2.1): Laplacian system on the unknowns, sparse Cholesky.
#include "perfuse/capture/spring_interpolation.h"

#include <fmt/format.h>

#include <Eigen/Sparse>

#include "perfuse/base/error.h"

namespace perfuse::capture {

std::vector<double> spring_interpolation(int rows, int columns, const std::vector<double>& values,
                                         const std::vector<bool>& known) {
  const int count = rows * columns;
  if (rows < 1 || columns < 1 || static_cast<int>(values.size()) != count ||
      static_cast<int>(known.size()) != count)
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("spring_interpolation: expected {} x {} values and known flags, got {} and {}",
                            rows, columns, values.size(), known.size()));
  std::vector<int> unknown_index(count, -1);
  int unknowns = 0, knowns = 0;
  for (int i = 0; i < count; ++i)
    (known[i] ? ++knowns : (unknown_index[i] = unknowns++, 0));
  if (knowns == 0)
    throw Error(ErrorCode::kInvalidArgument, "spring_interpolation: no known value (expected at least one)");
  std::vector<double> result = values;
  if (unknowns == 0) return result;
  // Normal equations of Σ (V_a − V_b)²: for each unknown a, Σ_b (V_a − V_b) = 0.
  std::vector<Eigen::Triplet<double>> triplets;
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(unknowns);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < columns; ++c) {
      const int a = r * columns + c;
      if (known[a]) continue;
      const int row = unknown_index[a];
      const int neighbours[4][2] = {{r - 1, c}, {r + 1, c}, {r, c - 1}, {r, c + 1}};
      for (const auto& n : neighbours) {
        if (n[0] < 0 || n[0] >= rows || n[1] < 0 || n[1] >= columns) continue;
        const int b = n[0] * columns + n[1];
        triplets.emplace_back(row, row, 1.0);
        if (known[b])
          rhs[row] += values[b];
        else
          triplets.emplace_back(row, unknown_index[b], -1.0);
      }
    }
  Eigen::SparseMatrix<double> L(unknowns, unknowns);
  L.setFromTriplets(triplets.begin(), triplets.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(L);
  if (solver.info() != Eigen::Success)
    throw Error(ErrorCode::kInvalidArgument,
                "spring_interpolation: some unknown patches are not connected to any known one");
  const Eigen::VectorXd solution = solver.solve(rhs);
  for (int i = 0; i < count; ++i)
    if (!known[i]) result[i] = solution[unknown_index[i]];
  return result;
}

}  // namespace perfuse::capture
