// Time multiplexing: captures reordered by their phase in the expression's period (docs/science.md §7).
#include "perfuse/capture/time_multiplex.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "perfuse/base/error.h"

namespace perfuse::capture {

namespace {

void check_periods(double capture_period, double expression_period) {
  if (!(std::isfinite(capture_period) && capture_period > 0 && std::isfinite(expression_period) &&
        expression_period > 0)) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("time multiplexing: capture period {} s and expression period {} s must be > 0",
                            capture_period, expression_period));
  }
}

}  // namespace

std::vector<MultiplexedCapture> time_multiplex_order(int count, double capture_period,
                                                     double expression_period) {
  check_periods(capture_period, expression_period);
  if (count < 1)
    throw Error(ErrorCode::kInvalidArgument, fmt::format("time multiplexing: {} captures", count));
  std::vector<MultiplexedCapture> order;
  for (int i = 0; i < count; ++i) {
    double phase = std::fmod(i * capture_period, expression_period);
    // A phase within rounding of T is phase 0 of the next period.
    if (expression_period - phase < 1e-9 * expression_period) phase = 0;
    order.push_back({i, phase});
  }
  std::stable_sort(order.begin(), order.end(), [](const MultiplexedCapture& a, const MultiplexedCapture& b) {
    return a.phase < b.phase;
  });
  return order;
}

double time_multiplex_step(double capture_period, double expression_period) {
  check_periods(capture_period, expression_period);
  return std::abs(capture_period - std::round(capture_period / expression_period) * expression_period);
}

}  // namespace perfuse::capture
