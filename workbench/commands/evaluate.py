"""`workbench evaluate`: run the recognition experiments on a dataset."""

from workbench.learning.experiments import configure_evaluate as configure, run_evaluate as run

__all__ = ["configure", "run"]
