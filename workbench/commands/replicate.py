"""`workbench replicate`: the stabilized-versus-benchmark comparison over independent collections
(`workbench.learning.replicate`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from workbench.core.seeds import REPLICATE_SEED_BASE

__all__ = ["configure", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of `workbench replicate`."""
    from workbench.commands.arguments import add_catalog_argument
    from workbench.protocol.settings import add_config_argument

    parser.add_argument("--collections", type=int, default=5, help="independent collections K (>= 2; default 5)")
    parser.add_argument("--objects", default="all", help="catalog selection (default: all)")
    parser.add_argument("--trials", type=int, default=20, help="trials per object and condition (default 20)")
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    parser.add_argument("--seed-base", type=int, default=REPLICATE_SEED_BASE,
                        help=f"seed of the first collection; collection k has base + k (default {REPLICATE_SEED_BASE}, "
                             "held out: no development seed)")
    parser.add_argument("--cv-repeats", type=int, default=5,
                        help="repeated 4-fold splits per collection for the corrected resampled t-test (>= 5; default 5)")
    parser.add_argument("--curve-repeats", type=int, default=10,
                        help="the evaluation's learning-curve repeats (default 10, as reproduce; 0: none)")
    parser.add_argument("--out", type=Path, required=True, help="output folder (new, empty, or a replicate's to resume)")
    parser.add_argument("--no-progress", action="store_true")
    parser.add_argument("--trial-fn", default=None, metavar="MODULE:FUNCTION",
                        help="developer/plug-in option: a custom trial function with run_trial's signature")
    add_catalog_argument(parser)
    add_config_argument(parser)


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Run `workbench replicate`; prints the expected run time, a line per collection and the report.

    Returns:
        The summary (`workbench --result` writes it): `text` (the printed report), `json` (replicate.json's path),
        `collections` (their seeds).
    """
    from workbench.learning.replicate import JSON_NAME, TEXT_NAME, ReplicateSettings, format_replicate, replicate
    from workbench.protocol.settings import trial_config

    settings = ReplicateSettings(collections=args.collections, objects=args.objects, trials=args.trials,
                                 seed_base=args.seed_base, workers=args.workers, cv_repeats=args.cv_repeats,
                                 curve_repeats=args.curve_repeats)
    config = trial_config(args) if args.trial_fn is None or args.config else None
    data = replicate(settings, out=args.out, trial_fn=args.trial_fn, config=config, catalog=args.catalog,
                     progress=not args.no_progress, echo=lambda line: print(line, flush=True))
    text = format_replicate(data)
    print(text)
    print(f"wrote {args.out / JSON_NAME} and {args.out / TEXT_NAME}")
    return {"text": text, "json": str(args.out / JSON_NAME), "collections": data["collections"]}
