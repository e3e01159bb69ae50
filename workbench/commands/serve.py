"""`workbench serve`: start the viser web UI."""

from workbench.web.app import configure_serve as configure, run_serve as run

__all__ = ["configure", "run"]
