"""tactile workbench: simulated iCub in-hand haptic object recognition."""

import os as _os
import sys as _sys

#: The package version (pyproject.toml reads it from here; `workbench --version` prints it).
__version__ = "0.1.0"

#: OpenBLAS's kernels pinned on every x86-64 CPU with AVX2 and FMA (`_pin_blas_kernels`).
BLAS_CORETYPE = "Haswell"


def _pin_blas_kernels() -> None:
    """Have OpenBLAS (numpy's and scipy's BLAS) use its AVX2 kernels on every CPU that has AVX2 and FMA.

    OpenBLAS picks its kernels for the CPU when it loads, and on an AVX-512 CPU its kernels for the trial's small
    products (3 x 3 rotations, 12-taxel sums) round last bits otherwise than its AVX2 ones; a trial's contact
    dynamics grow those bits into another trial (collection seed 0, the duck's stabilized trial 19: held with the
    AVX2 kernels, dropped in the squeeze with the AVX-512 ones). With one set of kernels, and numpy's
    transcendental functions taken from the C library (`workbench.core.libm`), a seed gives the same bits on any such
    CPU (README, "Same seed, same bits"). OpenBLAS reads OPENBLAS_CORETYPE only as it loads: this runs before
    workbench imports numpy, does nothing if numpy is already imported or the variable is set, and is inherited by
    worker processes. Other CPUs (no AVX2, not x86) keep OpenBLAS's own choice.
    """
    if "numpy" in _sys.modules or "OPENBLAS_CORETYPE" in _os.environ:
        return
    if _pins_blas_kernels():
        _os.environ["OPENBLAS_CORETYPE"] = BLAS_CORETYPE


def _pins_blas_kernels() -> bool:
    """Whether this CPU is one whose OpenBLAS kernels are pinned: x86-64 with AVX2 and FMA (/proc/cpuinfo's flags)."""
    try:
        with open("/proc/cpuinfo") as f:
            flags = next((line.split(":", 1)[1].split() for line in f if line.startswith("flags")), [])
    except OSError:
        return False
    return "avx2" in flags and "fma" in flags


_pin_blas_kernels()

from workbench import _compat as _compat  # noqa: E402  (the old flat module names, for one release)

_compat.install()
