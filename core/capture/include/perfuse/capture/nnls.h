// perfuse/capture/nnls.h — non-negative least squares: x = argmin ‖A x − b‖² subject to x ≥ 0.
//
// Lawson & Hanson's active-set algorithm (Solving Least Squares Problems, 1974, ch. 23), with each
// passive-set subproblem solved by a column-pivoting QR. Used by the Finlayson–Hubel solver (docs/science.md
// §2.1, Eq 3.10) for each channel's curve. Header uses Eigen: link Eigen3::Eigen to include it.
#pragma once

#include <Eigen/Dense>

namespace perfuse::capture {

// A: m × n, b: m. Returns x: n, x ≥ 0. Stops after `max_iterations` outer iterations (0: 3 n), which
// Lawson–Hanson converges well within. Throws Error(kInvalidArgument) when the sizes disagree or a value
// is not finite.
Eigen::VectorXd nnls(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, int max_iterations = 0);

}  // namespace perfuse::capture
