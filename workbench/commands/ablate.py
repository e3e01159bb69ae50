"""`workbench ablate`: the ablations."""

from workbench.learning.ablate import configure_ablate as configure, run_ablate as run

__all__ = ["configure", "run"]
