"""The paper's recognition experiments (Section V) on a collected dataset of trials.

- Table I: per condition and feature set, 4-fold stratified cross-validation of StandardScaler + kernel RLS
  (`workbench.learning.krls`), mean and std over the folds of the accuracy.
- Table II: the same on the YCB objects only.
- Stabilized versus benchmark: accuracies side by side, Fisher's exact test on the pooled out-of-fold
  correctness (2x2: condition x correct; unpaired: each condition keeps its own ok trials), Welch's t on the
  fold accuracies, McNemar's exact test on the trials ok in both conditions (paired by trial index: the same
  placements), and a sensitivity line that counts failed trials as errors.
- Confusion matrices (summed over the folds) and the most-confused object pairs.
- Every out-of-fold prediction of Table I with its trial id, fold and 5 best-scoring objects (`predictions`).
- The confusions the paper names and whether the feature it credits separates them here
  (`paper_confusions`, `workbench.learning.paper_confusions`).
- The sensing counters (`counters`, `workbench.learning.counters`): the fallback patches and pad-centre stand-ins
  among the reads the trials decided on, and the trials marked for deciding on made-up geometry.
- Accuracy versus the number of training trials per object (3..15, 5 test trials per object), repeated random
  splits, all features, on the objects with enough ok trials in every condition (their count is reported).

`workbench evaluate DATASET [--out DIR] [--json PATH]` (`workbench.commands.evaluate`) prints the tables beside
the paper's numbers. docs/experiments.md describes every number and the choices made. The cross-validation, the
statistics and the curve are in `workbench.learning.crossval`; the dataset's reader and validator in
`workbench.data.schema` (both re-exported).
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from workbench.core.atomic import jsonable, write_json
from workbench.core.formatting import p_value, percent
from workbench.learning.comparison import ComparisonResult, compare, mcnemar, mcnemar_exact_p
from workbench.learning.crossval import (
    CrossValidationResult,
    CurveResult,
    EvaluationSettings,
    cross_validate,
    learning_curve,
    prepare_conditions,
)
from workbench.core.errors import ConfigError, DatasetError
from workbench.learning.counters import format_counters, sensing_counters
from workbench.learning.paper_confusions import format_paper_confusions, paper_confusions
from workbench.learning.provenance import format_provenance, report_provenance
from workbench.protocol.features import FEATURE_SET_LABELS, FEATURE_SETS, THETA_WRAP
from workbench.protocol.results import CONDITIONS
from workbench.data.schema import IDENTITY_STRING_COLUMNS, REQUIRED_COLUMNS, read_dataset, short_list, validate_dataset

#: Names kept importable from here (the README's Python API and the callers before the split).
__all__ = [
    "ComparisonResult", "CrossValidationResult", "CurveResult", "EffectiveRank", "EvaluationReport",
    "EvaluationSettings", "PAPER_TABLE_I", "PAPER_TABLE_II", "REQUIRED_COLUMNS", "compare", "effective_rank",
    "evaluate", "mcnemar", "mcnemar_exact_p", "read_dataset", "validate_dataset", "write_json",
]


#: The paper's accuracies (fractions): (mean, std over the 4 folds): its Tables I and II and the benchmark's All
#: (docs/method.md#results).
PAPER_TABLE_I: dict[str, dict[str, tuple[float, float]]] = {
    "stabilized": {
        "theta_grasp_init": (0.805, 0.020),
        "theta_grasp": (0.933, 0.008),
        "theta_all": (0.963, 0.007),
        "tau": (0.950, 0.008),
        "all": (0.990, 0.006),
    },
    "benchmark": {"all": (0.699, 0.014)},
}
PAPER_TABLE_II: dict[str, dict[str, tuple[float, float]]] = {
    "stabilized": {
        "theta_grasp_init": (0.850, 0.031),
        "theta_grasp": (0.914, 0.015),
        "theta_all": (0.950, 0.018),
        "tau": (0.941, 0.016),
        "all": (0.976, 0.005),
    },
}


@dataclass(frozen=True)
class EffectiveRank:
    """How many independent directions a group of feature channels spans.

    Attributes:
        rank: the number of singular values carrying at least `min_share` of the variance.
        shares: each singular value's share of the variance (s_i^2 / sum s^2), largest first, shape (n_columns,).
        n_trials: the ok trials used.
        min_share: the share threshold.
    """

    rank: int
    shares: tuple[float, ...]
    n_trials: int
    min_share: float

    def to_text(self) -> str:
        shares = " / ".join(f"{v:.3f}" for v in self.shares if v >= 0.001)
        return (f"effective rank {self.rank} (singular values carrying >= {100 * self.min_share:g} % of the "
                f"variance) over {self.n_trials} ok trials; variance shares {shares}")


def effective_rank(df: pd.DataFrame, columns: Sequence[str] = THETA_WRAP, *, condition: str = "stabilized",
                   min_share: float = 0.01) -> EffectiveRank:
    """The effective rank of feature channels (by default the 9 Theta_wrap encoders) over a condition's ok trials.

    The columns are centred (not scaled: the encoders share one unit, degrees) and their singular values taken;
    the rank counts those whose squared value carries at least `min_share` of the total variance.

    Args:
        df: a dataset of trials (`workbench.data.schema.read_dataset`).
        columns: the feature columns, shape (n_trials, len(columns)) once selected.
        condition: "stabilized" or "benchmark".
        min_share: the variance share a direction must carry to count, in (0, 1).

    Returns:
        The rank and the variance shares.

    Raises:
        ConfigError: unknown condition, columns or threshold.
        DatasetError: fewer than two ok trials of that condition.
    """
    if condition not in CONDITIONS:
        raise ConfigError(f"unknown condition {condition!r}; expected one of {', '.join(CONDITIONS)}")
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise ConfigError(f"unknown feature column(s) {short_list(missing)}; expected columns of the dataset")
    if not 0 < min_share < 1:
        raise ConfigError.out_of_range("min_share", min_share, "in (0, 1)")
    ok = df[(df["status"] == "ok") & (df["condition"] == condition)]
    if len(ok) < 2:
        raise DatasetError(f"{len(ok)} ok {condition} trial(s); expected at least 2 to compute an effective rank")
    x = ok[list(columns)].to_numpy(dtype=float)
    x = x - x.mean(axis=0)
    s = np.linalg.svd(x, compute_uv=False)
    total = float((s**2).sum())
    shares = (s**2 / total) if total > 0 else np.zeros_like(s)
    return EffectiveRank(rank=int((shares >= min_share).sum()), shares=tuple(float(v) for v in shares),
                         n_trials=len(ok), min_share=float(min_share))


# ---------------------------------------------------------------------------------------------------- report


@dataclass
class EvaluationReport:
    """Everything `evaluate` measured.

    Attributes:
        settings: what was run.
        labels: object keys in dataset order.
        sources: object key -> "ycb" or "extra".
        table_i: condition -> feature set -> cross-validation on all objects.
        table_ii: condition -> feature set -> cross-validation on the YCB objects.
        comparison: feature set -> stabilized versus benchmark (empty unless both conditions ran).
        curve: condition -> accuracy versus training trials per object.
        excluded: failed rows per condition/object/status ("rows"), their totals ("n_rows"), and objects left
            out of a condition for too few ok trials ("objects": condition -> object -> ok trials).
        warnings: what was skipped or left out, one sentence each.
        timings_s: wall time of each stage (s).
        provenance: where the numbers came from (`workbench.learning.provenance.report_provenance`).
        counters: the dataset's sensing counters (`workbench.learning.counters.sensing_counters`): what the
            trials decided on that the sensors did not measure.
    """

    settings: EvaluationSettings
    labels: tuple[str, ...]
    sources: dict[str, str]
    table_i: dict[str, dict[str, CrossValidationResult]]
    table_ii: dict[str, dict[str, CrossValidationResult]]
    comparison: dict[str, ComparisonResult]
    curve: dict[str, CurveResult]
    excluded: dict[str, Any]
    warnings: list[str] = field(default_factory=list)
    timings_s: dict[str, float] = field(default_factory=dict)
    provenance: dict[str, Any] = field(default_factory=dict)
    counters: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary; keys documented in docs/experiments.md. Only "timings" and "provenance" (the commit,
        the machine) vary between runs."""
        out: dict[str, Any] = {}
        for condition, per_set in self.table_i.items():
            out[condition] = {name: r.to_dict() for name, r in per_set.items()}
        out["ycb_only"] = {c: {n: r.to_dict() for n, r in s.items()} for c, s in self.table_ii.items()}
        out["comparison"] = {name: c.to_dict() for name, c in self.comparison.items()}
        out["curve"] = {c: r.to_dict() for c, r in self.curve.items()}
        out["confusions"] = {}
        for condition, per_set in self.table_i.items():
            out["confusions"][condition] = {}
            for name, r in per_set.items():
                labels, matrix = r.confusion(self.labels)
                out["confusions"][condition][name] = {
                    "labels": list(labels),
                    "matrix": matrix.tolist(),
                    "top_pairs": r.top_pairs(self.settings.top_pairs, self.labels),
                }
        out["predictions"] = self.predictions()
        out["paper_confusions"] = paper_confusions(out["predictions"], labels=self.labels)
        out["excluded"] = self.excluded
        out["counters"] = dict(self.counters)
        out["warnings"] = list(self.warnings)
        out["labels"] = list(self.labels)
        out["sources"] = dict(self.sources)
        out["settings"] = asdict(self.settings)
        out["paper"] = {"table_i": PAPER_TABLE_I, "ycb_only": PAPER_TABLE_II}
        out["provenance"] = dict(self.provenance)
        out["timings"] = dict(self.timings_s)
        return jsonable(out)

    def predictions(self) -> dict[str, dict[str, list[dict[str, Any]]]]:
        """Condition -> feature set -> every out-of-fold prediction of Table I (`CrossValidationResult.predictions`)."""
        return {c: {n: r.predictions() for n, r in per_set.items()} for c, per_set in self.table_i.items()}

    def _table(self, title: str, results: dict[str, dict[str, CrossValidationResult]], paper: dict) -> list[str]:
        names = list(self.settings.feature_sets)
        width = 15
        lines = [title, f"{'':24}" + "".join(f"{FEATURE_SET_LABELS[n]:>{width}}" for n in names)]
        for condition in CONDITIONS:
            if condition in results:
                cells = [percent(results[condition][n].mean, results[condition][n].std) for n in names]
                n_obj = len(next(iter(results[condition].values())).labels)
                lines.append(f"{condition + f' ({n_obj} obj)':24}" + "".join(f"{c:>{width}}" for c in cells))
            if condition in paper:
                cells = [percent(*paper[condition][n]) if n in paper[condition] else "-" for n in names]
                lines.append(f"{'  paper':24}" + "".join(f"{c:>{width}}" for c in cells))
        return lines

    def to_text(self) -> str:
        """Tables I and II beside the paper's numbers, the comparison, the confusions and the curve."""
        s = self.settings
        lines = self._table(
            f"Table I: accuracy (%), {s.n_folds}-fold CV, mean +- std over folds; tau "
            + ("standardized within each trial (the iCub code)" if s.tau_normalization == "zscore" else "in counts"),
            self.table_i, PAPER_TABLE_I
        )
        lines.append("")
        if self.table_ii:
            lines += self._table("Table II: YCB objects only", self.table_ii, PAPER_TABLE_II)
        else:
            lines.append("Table II: not computed (fewer than 2 YCB objects)")
        if self.comparison:
            lines += ["", "Stabilized vs benchmark (Fisher's exact test on pooled out-of-fold correctness, unpaired; "
                      "Welch's t on fold accuracies; McNemar's exact test on the trials ok in both conditions, "
                      "paired by trial index)"]
            lines.append(
                f"{'features':16}{'stabilized':>16}{'benchmark':>16}{'diff':>8}{'Fisher p':>12}{'Welch p':>12}"
                f"{'pairs':>7}{'s only':>8}{'b only':>8}{'McNemar p':>12}"
            )
            for name, c in self.comparison.items():
                m = c.paired
                lines.append(
                    f"{FEATURE_SET_LABELS[name]:16}{percent(*c.stabilized):>16}{percent(*c.benchmark):>16}"
                    f"{100 * c.difference:8.1f}{p_value(c.fisher_p):>12}{p_value(c.welch_p):>12}"
                    f"{m.get('n', 0):>7}{m.get('stabilized_only', 0):>8}{m.get('benchmark_only', 0):>8}"
                    f"{p_value(m.get('p')):>12}"
                )
            sens = [(n, c.failures_as_errors) for n, c in self.comparison.items() if c.failures_as_errors]
            if sens:
                rows = sens[0][1]["rows"]
                lines.append(f"Sensitivity, failed trials counted as errors (stabilized {rows['stabilized']} rows, "
                             f"benchmark {rows['benchmark']} rows): " + "; ".join(
                                 f"{FEATURE_SET_LABELS[n]} {percent(f['accuracy']['stabilized'])} vs "
                                 f"{percent(f['accuracy']['benchmark'])}, Fisher p {p_value(f['p'])}"
                                 for n, f in sens))
        lines += ["", f"Most-confused pairs (symmetric counts over the folds, top {s.top_pairs})"]
        for condition, per_set in self.table_i.items():
            for name, r in per_set.items():
                pairs = r.top_pairs(s.top_pairs, self.labels)
                text = ", ".join(f"{a}/{b} {p['count']}" for p in pairs for a, b in [p["objects"]]) or "none"
                lines.append(f"  {condition:11} {FEATURE_SET_LABELS[name]:14} {text}")
        lines += ["", *format_paper_confusions(paper_confusions(self.predictions(), labels=self.labels))]
        if self.curve:
            n_objects = len(next(iter(self.curve.values())).objects)
            lines += ["", f"Accuracy (%) vs training trials per object (All features, {n_objects} objects, "
                      f"{s.curve_test_trials} test trials per object, mean +- std over {s.curve_repeats} splits)"]
            lines.append(f"{'n':>4}" + "".join(f"{c:>18}" for c in self.curve))
            all_n = sorted({n for r in self.curve.values() for n in r.n_train})
            for n in all_n:
                cells = []
                for r in self.curve.values():
                    k = r.n_train.index(n) if n in r.n_train else None
                    cells.append(percent(r.mean[k], r.std[k]) if k is not None else "-")
                lines.append(f"{n:>4}" + "".join(f"{c:>18}" for c in cells))
        lines += ["", "Excluded trials (status != ok)"]
        for condition, total in self.excluded["n_rows"].items():
            detail = "; ".join(
                f"{o}: " + ", ".join(f"{st} {k}" for st, k in by.items())
                for o, by in self.excluded["rows"][condition].items()
            )
            lines.append(f"  {condition}: {total}" + (f" ({detail})" if detail else ""))
        for w in self.warnings:
            lines.append(f"warning: {w}")
        lines += ["", *format_counters(self.counters)]
        lines += ["", *format_provenance(self.provenance)]
        lines.append("")
        lines.append("time: " + ", ".join(f"{k} {v:.1f} s" for k, v in self.timings_s.items()))
        return "\n".join(lines)


