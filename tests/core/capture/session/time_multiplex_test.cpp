// Time multiplexing recovers a known periodic signal on the fine Δ grid (docs/science.md §7: 22 captures, Δ =
// 0.5 s).
#include "perfuse/capture/time_multiplex.h"

#include <gtest/gtest.h>

#include <cmath>

#include "perfuse/base/error.h"

namespace perfuse::capture {
namespace {

double signal(double t, double period) {
  const double a = 2 * 3.14159265358979323846 * t / period;
  return std::sin(a) + 0.4 * std::cos(3 * a) + 0.2 * std::sin(7 * a);
}

void expect_reconstruction(int count, double capture_period, double expression_period, double delta) {
  std::vector<double> captured;
  for (int i = 0; i < count; ++i)
    captured.push_back(signal(i * capture_period, expression_period));
  const auto order = time_multiplex_order(count, capture_period, expression_period);
  EXPECT_NEAR(time_multiplex_step(capture_period, expression_period), delta, 1e-12);
  ASSERT_EQ(order.size(), std::size_t(count));
  for (int k = 0; k < count; ++k) {
    // The k-th reordered capture is the signal at k Δ, sampled on a grid 1 / Δ finer than the captures.
    EXPECT_NEAR(order[k].phase, k * delta, 1e-9);
    EXPECT_NEAR(captured[order[k].capture], signal(k * delta, expression_period), 1e-9);
  }
}

TEST(TimeMultiplex, ThesisSettings) {
  expect_reconstruction(22, 11.5, 11.0, 0.5);            // P = T + Δ: phases advance by Δ
  expect_reconstruction(44, 10.75, 11.0, 0.25);          // P = T − Δ: phases step back by Δ
  expect_reconstruction(20, 2 * 5.0 + 0.25, 5.0, 0.25);  // P = 2T + Δ
}

TEST(TimeMultiplex, RejectsBadPeriods) {
  EXPECT_THROW(time_multiplex_order(10, 0.0, 1.0), Error);
  EXPECT_THROW(time_multiplex_order(0, 1.0, 1.0), Error);
  EXPECT_THROW(time_multiplex_step(1.0, -1.0), Error);
}

}  // namespace
}  // namespace perfuse::capture
