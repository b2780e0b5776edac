"""What the numpy-backend tests share: the native backend as the expectation, and the one tolerance.

numpy == native means, for every compared array: max |numpy − native| <= 1e-6 · max |native| + 1e-12,
i.e. 1e-6 relative to the largest magnitude of the native result, with an absolute floor of 1e-12 for
results that are zero up to round-off (a rigid motion's divergence). The two compute the same formulas
in different precisions (the core in float32 with fused multiply-adds, numpy in float64), so what they
may differ by is rounding.
"""

import os

import numpy as np
import pytest

import perfuse
from perfuse import _numpy

RELATIVE, ABSOLUTE = 1e-6, 1e-12
CLI = os.environ.get("PERFUSE_CLI", "build/bin/perfuse")

needs_native = pytest.mark.skipif(not perfuse.backend().startswith("native"),
                                  reason=f"the native library is the expectation; perfuse.backend() is "
                                         f"{perfuse.backend()}")


def assert_equal_within_rounding(numpy_value, native_value, what):
    numpy_value, native_value = np.asarray(numpy_value, np.float64), np.asarray(native_value, np.float64)
    assert numpy_value.shape == native_value.shape, f"{what}: shape {numpy_value.shape} != {native_value.shape}"
    assert np.isfinite(native_value).all() and np.isfinite(numpy_value).all(), f"{what}: not finite"
    difference = float(np.abs(numpy_value - native_value).max(initial=0.0))
    scale = float(np.abs(native_value).max(initial=0.0))
    assert difference <= RELATIVE * scale + ABSOLUTE, \
        f"{what}: max |numpy - native| = {difference:.3g}, {difference / max(scale, 1e-300):.3g} of max |native| = {scale:.3g}"
    return difference / max(scale, 1e-300)


def bits(array):
    """An array's float32 bit patterns, for bit-exact comparisons (NaN included)."""
    return np.ascontiguousarray(array, dtype=np.float32).view(np.uint32)


__all__ = ["ABSOLUTE", "CLI", "RELATIVE", "assert_equal_within_rounding", "bits", "needs_native", "_numpy"]
