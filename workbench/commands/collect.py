"""`workbench collect`: collect a dataset of trials (`workbench.data.dataset.collect_with_stats`) and print what
the call did."""

from __future__ import annotations

import argparse
from typing import Any

from workbench.data.backends import BACKENDS
from workbench.protocol.results import CONDITIONS

__all__ = ["configure", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of `workbench collect`."""
    from workbench.commands.arguments import add_catalog_argument
    from workbench.protocol.settings import add_config_argument

    parser.add_argument("--objects", required=True, help="'all', 'ycb', or comma-separated object keys")
    parser.add_argument("--trials", required=True, type=int, help="trials per object and condition (>= 1)")
    parser.add_argument(
        "--conditions", default=",".join(CONDITIONS), help="comma-separated: stabilized,benchmark (default both)"
    )
    parser.add_argument("--out", required=True, help="the dataset file, e.g. runs/x.parquet")
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: the CPU count)")
    parser.add_argument("--seed", type=int, default=0, help="collection seed (default 0)")
    parser.add_argument("--backend", choices=BACKENDS, default="local", help="local processes or Ray")
    parser.add_argument("--address", default=None, help="Ray cluster address (default: start a local instance)")
    parser.add_argument("--csv", action="store_true", help="also write the dataset as CSV beside the Parquet file")
    parser.add_argument(
        "--series", action="store_true", help="also record the per-tick time series (<stem>_series.parquet)"
    )
    parser.add_argument(
        "--clean-parts", action="store_true", help="delete the resumable PATH.parts/ directory after writing"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_catalog_argument(parser)
    add_config_argument(parser)
    parser.add_argument(
        "--force", action="store_true",
        help="replace --out even if it is not this collection's dataset (an unrelated file, other settings)",
    )
    parser.add_argument(
        "--trial-fn",
        default=None,
        metavar="MODULE:FUNCTION",
        help="developer/plug-in option: a custom trial function with run_trial's signature",
    )


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Run `workbench collect`; prints a one-paragraph summary to stdout.

    Returns:
        The summary (`workbench --result` writes it): `text` (the printed line), `trials`, `status_counts`,
        `objects`, `conditions`, `resumed`, `run`, `run_wall_s`, `files`.
    """
    from workbench.data.dataset import collect_with_stats
    from workbench.protocol.settings import trial_config

    frame, stats = collect_with_stats(
        objects=args.objects, trials=args.trials, conditions=args.conditions, out=args.out,
        workers=args.workers, seed=args.seed, backend=args.backend, address=args.address, csv=args.csv,
        series=args.series, config=trial_config(args) if args.trial_fn is None or args.config else None,
        progress=not args.no_progress, trial_fn=args.trial_fn, clean_parts=args.clean_parts, catalog=args.catalog,
        force=args.force,
    )  # fmt: skip
    counts = ", ".join(f"{s} {n}" for s, n in sorted(stats.status_counts.items()))
    rate = f" ({stats.n_run / stats.run_wall_s:.2f} trials/s)" if stats.n_run and stats.run_wall_s > 0 else ""
    text = (
        f"{stats.n_rows} trials ({counts}): {frame['object'].nunique()} objects x "
        f"{frame['condition'].nunique()} conditions; {stats.n_resumed} resumed, {stats.n_run} run in "
        f"{stats.run_wall_s:.1f} s{rate}"
    )
    print(text)
    for file in stats.files:
        print(f"wrote {file}")
    return {"text": text, "trials": stats.n_rows, "status_counts": dict(stats.status_counts),
            "objects": frame["object"].nunique(), "conditions": frame["condition"].nunique(),
            "resumed": stats.n_resumed, "run": stats.n_run, "run_wall_s": stats.run_wall_s,
            "files": [str(f) for f in stats.files]}
