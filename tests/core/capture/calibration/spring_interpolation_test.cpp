// Spring interpolation: exact on a linear field whose boundary is known; a second method (Gauss–Seidel
// relaxation of the mean-of-neighbours condition) agrees elsewhere.
#include "perfuse/capture/spring_interpolation.h"

#include <gtest/gtest.h>

#include <cmath>

#include "perfuse/base/error.h"

namespace perfuse::capture {
namespace {

TEST(SpringInterpolation, ExactOnALinearFieldWithKnownBoundary) {
  const int rows = 5, columns = 7;
  std::vector<double> values(rows * columns, 0.0), truth(rows * columns);
  std::vector<bool> known(rows * columns, false);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < columns; ++c) {
      const int i = r * columns + c;
      truth[i] = 2 + 0.5 * r - 0.3 * c;
      known[i] = r == 0 || c == 0 || r == rows - 1 || c == columns - 1;
      if (known[i]) values[i] = truth[i];
    }
  const std::vector<double> filled = spring_interpolation(rows, columns, values, known);
  for (int i = 0; i < rows * columns; ++i)
    EXPECT_NEAR(filled[i], truth[i], 1e-12) << i;
}

TEST(SpringInterpolation, AgreesWithRelaxation) {
  // ColorChecker-like: 4 × 6, only the bottom row and one patch above known.
  const int rows = 4, columns = 6;
  std::vector<double> values(rows * columns, 0.0);
  std::vector<bool> known(rows * columns, false);
  for (int c = 0; c < columns; ++c)
    known[3 * columns + c] = true, values[3 * columns + c] = 1 + 0.1 * c * c;
  known[8] = true, values[8] = 0.5;
  const std::vector<double> filled = spring_interpolation(rows, columns, values, known);
  std::vector<double> relaxed = values;
  for (int sweep = 0; sweep < 20000; ++sweep)
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < columns; ++c) {
        if (known[r * columns + c]) continue;
        double sum = 0;
        int count = 0;
        for (auto [dr, dc] : {std::pair{-1, 0}, {1, 0}, {0, -1}, {0, 1}}) {
          if (r + dr < 0 || r + dr >= rows || c + dc < 0 || c + dc >= columns) continue;
          sum += relaxed[(r + dr) * columns + c + dc], ++count;
        }
        relaxed[r * columns + c] = sum / count;
      }
  for (int i = 0; i < rows * columns; ++i)
    EXPECT_NEAR(filled[i], relaxed[i], 1e-9) << i;
}

TEST(SpringInterpolation, RejectsNoKnownValues) {
  EXPECT_THROW(spring_interpolation(2, 2, {0, 0, 0, 0}, {false, false, false, false}), perfuse::Error);
}

}  // namespace
}  // namespace perfuse::capture
