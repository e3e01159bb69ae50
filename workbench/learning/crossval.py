"""Cross-validation of the recognition experiments: the trials of each condition, the folds' fits, and the
learning curve. The statistics comparing the two conditions are `workbench.learning.comparison`'s.

`workbench.learning.experiments.evaluate` runs these and writes the report; `docs/experiments.md` describes every number.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from sklearn.model_selection import StratifiedKFold
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from threadpoolctl import threadpool_limits

from workbench.core.errors import ConfigError, DatasetError
from workbench.protocol.features import FEATURE_SETS, TAU_NORMALIZATIONS, TauNormalization, feature_matrix
from workbench.learning.krls import KernelRLSClassifier
from workbench.protocol.results import CONDITIONS, STATUSES, check_seed


@dataclass(frozen=True)
class EvaluationSettings:
    """What `evaluate` runs.

    Attributes:
        seed: seed of the fold split, the hold-out splits and the curve's splits (>= 0).
        n_folds: cross-validation folds (the paper: 4); also the minimum number of ok trials an object needs in
            a condition to take part in it.
        feature_sets: names from `workbench.protocol.features.FEATURE_SETS`, evaluated in this order.
        curve_train_trials: training trials per object of the curve's points.
        curve_test_trials: test trials per object of the curve.
        curve_repeats: random splits per point of the curve.
        top_pairs: most-confused pairs reported per confusion matrix.
        n_jobs: joblib workers for the fits (1: in process; -1: all cores).
        tau_normalization: "zscore": tau standardized within each trial, as the iCub code hands it to its
            classifier (`features.normalize_tau`); "counts": as recorded.
    """

    seed: int = 0
    n_folds: int = 4
    feature_sets: tuple[str, ...] = tuple(FEATURE_SETS)
    curve_train_trials: tuple[int, ...] = tuple(range(3, 16))
    curve_test_trials: int = 5
    curve_repeats: int = 10
    top_pairs: int = 5
    n_jobs: int = 1
    tau_normalization: TauNormalization = "zscore"

    def __post_init__(self) -> None:
        check_seed(self.seed)
        if self.tau_normalization not in TAU_NORMALIZATIONS:
            raise ConfigError.out_of_range("tau_normalization", self.tau_normalization,
                                           f"one of {', '.join(TAU_NORMALIZATIONS)}")
        if self.n_folds < 2:
            raise ConfigError.out_of_range("n_folds", self.n_folds, "an integer >= 2")
        unknown = [f for f in self.feature_sets if f not in FEATURE_SETS]
        if unknown or not self.feature_sets:
            raise ConfigError.out_of_range(
                "feature_sets", list(self.feature_sets), f"a non-empty subset of {', '.join(FEATURE_SETS)}"
            )
        if self.curve_repeats < 0:
            raise ConfigError.out_of_range("curve_repeats", self.curve_repeats, "an integer >= 0 (0: no curve)")
        if any(n < 2 for n in self.curve_train_trials):
            raise ConfigError.out_of_range(
                "curve_train_trials", self.curve_train_trials, "training trial counts >= 2"
            )
        if self.curve_test_trials < 1:
            raise ConfigError.out_of_range("curve_test_trials", self.curve_test_trials, "an integer >= 1")
        if self.n_jobs == 0:
            raise ConfigError.out_of_range("n_jobs", self.n_jobs, "a positive number of workers or -1")


@dataclass
class ConditionData:
    """The ok trials of one condition, sorted by (object key, trial)."""

    condition: str
    objects: tuple[str, ...]  # labels of this condition, sorted keys
    frame: pd.DataFrame
    y: np.ndarray  # index into objects, shape (n,)
    n_rows: int = 0  # every row of the condition, failed trials and left-out objects included


def prepare_conditions(
    df: pd.DataFrame, settings: EvaluationSettings
) -> tuple[tuple[str, ...], dict[str, str], dict[str, ConditionData], dict[str, Any], list[str]]:
    """Split a validated table into its conditions' ok trials.

    Returns:
        (object labels in file order, source per object, the data of each condition with enough ok trials,
        the excluded rows and objects per condition, warnings).
    """
    labels = tuple(str(o) for o in pd.unique(df["object"]))
    # computations index objects in sorted-key order so that the row order of the file (which a parallel,
    # resumable collector does not fix) changes nothing but the presentation order
    canonical = tuple(sorted(labels))
    sources = {str(o): str(s) for o, s in df.groupby("object", sort=False, observed=True)["source"].first().items()}
    order = {o: i for i, o in enumerate(labels)}
    notes: list[str] = []
    unknown_status = sorted(set(df["status"]) - set(STATUSES))
    if unknown_status:
        notes.append(f"status value(s) not in workbench.protocol.results.STATUSES, excluded like failures: {unknown_status}")
    excluded: dict[str, Any] = {"rows": {}, "n_rows": {}, "objects": {}, "min_ok_trials": settings.n_folds}
    data: dict[str, ConditionData] = {}
    for condition in CONDITIONS:
        rows = df[df["condition"] == condition]
        if rows.empty:
            notes.append(f"no {condition} trials in the dataset: that condition is not evaluated")
            continue
        failed = rows[rows["status"] != "ok"]
        counts = failed.groupby(["object", "status"], sort=False, observed=True).size()
        per_object: dict[str, dict[str, int]] = {}
        for (obj, status), k in counts.items():
            per_object.setdefault(str(obj), {})[str(status)] = int(k)
        excluded["rows"][condition] = {o: per_object[o] for o in sorted(per_object, key=order.__getitem__)}
        excluded["n_rows"][condition] = int(len(failed))
        ok = rows[rows["status"] == "ok"]
        ok_counts = ok["object"].value_counts()
        present = [o for o in canonical if o in set(rows["object"])]
        too_few = {o: int(ok_counts.get(o, 0)) for o in present if ok_counts.get(o, 0) < settings.n_folds}
        excluded["objects"][condition] = too_few
        if too_few:
            notes.append(
                f"{condition}: object(s) with fewer than {settings.n_folds} ok trials left out of this condition: "
                + ", ".join(f"{o} ({k} ok)" for o, k in too_few.items())
            )
        ok = ok[~ok["object"].isin(list(too_few))]
        objects = tuple(o for o in present if o not in too_few)
        if len(objects) < 2:
            notes.append(f"{condition}: fewer than 2 objects with enough ok trials: not evaluated")
            continue
        local = {o: i for i, o in enumerate(objects)}
        ok = ok.assign(_label=ok["object"].map(local)).sort_values(["_label", "trial"], kind="stable")
        data[condition] = ConditionData(
            condition=condition, objects=objects, frame=ok.reset_index(drop=True), y=ok["_label"].to_numpy(int),
            n_rows=int(len(rows)),
        )
    if not data:
        raise DatasetError(
            "no condition has 2 or more objects with at least "
            f"{settings.n_folds} ok trials; nothing to evaluate (see the failure counts per status: "
            f"{df['status'].value_counts().to_dict()})"
        )
    return labels, sources, data, excluded, notes


# --------------------------------------------------------------------------------------------------- fitting


def fit_predict(
    X_train: np.ndarray, y_train: np.ndarray, X_test: np.ndarray, seed: int
) -> tuple[np.ndarray, float, float]:
    """StandardScaler (fitted on the training rows only) + kernel RLS; predictions on the test rows.

    BLAS runs single-threaded: parallelism comes from the joblib workers. A multi-threaded OpenBLAS on a
    machine whose cores are busy was measured 18x slower than one thread on these 300-500 sample problems.
    """
    model = make_pipeline(StandardScaler(), KernelRLSClassifier(random_state=seed))
    with threadpool_limits(limits=1, user_api="blas"):
        predicted = model.fit(X_train, y_train).predict(X_test)
    krls = model[-1]
    return predicted, float(krls.sigma_), float(krls.lam_)


#: How many ranked objects each out-of-fold prediction keeps with its score (the report's "top").
TOP_K = 5


def fit_predict_ranked(
    X_train: np.ndarray, y_train: np.ndarray, X_test: np.ndarray, seed: int
) -> tuple[np.ndarray, float, float, np.ndarray, np.ndarray]:
    """`fit_predict` plus each test row's best-scoring classes and their one-vs-all outputs.

    The prediction is the model's own `predict` (so it stays bit-identical to `fit_predict`'s); the ranking reads
    `decision_function`, whose two-class output is one column (the second class's; the first's is its opposite).

    Returns:
        (predictions (n_test,), sigma, lambda, top classes (n_test, k) as values of `y_train`, best first, their
        outputs (n_test, k)), k = min(TOP_K, number of classes).
    """
    model = make_pipeline(StandardScaler(), KernelRLSClassifier(random_state=seed))
    with threadpool_limits(limits=1, user_api="blas"):
        model.fit(X_train, y_train)
        predicted = model.predict(X_test)
        outputs = model.decision_function(X_test)
    krls = model[-1]
    if outputs.ndim == 1:
        outputs = np.column_stack([-outputs, outputs])
    k = min(TOP_K, krls.classes_.size)
    order = np.argsort(-outputs, axis=1, kind="stable")[:, :k]
    return predicted, float(krls.sigma_), float(krls.lam_), krls.classes_[order], np.take_along_axis(outputs, order, 1)


FitTask = tuple[np.ndarray, np.ndarray, np.ndarray, int]  # X_train, y_train, X_test, seed


def _run_fits(tasks: list[FitTask], n_jobs: int, fit=fit_predict) -> list[tuple]:
    if n_jobs == 1 or len(tasks) <= 1:
        return [fit(*t) for t in tasks]
    from joblib import Parallel, delayed

    return Parallel(n_jobs=n_jobs)(delayed(fit)(*t) for t in tasks)


@dataclass
class CrossValidationResult:
    """Out-of-fold predictions of one (condition, feature set) cross-validation.

    Attributes:
        condition: "stabilized" or "benchmark".
        feature_set: name in `FEATURE_SETS`.
        labels: object keys, sorted; `y_true`/`y_pred` index into it (`confusion` and `top_pairs` can present
            them in another order, e.g. the dataset's).
        y_true: true object of each trial, shape (n_trials,).
        y_pred: predicted object of each trial, shape (n_trials,).
        fold: the fold in which each trial was tested, shape (n_trials,).
        sigma: selected kernel width per fold (standardized feature units), shape (n_folds,).
        lam: selected regularization per fold, shape (n_folds,).
        trial: each row's trial index, shape (n_trials,) (pairs the conditions' rows; None if unknown).
        n_rows: every row of the condition in the dataset, failed trials included (None if unknown).
        top_index: each trial's best-scoring objects, best first, indices into `labels`, shape (n_trials, k)
            (k = min(TOP_K, n_objects); None if not recorded).
        top_score: their one-vs-all outputs, shape (n_trials, k) (None if not recorded).
    """

    condition: str
    feature_set: str
    labels: tuple[str, ...]
    y_true: np.ndarray
    y_pred: np.ndarray
    fold: np.ndarray
    sigma: np.ndarray
    lam: np.ndarray
    trial: np.ndarray | None = None
    n_rows: int | None = None
    top_index: np.ndarray | None = None
    top_score: np.ndarray | None = None

    @property
    def correct(self) -> np.ndarray:
        """Whether each trial was recognized, shape (n_trials,)."""
        return self.y_true == self.y_pred

    @property
    def fold_accuracies(self) -> np.ndarray:
        """Accuracy of each fold, shape (n_folds,)."""
        return np.array([self.correct[self.fold == k].mean() for k in range(self.sigma.size)])

    @property
    def mean(self) -> float:
        return float(self.fold_accuracies.mean())

    @property
    def std(self) -> float:
        """Sample std (ddof=1, MATLAB's `std`) of the fold accuracies."""
        return float(self.fold_accuracies.std(ddof=1))

    def confusion(self, order: Sequence[str] | None = None) -> tuple[tuple[str, ...], np.ndarray]:
        """Counts summed over the folds: row = true object, column = predicted.

        Args:
            order: object keys giving the presentation order (keys not in `labels` are skipped); None: `labels`.

        Returns:
            (labels in presentation order, counts of shape (n_objects, n_objects)).
        """
        n = len(self.labels)
        matrix = np.zeros((n, n), dtype=int)
        np.add.at(matrix, (self.y_true, self.y_pred), 1)
        if order is None:
            return self.labels, matrix
        index = {o: i for i, o in enumerate(self.labels)}
        keys = tuple(o for o in order if o in index)
        perm = [index[o] for o in keys]
        return keys, matrix[np.ix_(perm, perm)]

    def top_pairs(self, k: int, order: Sequence[str] | None = None) -> list[dict[str, Any]]:
        """The k most-confused object pairs, by symmetric count C[a, b] + C[b, a] (ties: `order`)."""
        labels, matrix = self.confusion(order)
        sym = matrix + matrix.T
        i, j = np.triu_indices(len(labels), k=1)
        counts = sym[i, j]
        ranked = np.argsort(-counts, kind="stable")
        return [
            {"objects": [labels[i[o]], labels[j[o]]], "count": int(counts[o])} for o in ranked[:k] if counts[o] > 0
        ]

    def trial_ids(self) -> list[str]:
        """Each trial's id, "<object>/<condition>/<trial>" (`workbench.data.trial_id`'s key), shape (n_trials,).

        Raises:
            ValueError: the trial indices are unknown (`trial` is None).
        """
        if self.trial is None:
            raise ValueError("trial ids need the trials' indices; this result has trial=None")
        return [f"{self.labels[y]}/{self.condition}/{int(t)}" for y, t in zip(self.y_true, self.trial)]

    def predictions(self) -> list[dict[str, Any]]:
        """Every out-of-fold prediction, one record per trial in row order (schema: docs/experiments.md).

        Returns:
            [{"trial_id", "object", "condition", "trial", "feature_set", "predicted", "correct", "fold",
            "top": [[object, output], ...]}]; "trial" is the dataset's `trial` value (None and "trial_id" None
            when unknown), "top" the best-scoring objects (at most TOP_K, outputs rounded to 4 decimals; empty
            when not recorded).
        """
        ids = self.trial_ids() if self.trial is not None else [None] * self.y_true.size
        records = []
        for i, (y, p, k) in enumerate(zip(self.y_true.tolist(), self.y_pred.tolist(), self.fold.tolist())):
            top = [] if self.top_index is None else [
                [self.labels[c], round(float(v), 4)] for c, v in zip(self.top_index[i], self.top_score[i])
            ]
            records.append({
                "trial_id": ids[i], "object": self.labels[y], "condition": self.condition,
                "trial": None if self.trial is None else int(self.trial[i]), "feature_set": self.feature_set,
                "predicted": self.labels[p], "correct": y == p, "fold": int(k), "top": top,
            })
        return records

    def to_dict(self) -> dict[str, Any]:
        return {
            "mean": self.mean,
            "std": self.std,
            "folds": self.fold_accuracies.tolist(),
            "n_trials": int(self.y_true.size),
            "n_objects": len(self.labels),
            "sigma": self.sigma.tolist(),
            "lam": self.lam.tolist(),
        }


def cross_validate(
    data: ConditionData, feature_sets: Sequence[str], *, objects: Sequence[str] | None, settings: EvaluationSettings
) -> dict[str, CrossValidationResult]:
    """Table I (objects=None) or a subset of the objects (Table II), every feature set on the same folds."""
    frame, y, labels = data.frame, data.y, data.objects
    if objects is not None:
        keep = frame["object"].isin(list(objects)).to_numpy()
        labels = tuple(o for o in data.objects if o in set(objects))
        remap = {o: i for i, o in enumerate(labels)}
        frame = frame[keep].reset_index(drop=True)
        y = frame["object"].map(remap).to_numpy(int)
    splitter = StratifiedKFold(settings.n_folds, shuffle=True, random_state=settings.seed)
    splits = list(splitter.split(np.zeros((y.size, 1)), y))
    tasks = []
    for name in feature_sets:
        X = feature_matrix(frame, name, tau=settings.tau_normalization)
        tasks.extend((X[tr], y[tr], X[te], settings.seed) for tr, te in splits)
    outputs = _run_fits(tasks, settings.n_jobs, fit=fit_predict_ranked)
    results = {}
    k_top = min(TOP_K, len(labels))
    for s, name in enumerate(feature_sets):
        y_pred = np.empty_like(y)
        fold = np.empty_like(y)
        sigma, lam = np.empty(len(splits)), np.empty(len(splits))
        top_index, top_score = np.zeros((y.size, k_top), dtype=int), np.zeros((y.size, k_top))
        for k, (_, te) in enumerate(splits):
            pred, sigma[k], lam[k], top_index[te], top_score[te] = outputs[s * len(splits) + k]
            y_pred[te], fold[te] = pred, k
        results[name] = CrossValidationResult(
            condition=data.condition, feature_set=name, labels=labels, y_true=y.copy(), y_pred=y_pred,
            fold=fold, sigma=sigma, lam=lam, trial=frame["trial"].to_numpy(int),
            n_rows=data.n_rows if objects is None else None, top_index=top_index, top_score=top_score,
        )
    return results


@dataclass
class CurveResult:
    """Accuracy versus training trials per object for one condition (all features).

    Attributes:
        condition: "stabilized" or "benchmark".
        n_train: training trials per object of each point, shape (n_points,).
        accuracies: test accuracy of each repeat and point, shape (n_repeats, n_points).
        n_test: test trials per object.
        objects: the objects the curve covers (those with enough ok trials in every condition).
    """

    condition: str
    n_train: tuple[int, ...]
    accuracies: np.ndarray
    n_test: int
    objects: tuple[str, ...] = ()

    @property
    def mean(self) -> np.ndarray:
        return self.accuracies.mean(axis=0)

    @property
    def std(self) -> np.ndarray:
        """Sample std (ddof=1) over the repeats, 0 with a single repeat."""
        if self.accuracies.shape[0] < 2:
            return np.zeros(self.accuracies.shape[1])
        return self.accuracies.std(axis=0, ddof=1)

    def to_dict(self) -> dict[str, Any]:
        return {
            "n_train": list(self.n_train),
            "mean": self.mean.tolist(),
            "std": self.std.tolist(),
            "accuracies": self.accuracies.tolist(),
            "n_test_per_object": self.n_test,
            "repeats": int(self.accuracies.shape[0]),
            "n_objects": len(self.objects),
            "objects": list(self.objects),
        }


def learning_curve(
    data: ConditionData, *, settings: EvaluationSettings, notes: list[str], objects: Sequence[str] | None = None,
    fewest: int | None = None,
) -> CurveResult | None:
    """Repeated random splits: per object, `curve_test_trials` test trials and the first n of the rest train.

    Within one repeat the test trials are the same for every n and the training sets are nested, so the curve
    shows the effect of n alone; repeats differ in their draws. `objects` restricts the curve to those objects
    (the ones with enough ok trials in every condition, so that the conditions' curves are comparable);
    `fewest` caps the points at what an object with that many ok trials can fill (default: this condition's
    fewest), so that every condition's curve has the same points.
    """
    if objects is not None:
        keep = [data.objects.index(o) for o in objects if o in data.objects]
        rows = np.flatnonzero(np.isin(data.y, keep))
        remap = {old: new for new, old in enumerate(keep)}
        data = ConditionData(condition=data.condition, objects=tuple(data.objects[k] for k in keep),
                              frame=data.frame.iloc[rows].reset_index(drop=True),
                              y=np.array([remap[v] for v in data.y[rows]]))
    if len(data.objects) < 2:
        notes.append(f"{data.condition}: fewer than 2 objects for the curve")
        return None
    fewest = min(int(np.bincount(data.y).min()), fewest if fewest is not None else np.inf)
    n_values = tuple(n for n in settings.curve_train_trials if n + settings.curve_test_trials <= fewest)
    skipped = [n for n in settings.curve_train_trials if n not in n_values]
    if skipped:
        notes.append(
            f"{data.condition}: curve points n = {skipped} skipped: the object with fewest ok trials has {fewest}, "
            f"fewer than n + {settings.curve_test_trials} test trials"
        )
    if not n_values or settings.curve_repeats == 0:
        return None
    X = feature_matrix(data.frame, "all", tau=settings.tau_normalization)
    members = [np.flatnonzero(data.y == c) for c in range(len(data.objects))]
    condition_index = CONDITIONS.index(data.condition)
    tasks, tests = [], []
    for repeat in range(settings.curve_repeats):
        rng = np.random.default_rng([settings.seed, condition_index, repeat])
        perms = [rng.permutation(m) for m in members]
        test = np.concatenate([p[: settings.curve_test_trials] for p in perms])
        for n in n_values:
            train = np.concatenate([p[settings.curve_test_trials : settings.curve_test_trials + n] for p in perms])
            tasks.append((X[train], data.y[train], X[test], settings.seed))
            tests.append(test)
    outputs = _run_fits(tasks, settings.n_jobs)
    acc = np.array([np.mean(pred == data.y[test]) for (pred, _, _), test in zip(outputs, tests)])
    return CurveResult(
        condition=data.condition,
        n_train=n_values,
        accuracies=acc.reshape(settings.curve_repeats, len(n_values)),
        n_test=settings.curve_test_trials,
        objects=tuple(data.objects),
    )
