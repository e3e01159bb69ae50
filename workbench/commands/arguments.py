"""Argument helpers that several commands share."""

from __future__ import annotations

import argparse

from workbench.core import paths

__all__ = ["add_catalog_argument"]


def add_catalog_argument(parser: argparse.ArgumentParser) -> None:
    """The `--catalog DIR` option shared by every command that takes objects (`workbench.objects.open_catalog`)."""
    parser.add_argument("--catalog", default=None, metavar="DIR",
                        help="a user catalog (folder with catalog.json, or the file) extending the built-in "
                             f"objects of {paths.CATALOG}")
