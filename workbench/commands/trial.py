"""`workbench trial`: run one exploratory trial and print its summary."""

from workbench.protocol.trial import configure_trial as configure, run_trial_command as run

__all__ = ["configure", "run"]
