// perfuse/capture/spring_interpolation.h — fill unknown values on a grid by springs between grid
// neighbours (docs/science.md §2.1, uneven illumination): minimise Σ over 4-neighbour pairs (V_a − V_b)² with
// the known values held fixed, a sparse linear least-squares problem (the graph Laplacian on the unknowns).
#pragma once

#include <vector>

namespace perfuse::capture {

// values, known: rows · columns, row by row. Returns every value: known ones unchanged, unknown ones the
// spring solution. Unknowns are harmonic (each the mean of its neighbours), so a linear field is
// reproduced exactly wherever the boundary of the unknown region is known. Throws
// Error(kInvalidArgument) for mismatched sizes or when no value is known.
std::vector<double> spring_interpolation(int rows, int columns, const std::vector<double>& values,
                                         const std::vector<bool>& known);

}  // namespace perfuse::capture
