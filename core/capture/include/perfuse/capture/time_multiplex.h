// perfuse/capture/time_multiplex.h — reordering out-of-phase captures into one period (docs/science.md §7,
// thesis §3.7).
//
// A subject repeats an expression with period T while the rig captures every P seconds, P slightly off a
// multiple of T. Capture i, taken at t_i = i P, shows the expression at phase φ_i = t_i mod T; sorted by
// phase the captures sample one period every Δ = |P − m T| (m the nearest whole number of periods), far
// finer than P (the thesis: Δ = 0.5 s and 0.25 s, 22 and 44 captures).
#pragma once

#include <vector>

namespace perfuse::capture {

struct MultiplexedCapture {
  int capture = 0;   // index i of the capture
  double phase = 0;  // φ_i in seconds, [0, T)
};

// The captures in phase order (ties by capture index). Throws Error(kInvalidArgument) unless count >= 1
// and both periods are positive and finite.
std::vector<MultiplexedCapture> time_multiplex_order(int count, double capture_period,
                                                     double expression_period);

// Δ = |P − m T| with m = round(P / T): the spacing of the reordered samples.
double time_multiplex_step(double capture_period, double expression_period);

}  // namespace perfuse::capture
