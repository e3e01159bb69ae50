"""`workbench reproduce`: collect and evaluate the whole paper."""

from workbench.learning.reproduce import configure_reproduce as configure, run_reproduce as run

__all__ = ["configure", "run"]
