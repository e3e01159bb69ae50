"""The CPU-independent transcendental functions against the C library, element by element."""

import math

import numpy as np

from workbench import libm


def test_exp_and_log_are_the_c_librarys_element_by_element_and_keep_the_shape():
    x = np.linspace(-30.0, 3.0, 77).reshape(7, 11)
    e = libm.exp(x)
    assert e.shape == (7, 11)
    assert [v for v in e.ravel()] == [math.exp(v) for v in x.ravel()]
    y = np.linspace(1e-6, 40.0, 31)
    assert [v for v in libm.log(y)] == [math.log(v) for v in y]
    assert libm.exp(0.0).shape == () and float(libm.exp(0.0)) == 1.0
