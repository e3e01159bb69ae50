"""`workbench evaluate`: run the recognition experiments on a dataset (`workbench.learning.experiments`)."""

from __future__ import annotations

import argparse
from typing import Any

from workbench.core.atomic import write_json
from workbench.data.schema import read_dataset
from workbench.learning.experiments import evaluate
from workbench.protocol.features import FEATURE_SETS, TAU_NORMALIZATIONS

__all__ = ["configure", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of `workbench evaluate`."""
    parser.add_argument("dataset", help="dataset of trials: .parquet file or directory, or .csv")
    parser.add_argument("--out", metavar="DIR", help="write the plots (PNG) into this directory")
    parser.add_argument("--json", metavar="PATH", help="write the report as JSON (atomically)")
    parser.add_argument("--seed", type=int, default=0, help="seed of every split (default 0)")
    parser.add_argument("--curve-repeats", type=int, default=10, help="random splits per curve point (default 10)")
    parser.add_argument("--n-jobs", type=int, default=1, help="parallel workers for the fits (default 1; -1: all)")
    parser.add_argument(
        "--feature-sets",
        default=",".join(FEATURE_SETS),
        help=f"comma-separated subset of {','.join(FEATURE_SETS)} (default: all five)",
    )
    parser.add_argument("--tau", choices=TAU_NORMALIZATIONS, default="zscore",
                        help="how tau enters the learning: zscore (within each trial, as the iCub code; default) or "
                             "counts (as recorded)")


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Run `workbench evaluate`; prints the report's text and the files written.

    Returns:
        The summary (`workbench --result` writes it): `text` (the printed report), `json` (the report's path or
        None), `plots` (the PNGs written).
    """
    feature_sets = [f.strip() for f in args.feature_sets.split(",") if f.strip()]
    df = read_dataset(args.dataset)
    report = evaluate(
        df, seed=args.seed, curve_repeats=args.curve_repeats, n_jobs=args.n_jobs, feature_sets=feature_sets,
        tau_normalization=args.tau,
    )
    text = report.to_text()
    print(text)
    data = report.to_dict()
    json_path = None
    if args.json:
        json_path = write_json(data, args.json)
        print(f"wrote {json_path}")
    plots = []
    if args.out:
        from workbench.learning.plots import write_plots

        for path in write_plots(data, args.out):
            plots.append(path)
            print(f"wrote {path}")
    return {"text": text, "json": json_path, "plots": plots}
