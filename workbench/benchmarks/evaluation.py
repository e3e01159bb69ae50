"""The whole evaluation (`workbench.learning.experiments.evaluate`: Tables I and II, the comparison, the curve)
of a paper-sized table, in process and on worker processes."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pandas as pd


def synthetic_table(*, trials: int = 20) -> pd.DataFrame:
    """Every catalog object x `trials` trials x 2 conditions, all ok; each object's 45 features a random mean
    (seed 0) plus noise. The evaluation's cost depends on the table's size only."""
    from workbench.objects.catalog import load_catalog
    from workbench.protocol.features import FEATURE_COLUMNS

    rng = np.random.default_rng(0)
    rows = []
    for spec in load_catalog():
        centre = rng.normal(0.0, 1.0, len(FEATURE_COLUMNS))
        for condition in ("stabilized", "benchmark"):
            for t in range(trials):
                values = centre + rng.normal(0.0, 1.5, len(FEATURE_COLUMNS))
                rows.append({"object": spec.key, "source": spec.source, "condition": condition, "trial": t,
                             "seed": t, "status": "ok", **dict(zip(FEATURE_COLUMNS, values))})
    return pd.DataFrame(rows)


def evaluation_table(dataset: Path | None) -> tuple[pd.DataFrame, str]:
    """(table, what it is): `dataset`, else ./reproduce/dataset.parquet of the current directory if it exists,
    else `synthetic_table()`."""
    from workbench.core import paths
    from workbench.data.dataset import read_dataset

    if dataset is None and (paths.default_reproduce_dir() / "dataset.parquet").exists():
        dataset = paths.default_reproduce_dir() / "dataset.parquet"
    if dataset is not None:
        return read_dataset(dataset), str(dataset)
    return synthetic_table(), "a paper-sized synthetic table"


def bench_evaluation(table: pd.DataFrame, *, n_jobs: int, curve_repeats: int = 10) -> tuple[float, str]:
    """(wall s, the report as JSON without its timings and n_jobs) of one whole evaluation of `table`."""
    from workbench.learning.experiments import evaluate

    t0 = time.perf_counter()
    report = evaluate(table, seed=0, curve_repeats=curve_repeats, n_jobs=n_jobs).to_dict()
    wall = time.perf_counter() - t0
    report.pop("timings", None)
    report.get("settings", {}).pop("n_jobs", None)
    return wall, json.dumps(report, sort_keys=True)
