"""The same bits on every CPU: the C library's transcendental functions element by element, and OpenBLAS's kernels
pinned when workbench is imported before numpy."""

import math
import os
import subprocess
import sys

import numpy as np
import pytest

import workbench
from workbench.core import libm


def test_exp_and_log_are_the_c_librarys_element_by_element_and_keep_the_shape():
    x = np.linspace(-30.0, 3.0, 77).reshape(7, 11)
    e = libm.exp(x)
    assert e.shape == (7, 11)
    assert [v for v in e.ravel()] == [math.exp(v) for v in x.ravel()]
    y = np.linspace(1e-6, 40.0, 31)
    assert [v for v in libm.log(y)] == [math.log(v) for v in y]
    assert libm.exp(0.0).shape == () and float(libm.exp(0.0)) == 1.0


@pytest.mark.slow
@pytest.mark.skipif(not workbench._pins_blas_kernels(), reason="OpenBLAS's kernels are pinned only on x86-64 CPUs with AVX2 and FMA")
def test_importing_workbench_before_numpy_pins_openblas_kernels_and_after_it_does_not():
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"}
    probe = ("import sys, os; {imports}; from workbench.data.provenance import blas_kernels; "
             "print(os.environ.get('OPENBLAS_CORETYPE'), blas_kernels())")
    first = subprocess.run([sys.executable, "-c", probe.format(imports="import workbench, numpy")], env=env,
                           capture_output=True, text=True, check=True).stdout.split()
    assert first == [workbench.BLAS_CORETYPE, workbench.BLAS_CORETYPE]
    late = subprocess.run([sys.executable, "-c", probe.format(imports="import numpy, workbench")], env=env,
                          capture_output=True, text=True, check=True).stdout.split()
    assert late[0] == "None"  # numpy was loaded first: its BLAS keeps the CPU's own kernels
    # and the test session itself runs pinned (conftest imports workbench first)
    from workbench.data.provenance import blas_kernels
    assert blas_kernels() == workbench.BLAS_CORETYPE