def evaluate(
    df: pd.DataFrame,
    *,
    seed: int = 0,
    curve_repeats: int = 10,
    n_jobs: int = 1,
    feature_sets: Iterable[str] | None = None,
    tau_normalization: str = "zscore",
) -> EvaluationReport:
    """Run the paper's recognition experiments on a table of trials.

    Args:
        df: one row per trial (see `validate_dataset`); rows whose status is not "ok" are excluded and counted.
        seed: seed of every split (>= 0); same seed, same report (except timings).
        curve_repeats: random splits per point of the accuracy-versus-training-trials curve (0: no curve).
        n_jobs: joblib workers for the fits (1: in process).
        feature_sets: names from `FEATURE_SETS` (None: all five, paper order).
        tau_normalization: "zscore" (tau standardized within each trial, as the iCub code does:
            `features.normalize_tau`) or "counts" (as recorded).

    Returns:
        The report: Tables I and II, comparison, confusions, curve, exclusions, timings.

    Raises:
        DatasetError: the table fails validation or no condition has 2 objects with enough ok trials.
        ConfigError: a setting is out of range or a feature set unknown.
    """
    t0 = time.perf_counter()
    settings = EvaluationSettings(
        seed=seed,
        curve_repeats=curve_repeats,
        n_jobs=n_jobs,
        feature_sets=tuple(FEATURE_SETS) if feature_sets is None else tuple(feature_sets),
        tau_normalization=tau_normalization,
    )
    validate_dataset(df)
    provenance = report_provenance(manifest=df.attrs.get("workbench"))
    df = df.assign(**{c: df[c].astype(object) for c in IDENTITY_STRING_COLUMNS})  # categorical -> plain str values
    labels, sources, data, excluded, notes = prepare_conditions(df, settings)
    timings = {"validate": time.perf_counter() - t0}

    t = time.perf_counter()
    table_i = {c: cross_validate(d, settings.feature_sets, objects=None, settings=settings) for c, d in data.items()}
    timings["table_i"] = time.perf_counter() - t

    t = time.perf_counter()
    table_ii: dict[str, dict[str, CrossValidationResult]] = {}
    for condition, d in data.items():
        ycb = [o for o in d.objects if sources[o] == "ycb"]
        if len(ycb) < 2:
            notes.append(f"{condition}: fewer than 2 YCB objects ({len(ycb)}): Table II not computed")
            continue
        table_ii[condition] = cross_validate(d, settings.feature_sets, objects=ycb, settings=settings)
    timings["table_ii"] = time.perf_counter() - t

    comparison = {}
    if "stabilized" in table_i and "benchmark" in table_i:
        comparison = {
            name: compare(table_i["stabilized"][name], table_i["benchmark"][name]) for name in settings.feature_sets
        }

    t = time.perf_counter()
    curve = {}
    # Every object that has the smallest point's trials in every condition, so that the curve covers the set
    # (as the paper's does); the points its fewest-trial object cannot fill are skipped (a note says which).
    need = min(settings.curve_train_trials) + settings.curve_test_trials
    counts = {c: np.bincount(d.y, minlength=len(d.objects)) for c, d in data.items()}
    eligible = [o for o in sorted(labels) if all(o in d.objects and counts[c][d.objects.index(o)] >= need
                                         for c, d in data.items())]
    left_out = [o for o in labels if o not in eligible]
    if left_out and len(eligible) >= 2:
        notes.append(f"curve: {len(eligible)} objects with at least {need} ok trials in every condition; left out: "
                     f"{', '.join(left_out)}")
    # the same points in every condition: those the fewest-trial object of any condition can fill
    fewest = min((int(counts[c][d.objects.index(o)]) for c, d in data.items() for o in eligible), default=None)
    for condition, d in data.items():
        result = learning_curve(d, settings=settings, notes=notes,
                                 objects=eligible if len(eligible) >= 2 else None, fewest=fewest)
        if result is not None:
            curve[condition] = result
    timings["curve"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0
    return EvaluationReport(
        settings=settings, labels=labels, sources=sources, table_i=table_i, table_ii=table_ii,
        comparison=comparison, curve=curve, excluded=excluded, warnings=notes, timings_s=timings,
        provenance=provenance, counters=sensing_counters(df),
    )
