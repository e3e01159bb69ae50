"""`workbench demonstrate`: collect stable-grasp demonstrations and fit the GMM."""

from workbench.protocol.demonstrate import configure_demonstrate as configure, run_demonstrate as run

__all__ = ["configure", "run"]
