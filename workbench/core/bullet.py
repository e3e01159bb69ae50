"""PyBullet, imported once with its build-time banner kept off the user's terminal.

The pybullet C extension prints "pybullet build time: <date>" on the process's stderr file descriptor when it
is imported, once in every process (so once more for each collection worker). Python-level redirection
(`contextlib.redirect_stderr`) does not reach a C `printf`, so the import runs with file descriptors 1 and 2
pointed at the null device and restored right after. Every module of the package imports PyBullet through
here: `from workbench.core.bullet import pybullet as p`.
"""

from __future__ import annotations

import ctypes
import os
import sys


def _flush_c_stdio() -> None:
    """Flush the C library's stdio buffers, so nothing printed during the import leaks out after it."""
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # no C library handle on this platform: nothing buffered to lose
        pass


def _import_quietly():
    """Import pybullet with the C-level stdout and stderr silenced; return the module."""
    if "pybullet" in sys.modules:  # already imported (and its banner already printed) in this process
        return sys.modules["pybullet"]
    for stream in (sys.stdout, sys.stderr):
        if stream is not None:
            stream.flush()
    try:
        saved = (os.dup(1), os.dup(2))
    except OSError:  # a process without fds 1/2 (a detached daemon): there is no terminal to keep quiet
        import pybullet

        return pybullet
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        import pybullet
    finally:
        _flush_c_stdio()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)
    return pybullet


pybullet = _import_quietly()

__all__ = ["pybullet"]
