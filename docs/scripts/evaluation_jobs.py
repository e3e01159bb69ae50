"""The whole evaluation of a paper-sized synthetic table in process and on N workers, and whether the reports are
the same (docs/env.md, `workbench reproduce`'s evaluation).

    python docs/scripts/evaluation_jobs.py [--jobs 2] [--curve-repeats 10]

The table: every catalog object x 20 trials x 2 conditions, each object's 45 features a random mean (seed 0) plus
noise, all ok. It runs `workbench.learning.experiments.evaluate` with n_jobs = 1, then with --jobs, prints both wall
times, and whether the two reports are equal apart from their timings and n_jobs.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import pandas as pd

import workbench  # noqa: F401  (first: the BLAS kernels are pinned before numpy loads them)
from workbench.learning.experiments import evaluate
from workbench.protocol.features import FEATURE_COLUMNS
from workbench.objects.catalog import load_catalog


def table() -> pd.DataFrame:
    rng = np.random.default_rng(0)
    rows = []
    for spec in load_catalog():
        centre = rng.normal(0.0, 1.0, len(FEATURE_COLUMNS))
        for condition in ("stabilized", "benchmark"):
            for t in range(20):
                values = centre + rng.normal(0.0, 1.5, len(FEATURE_COLUMNS))
                rows.append({"object": spec.key, "source": spec.source, "condition": condition, "trial": t,
                             "seed": t, "status": "ok", **dict(zip(FEATURE_COLUMNS, values))})
    return pd.DataFrame(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--curve-repeats", type=int, default=10)
    args = ap.parse_args()
    df = table()
    reports = []
    for n_jobs in (1, args.jobs):
        t0 = time.perf_counter()
        report = evaluate(df, seed=0, curve_repeats=args.curve_repeats, n_jobs=n_jobs).to_dict()
        print(f"n_jobs {n_jobs}: {time.perf_counter() - t0:.1f} s")
        report.pop("timings")
        report["settings"].pop("n_jobs")
        reports.append(json.dumps(report, sort_keys=True))
    print("the same report" if reports[0] == reports[1] else "THE REPORTS DIFFER")


if __name__ == "__main__":
    main()
