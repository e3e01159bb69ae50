"""The whole paper in one command: collect both conditions on the 30 objects, evaluate, compare with the paper.

    workbench reproduce [--out DIR] [--trials 20] [--quick] [--workers N] [--seed S]

Writes into DIR (default `./reproduce/` of the current directory, or `./reproduce-quick/` with --quick):
`dataset.parquet` (and its resumable parts directory: an interrupted reproduce resumes where it stopped),
`report.json`, the plots, the mechanism analysis (`analysis.txt`, `analysis.json` and its plots, as
`workbench analyze` writes them), and prints Tables I and II beside the paper's numbers, the stabilized-versus-
benchmark comparison and the curve.
`--quick` runs a small version (10 objects of every kind, 12 trials, curve with 3 repeats) in about 2 minutes.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from workbench.core import paths
from workbench.core.errors import ConfigError
from workbench.protocol.results import CONDITIONS

#: --quick: hard and soft, YCB and extra, large and small.
QUICK_OBJECTS = ("tomato_soup_can", "pudding_box", "apple", "orange", "plum", "tennis_ball", "golf_ball",
                 "foam_brick", "stress_ball", "plush_toy")


def reproduce(*, out: Path, trials: int = 20, quick: bool = False, workers: int | None = None, seed: int = 0,
              progress: bool = True, config=None, catalog=None) -> dict:
    """Collect, evaluate, write the report and plots; returns the report as a dict (with timings).

    `config` (a TrialConfig) and `catalog` (a user catalog folder; its objects join "all") go to `collect`.
    """
    from workbench.data.dataset import collect
    from workbench.core.atomic import write_json, write_report
    from workbench.learning.experiments import evaluate
    from workbench.learning.plots import write_plots

    from workbench.protocol.results import check_seed

    seed = check_seed(seed)
    if trials < 4:
        raise ConfigError(f"--trials {trials}: 4-fold cross-validation needs at least 4 trials per object")
    objects = ",".join(QUICK_OBJECTS) if quick else "all"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    df = collect(objects=objects, trials=trials, conditions=list(CONDITIONS), out=out / "dataset.parquet",
                 workers=workers, seed=seed, progress=progress, config=config, catalog=catalog)
    t_collect = time.perf_counter() - t0
    t1 = time.perf_counter()
    # the fits on as many processes as the collection had: the report is the same for any n_jobs
    # (docs/experiments.md), and in process the evaluation left one of two cores idle (85 s against 36 s on 2,
    # docs/scripts/evaluation_jobs.py)
    report = evaluate(df, seed=seed, curve_repeats=3 if quick else 10, n_jobs=workers or os.cpu_count() or 1)
    t_eval = time.perf_counter() - t1
    data = report.to_dict()
    data["reproduce"] = {"trials": trials, "quick": quick, "objects": objects, "n_rows": int(len(df)),
                         "collection_s": t_collect, "evaluation_s": t_eval}
    write_json(data, out / "report.json")
    write_plots(data, out)
    from workbench.learning.analysis import JSON_NAME, TEXT_NAME, analyze
    from workbench.learning.analysis_report import format_analysis, write_analysis_plots

    mechanism = analyze(df)
    write_report(out, text_name=TEXT_NAME, text=format_analysis(mechanism), json_name=JSON_NAME, data=mechanism,
                 plots=write_analysis_plots, echo=False)
    print(report.to_text())
    print(f"\ncollection {t_collect:.0f} s ({len(df)} trials), evaluation {t_eval:.0f} s; "
          f"outputs in {out} (the mechanism analysis in {out / TEXT_NAME})")
    return data


def configure_reproduce(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=None,
                        help="output directory (default ./reproduce of the current directory; ./reproduce-quick "
                             "with --quick)")
    parser.add_argument("--trials", type=int, default=None, help="trials per object and condition (default 20; "
                                                                 "12 with --quick)")
    parser.add_argument("--quick", action="store_true", help="a small, fast version (10 objects)")
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-progress", action="store_true")
    from workbench.objects.catalog import add_catalog_argument
    from workbench.protocol.settings import add_config_argument

    add_catalog_argument(parser)
    add_config_argument(parser)


def run_reproduce(args: argparse.Namespace) -> int:
    trials = args.trials if args.trials is not None else (12 if args.quick else 20)
    out = args.out or paths.default_reproduce_dir(quick=args.quick)
    from workbench.protocol.settings import trial_config

    reproduce(out=out, trials=trials, quick=args.quick, workers=args.workers, seed=args.seed,
              progress=not args.no_progress, config=trial_config(args), catalog=args.catalog)
    return 0
