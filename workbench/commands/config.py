"""`workbench config`: print the trial settings (the defaults, or a file's merged over them) as TOML
(`workbench.protocol.settings`)."""

from __future__ import annotations

import argparse

__all__ = ["configure", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    """Options of `workbench config`."""
    parser.add_argument("--config", default=None, metavar="FILE.toml",
                        help="print this file's settings merged over the defaults (checks the file)")
    parser.add_argument("--no-comments", action="store_true", help="values only")


def run(args: argparse.Namespace) -> int:
    """Print the trial settings (the defaults, or a file's) as TOML."""
    from workbench.protocol.config import TrialConfig
    from workbench.protocol.settings import load, to_toml

    config = load(args.config) if args.config else TrialConfig()
    print(to_toml(config, comments=not args.no_comments), end="")
    return 0
