"""Stabilized versus benchmark: Fisher's exact test on the pooled out-of-fold correctness, Welch's t on the fold
accuracies, McNemar's exact test on the trials ok in both conditions, and the failures-as-errors line.

The inputs are the two conditions' cross-validations (`workbench.learning.crossval.cross_validate`);
`workbench.learning.experiments.evaluate` puts the comparison in its report, `docs/experiments.md` describes every number.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.stats

from workbench.learning.crossval import CrossValidationResult


@dataclass
class ComparisonResult:
    """Stabilized versus benchmark on one feature set.

    Attributes:
        feature_set: name in `FEATURE_SETS`.
        stabilized, benchmark: (mean, std) of the fold accuracies.
        correct: out-of-fold recognized trials per condition.
        trials: evaluated trials per condition.
        fisher_p: two-sided p of Fisher's exact test on the 2x2 table condition x (correct, wrong).
        odds_ratio: the sample odds ratio of that table, odds of a correct trial stabilized over benchmark
            (inf or 0 when a cell is empty; None in JSON when undefined).
        welch_t, welch_p: Welch's t-test on the fold accuracies (NaN when both conditions have zero variance).
        paired: McNemar's exact test on the trials ok in both conditions, paired by (object, trial index):
            "n" pairs, "both" correct, "stabilized_only" and "benchmark_only" correct (the discordant pairs),
            "neither", and the two-sided exact "p" (binomial on the discordant pairs; 1 without any).
        failures_as_errors: the sensitivity line that counts every failed trial (and every trial of an object
            left out of a condition) as an error: "accuracy" per condition over all its rows, "rows" per
            condition, and Fisher's "p" on that table (None when the row counts are unknown).
    """

    feature_set: str
    stabilized: tuple[float, float]
    benchmark: tuple[float, float]
    correct: dict[str, int]
    trials: dict[str, int]
    fisher_p: float
    odds_ratio: float
    welch_t: float
    welch_p: float
    paired: dict[str, Any] = field(default_factory=dict)
    failures_as_errors: dict[str, Any] | None = None

    @property
    def difference(self) -> float:
        """Mean accuracy of stabilized minus benchmark."""
        return self.stabilized[0] - self.benchmark[0]

    def to_dict(self) -> dict[str, Any]:
        return {
            "stabilized": {"mean": self.stabilized[0], "std": self.stabilized[1]},
            "benchmark": {"mean": self.benchmark[0], "std": self.benchmark[1]},
            "difference": self.difference,
            "correct": dict(self.correct),
            "trials": dict(self.trials),
            "fisher_exact_p": self.fisher_p,
            "odds_ratio": self.odds_ratio,
            "welch_t": self.welch_t,
            "welch_p": self.welch_p,
            "paired_mcnemar": dict(self.paired),
            "failures_as_errors": None if self.failures_as_errors is None else dict(self.failures_as_errors),
        }


def compare(stabilized: CrossValidationResult, benchmark: CrossValidationResult) -> ComparisonResult:
    """Test whether the two conditions differ in accuracy on one feature set.

    Args:
        stabilized: cross-validation of the stabilized condition.
        benchmark: cross-validation of the benchmark condition (same feature set).

    Returns:
        Means, Fisher's exact test on pooled out-of-fold correctness, Welch's t on fold accuracies, McNemar's
        exact test on the trials ok in both conditions, and the failures-as-errors sensitivity line.
    """
    k_s, n_s = int(stabilized.correct.sum()), int(stabilized.correct.size)
    k_b, n_b = int(benchmark.correct.sum()), int(benchmark.correct.size)
    fisher = scipy.stats.fisher_exact([[k_s, n_s - k_s], [k_b, n_b - k_b]], alternative="two-sided")
    a, b = stabilized.fold_accuracies, benchmark.fold_accuracies
    if np.ptp(a) == 0 and np.ptp(b) == 0:
        t, p = math.nan, math.nan  # Welch's statistic is undefined without variance
    else:
        with warnings.catch_warnings():  # scipy warns of cancellation when one side is constant; exact 0 is fine
            warnings.simplefilter("ignore", RuntimeWarning)
            welch = scipy.stats.ttest_ind(a, b, equal_var=False)
        t, p = float(welch.statistic), float(welch.pvalue)
    return ComparisonResult(
        feature_set=stabilized.feature_set,
        stabilized=(stabilized.mean, stabilized.std),
        benchmark=(benchmark.mean, benchmark.std),
        correct={"stabilized": k_s, "benchmark": k_b},
        trials={"stabilized": n_s, "benchmark": n_b},
        fisher_p=float(fisher.pvalue),
        odds_ratio=float(fisher.statistic),
        welch_t=t,
        welch_p=p,
        paired=mcnemar(stabilized, benchmark),
        failures_as_errors=_failures_as_errors(stabilized, benchmark),
    )


def mcnemar_exact_p(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value: the discordant pairs b and c under Binomial(b + c, 1/2).

    Args:
        b: pairs right in the first condition only.
        c: pairs right in the second condition only.

    Returns:
        min(1, 2 P[X <= min(b, c)]), X ~ Binomial(b + c, 1/2); 1 when there is no discordant pair.
    """
    n = int(b) + int(c)
    if n == 0:
        return 1.0
    return float(min(1.0, 2.0 * scipy.stats.binom.cdf(min(b, c), n, 0.5)))


def mcnemar(stabilized: CrossValidationResult, benchmark: CrossValidationResult) -> dict[str, Any]:
    """McNemar's exact test on the trials ok in both conditions, paired by (object, trial index).

    Both conditions of trial i of an object share its operator placement (`docs/dataset.md`), so these pairs
    differ only in the controller. Out-of-fold correctness comes from each condition's own cross-validation.

    Returns:
        {"n", "both", "stabilized_only", "benchmark_only", "neither", "p"}; n = 0 (p None) when the trial
        indices are unknown or no trial is ok in both.
    """
    if stabilized.trial is None or benchmark.trial is None:
        return {"n": 0, "both": 0, "stabilized_only": 0, "benchmark_only": 0, "neither": 0, "p": None}

    def keyed(r: CrossValidationResult) -> dict[tuple[str, int], bool]:
        return {(r.labels[y], int(t)): bool(ok) for y, t, ok in zip(r.y_true, r.trial, r.correct)}

    a, b = keyed(stabilized), keyed(benchmark)
    common = sorted(set(a) & set(b))
    both = sum(a[k] and b[k] for k in common)
    s_only = sum(a[k] and not b[k] for k in common)
    b_only = sum(b[k] and not a[k] for k in common)
    return {"n": len(common), "both": both, "stabilized_only": s_only, "benchmark_only": b_only,
            "neither": len(common) - both - s_only - b_only,
            "p": mcnemar_exact_p(s_only, b_only) if common else None}


def _failures_as_errors(stabilized: CrossValidationResult, benchmark: CrossValidationResult) -> dict | None:
    if stabilized.n_rows is None or benchmark.n_rows is None:
        return None
    k_s, n_s = int(stabilized.correct.sum()), int(stabilized.n_rows)
    k_b, n_b = int(benchmark.correct.sum()), int(benchmark.n_rows)
    fisher = scipy.stats.fisher_exact([[k_s, n_s - k_s], [k_b, n_b - k_b]], alternative="two-sided")
    return {"accuracy": {"stabilized": k_s / n_s, "benchmark": k_b / n_b},
            "rows": {"stabilized": n_s, "benchmark": n_b}, "p": float(fisher.pvalue)}
