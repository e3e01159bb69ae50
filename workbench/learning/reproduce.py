"""The whole paper in one command: collect both conditions on the 30 objects, evaluate, compare with the paper.

    workbench reproduce [--out DIR] [--trials 20] [--quick] [--workers N] [--seed S]   (`workbench.commands.reproduce`)

Writes into DIR (default `./reproduce/` of the current directory, or `./reproduce-quick/` with --quick):
`dataset.parquet` (and its resumable parts directory: an interrupted reproduce resumes where it stopped),
`report.json`, the plots, the mechanism analysis (`analysis.txt`, `analysis.json` and its plots, as
`workbench analyze` writes them); the command prints Tables I and II beside the paper's numbers, the
stabilized-versus-benchmark comparison and the curve.
`--quick` runs a small version (10 objects of every kind, 12 trials, curve with 3 repeats) in about 2 minutes.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from workbench.core.errors import ConfigError
from workbench.protocol.results import CONDITIONS

if TYPE_CHECKING:
    from workbench.learning.experiments import EvaluationReport

#: --quick: hard and soft, YCB and extra, large and small.
QUICK_OBJECTS = ("tomato_soup_can", "pudding_box", "apple", "orange", "plum", "tennis_ball", "golf_ball",
                 "foam_brick", "stress_ball", "plush_toy")


@dataclass(frozen=True)
class Reproduction:
    """What `reproduce` measured and wrote.

    Attributes:
        report: the evaluation (`report.to_text()`: Tables I and II beside the paper's, the comparison, the curve).
        data: the content of `report.json`: the report's dict with a "reproduce" entry ({"trials", "quick",
            "objects", "n_rows", "collection_s", "evaluation_s"}).
        out: the output directory.
    """

    report: EvaluationReport
    data: dict[str, Any]
    out: Path


def reproduce(*, out: Path, trials: int = 20, quick: bool = False, workers: int | None = None, seed: int = 0,
              progress: bool = True, config=None, catalog=None) -> Reproduction:
    """Collect, evaluate, analyse; write the report, the mechanism analysis and their plots into `out`.

    Args:
        out: the output directory (created).
        trials: trials per object and condition (>= 4: 4-fold cross-validation).
        quick: the small version (`QUICK_OBJECTS`, the curve with 3 repeats).
        workers: worker processes of the collection and the fits (None: all cores).
        seed: the collection seed and the splits' seed (>= 0).
        progress: the collection's progress bar on stderr.
        config: a `TrialConfig` for `collect` (None: the defaults).
        catalog: a user catalog folder for `collect`; its objects join "all".

    Returns:
        The report, the `report.json` data (with the timings) and the output directory.

    Raises:
        ConfigError: fewer than 4 trials or an invalid seed.
    """
    from workbench.core.atomic import write_json, write_report
    from workbench.core.seeds import check_seed
    from workbench.data.dataset import collect
    from workbench.learning.analysis import JSON_NAME, TEXT_NAME, analyze
    from workbench.learning.analysis_report import format_analysis, write_analysis_plots
    from workbench.learning.experiments import evaluate
    from workbench.learning.plots import write_plots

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
    # `workbench bench --only evaluation-jobs`)
    report = evaluate(df, seed=seed, curve_repeats=3 if quick else 10, n_jobs=workers or os.cpu_count() or 1)
    t_eval = time.perf_counter() - t1
    data = report.to_dict()
    data["reproduce"] = {"trials": trials, "quick": quick, "objects": objects, "n_rows": int(len(df)),
                         "collection_s": t_collect, "evaluation_s": t_eval}
    write_json(data, out / "report.json")
    write_plots(data, out)
    mechanism = analyze(df)
    write_report(out, text_name=TEXT_NAME, text=format_analysis(mechanism), json_name=JSON_NAME, data=mechanism,
                 plots=write_analysis_plots, echo=False)
    return Reproduction(report=report, data=data, out=out)
