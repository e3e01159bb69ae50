"""Transcendental functions that give the same bits on every x86-64 CPU.

numpy dispatches its float64 exp, log, sin, cos, arctan2 and others at run time to AVX-512 kernels where the CPU
has them (`numpy.show_runtime()`, "X86_V4"); those round the last bit differently from the C library's, which
numpy uses elsewhere. A trial amplifies last bits through its contact dynamics: on an AVX-512 machine a committed
stable-grasp demonstration (the apple, data/stable_grasp/demonstrations.csv row 0) ended with d 0.41 mm from its
recorded value, and with numpy's AVX-512 kernels switched off (NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL") bit
for bit on it. The simulation's path therefore takes these from Python's `math` (the C library), element by
element: same seed, same bits, whatever the CPU. A Python loop per element: for the trial's small arrays and
the taxel blur matrix, built once per process.
"""

from __future__ import annotations

import math

import numpy as np


def _elementwise(f, a) -> np.ndarray:
    x = np.asarray(a, dtype=float)
    return np.fromiter((f(v) for v in x.ravel().tolist()), dtype=float, count=x.size).reshape(x.shape)


def exp(a) -> np.ndarray:
    """e ** a, elementwise, with the C library's exp."""
    return _elementwise(math.exp, a)


def log(a) -> np.ndarray:
    """Natural logarithm, elementwise, with the C library's log (a > 0)."""
    return _elementwise(math.log, a)
