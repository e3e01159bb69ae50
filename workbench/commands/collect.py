"""`workbench collect`: collect a dataset of trials."""

from workbench.data.dataset import configure_collect as configure, run_collect as run

__all__ = ["configure", "run"]
