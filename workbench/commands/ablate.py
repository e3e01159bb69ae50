"""`workbench ablate`: the stabilizer's layers, sensor noise, classifiers, placement spread, and the single-change
experiments by `--variants` (`workbench.learning.ablate`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from workbench.core import paths
from workbench.core.atomic import write_report
from workbench.learning.ablate import (DEFAULT_GROUPS, GROUPS, JSON_NAME, QUICK_OBJECTS, QUICK_TRIALS, TEXT_NAME,
                                       AblationSettings, ablate, parse_variants)
from workbench.learning.ablation_report import format_ablation, write_ablation_plots

__all__ = ["configure", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of `workbench ablate`."""
    parser.add_argument("--quick", action="store_true",
                        help=f"{len(QUICK_OBJECTS)} objects x {QUICK_TRIALS} trials, 4 noise levels per sweep")
    parser.add_argument("--out", default=None, help="directory for the collections, report and plots "
                                                       "(default ./ablate, --quick ./ablate-quick)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes per collection (default 2)")
    parser.add_argument("--objects", default=None, help="catalog selection (default: all; --quick: 6 objects)")
    parser.add_argument("--trials", type=int, default=None, help="trials per object and variant (default 20; "
                                                                 f"--quick {QUICK_TRIALS})")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--variants", default=None,
                        help=f"comma-separated groups to run, of {', '.join(GROUPS)}, guesses (every guessed "
                             f"parameter at half and double), guess:NAME (one) (default: {','.join(DEFAULT_GROUPS)})")
    parser.add_argument("--no-progress", action="store_true")


def run(args: argparse.Namespace) -> int:
    """Run `workbench ablate`; prints the report and the files written into `--out`."""
    overrides = {k: v for k, v in (("objects", args.objects), ("trials", args.trials)) if v is not None}
    overrides.update(seed=args.seed, workers=args.workers, variants=parse_variants(args.variants))
    settings = AblationSettings.quick(**overrides) if args.quick else AblationSettings(**overrides)
    out = Path(args.out) if args.out else paths.default_ablate_dir(quick=args.quick)
    data = ablate(settings, out=out, progress=not args.no_progress)
    text = format_ablation(data)
    print(text)
    for path in write_report(out, text_name=TEXT_NAME, text=text, json_name=JSON_NAME, data=data,
                             plots=write_ablation_plots, echo=False):
        print(f"wrote {path}")
    return 0
