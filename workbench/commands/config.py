"""`workbench config`: print the trial settings as TOML."""

from workbench.protocol.settings import configure_config as configure, run_config as run

__all__ = ["configure", "run"]
