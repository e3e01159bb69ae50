"""`workbench analyze`: measure the mechanism on a dataset (`workbench.learning.analysis`)."""

from __future__ import annotations

import argparse

from workbench.core.atomic import write_json, write_report
from workbench.data.schema import read_dataset
from workbench.learning.analysis import JSON_NAME, TEXT_NAME, AnalysisSettings, analyze
from workbench.learning.analysis_report import format_analysis, write_analysis_plots

__all__ = ["configure", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of `workbench analyze`."""
    parser.add_argument("dataset", help="dataset of trials: .parquet file or directory, or .csv")
    parser.add_argument("--json", metavar="PATH", help="write the analysis as JSON (atomically)")
    parser.add_argument("--out", metavar="DIR", help="write analysis.txt, analysis.json and the plots into DIR")
    parser.add_argument("--active-threshold", type=float, default=10.0,
                        help="a taxel is active above this response (counts, default 10)")


def run(args: argparse.Namespace) -> int:
    """Run `workbench analyze`; prints the report and the files written."""
    settings = AnalysisSettings(active_threshold_counts=args.active_threshold)
    data = analyze(read_dataset(args.dataset), settings=settings)
    text = format_analysis(data)
    print(text)
    if args.json:
        print(f"wrote {write_json(data, args.json)}")
    if args.out:
        for path in write_report(args.out, text_name=TEXT_NAME, text=text, json_name=JSON_NAME, data=data,
                                 plots=write_analysis_plots, echo=False):
            print(f"wrote {path}")
    return 0
