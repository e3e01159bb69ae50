"""`workbench analyze`: measure the mechanism."""

from workbench.learning.analysis import configure_analyze as configure, run_analyze as run

__all__ = ["configure", "run"]
