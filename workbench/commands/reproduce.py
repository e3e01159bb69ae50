"""`workbench reproduce`: collect and evaluate the whole paper in one command (`workbench.learning.reproduce`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from workbench.core import paths
from workbench.learning import reproduce as reproduction

__all__ = ["configure", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of `workbench reproduce`."""
    parser.add_argument("--out", type=Path, default=None,
                        help="output directory (default ./reproduce of the current directory; ./reproduce-quick "
                             "with --quick)")
    parser.add_argument("--trials", type=int, default=None, help="trials per object and condition (default 20; "
                                                                 "12 with --quick)")
    parser.add_argument("--quick", action="store_true", help="a small, fast version (10 objects)")
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-progress", action="store_true")
    from workbench.commands.arguments import add_catalog_argument
    from workbench.protocol.settings import add_config_argument

    add_catalog_argument(parser)
    add_config_argument(parser)


def run(args: argparse.Namespace) -> int:
    """Run `workbench reproduce`; prints the evaluation's report and where the outputs went."""
    from workbench.learning.analysis import TEXT_NAME
    from workbench.protocol.settings import trial_config

    trials = args.trials if args.trials is not None else (12 if args.quick else 20)
    out = args.out or paths.default_reproduce_dir(quick=args.quick)
    result = reproduction.reproduce(out=out, trials=trials, quick=args.quick, workers=args.workers, seed=args.seed,
                                    progress=not args.no_progress, config=trial_config(args), catalog=args.catalog)
    timings = result.data["reproduce"]
    print(f"One collection, seed {args.seed}: its trials are the sample of every interval and test below; over "
          "independent collections, with the collection as the unit: workbench replicate\n")
    print(result.report.to_text())
    print(f"\ncollection {timings['collection_s']:.0f} s ({timings['n_rows']} trials), evaluation "
          f"{timings['evaluation_s']:.0f} s; outputs in {result.out} (the mechanism analysis in "
          f"{result.out / TEXT_NAME})")
    return 0
