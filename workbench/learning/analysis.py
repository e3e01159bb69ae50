"""The mechanism behind the recognition results, measured on a collected dataset: `workbench analyze`.

Every figure the README and docs quote about *why* the conditions differ comes from here:

- spread: per object, the standard deviation (ddof=1) across trials of the object position alpha_o at the end of
  the stabilization (`x_alpha_stabilized_rad`), of each Theta_grasp^init channel and of tau, in both conditions,
  on the trial indices ok in both (the same operator placements); the ratio stabilized / benchmark (below 1: the
  stable-grasp model narrows the spread), how many objects have a ratio below 1 and the median ratio. The
  Theta_grasp^init summary uses the total spread sqrt(sum of the 6 channel variances) (deg), tau's the same over
  its 24 taxels, in counts and standardized within each trial (the pattern the learning sees).
- pad contact: where on each pinch fingertip's pad the contact lands after the squeeze (the taxel centroid
  along and across the finger) and how much of its spread the operator's placement explains
  (`workbench.learning.pad_contact`).
- squeeze: the deflection of the thumb and middle proximal joints from Theta_grasp^init to Theta_grasp^fin
  (deg), per object and by softness class (the mean over the class's objects of their mean deflection, so an
  object with many ok trials does not weigh more); "pinch" is the sum of the two joints' deflections.
- taxels: per fingertip (thumb, middle) after the squeeze, the total response (sum of the 12 taxels, counts),
  the active taxels (responses above `active_threshold_counts`) and the contact centroid: the response-weighted
  mean of the taxel centres along the fingertip, as a distance from the distal joint axis (mm,
  `urdf/fingertip_taxels.csv`: 10.3 mm for the first pad row to 20.9 mm for the tip taxel). "fingertip mean" is
  the mean over the two fingertips.
- outcomes: ok rate and failure statuses per object and condition, and the phase each failure happened in
  (the last phase with an end time: a failing trial stamps the end of the phase it fails in).
- wrap rank: the effective rank of the 9 Theta_wrap channels over the stabilized ok trials: the number of
  singular values of the centred (n_trials, 9) matrix whose share of the total variance (s_k^2 / sum s^2) is at
  least `rank_variance_fraction`. The wrap motors are 2 (index proximal, ring+little) plus a distal coupling, so
  9 channels carry fewer independent values.
- counters: the sensing counters per condition (`workbench.learning.counters`): fallback patches and pad-centre
  stand-ins among the reads the controller used, and the trials that decided on made-up geometry.

`workbench analyze DATASET [--json PATH] [--out DIR]` (`workbench.commands.analyze`) prints the report; `--out`
writes `analysis.txt`, `analysis.json` and the plots into DIR. docs/experiments.md ("Mechanism") describes every key. The report's text
and plots are `workbench.learning.analysis_report`'s.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pandas as pd

from workbench.core.errors import ConfigError, DatasetError
from workbench.learning.counters import sensing_counters
from workbench.learning.pad_contact import pad_contact
from workbench.protocol.features import THETA_GRASP_INIT, THETA_WRAP, TAU, normalize_tau
from workbench.objects.spec import SOFTNESS_ORDER
from workbench.protocol.results import CONDITIONS

#: The extras column holding alpha_o when Theta_grasp^init is read (`workbench.protocol.trial`).
ALPHA_COLUMN = "x_alpha_stabilized_rad"
PINCH_FINGERS = ("thumb", "middle")
#: Phases of a trial in order, with the dataset column of each one's end time.
PHASES: tuple[str, ...] = ("open", "place", "approach", "stabilize", "squeeze", "wrap")
TEXT_NAME = "analysis.txt"
JSON_NAME = "analysis.json"


@dataclass(frozen=True)
class AnalysisSettings:
    """What `analyze` measures.

    Attributes:
        active_threshold_counts: a taxel is active when its response exceeds this (counts).
        min_paired_trials: an object enters the spread comparison with at least this many trial indices ok in
            both conditions (>= 2: a standard deviation needs two values).
        rank_variance_fraction: a singular value counts towards the effective rank when its share of the
            variance is at least this fraction.
    """

    active_threshold_counts: float = 10.0
    min_paired_trials: int = 2
    rank_variance_fraction: float = 0.01

    def __post_init__(self) -> None:
        if not 0 <= self.active_threshold_counts < 255:
            raise ConfigError.out_of_range("active_threshold_counts", self.active_threshold_counts, "in [0, 255)")
        if not (isinstance(self.min_paired_trials, (int, np.integer)) and self.min_paired_trials >= 2):
            raise ConfigError.out_of_range("min_paired_trials", self.min_paired_trials, "an integer >= 2")
        if not 0 < self.rank_variance_fraction < 1:
            raise ConfigError.out_of_range("rank_variance_fraction", self.rank_variance_fraction, "in (0, 1)")


def _channel(column: str) -> str:
    """`grasp_init_thumb_1_deg` -> `thumb_1`."""
    return column.removeprefix("grasp_init_").removeprefix("wrap_").removesuffix("_deg")


def _ratio(stabilized: float, benchmark: float) -> float:
    return float(stabilized / benchmark) if benchmark > 0 else float("nan")


def _total_std(values: np.ndarray) -> float:
    """sqrt(sum of the columns' variances (ddof=1)) of (n_trials, n_channels) values: the total spread."""
    return float(np.sqrt(np.sum(np.var(values, axis=0, ddof=1))))


def _summary(ratios: list[float]) -> dict[str, Any]:
    finite = np.array([r for r in ratios if np.isfinite(r)])
    return {
        "n_objects": int(finite.size),
        "n_below_1": int((finite < 1).sum()),
        "median_ratio": float(np.median(finite)) if finite.size else float("nan"),
    }


def spread(df: pd.DataFrame, settings: AnalysisSettings = AnalysisSettings()) -> dict[str, Any]:
    """Spread of alpha_o, Theta_grasp^init and tau per object, both conditions on the same trial indices.

    Args:
        df: the dataset (one row per trial); needs `x_alpha_stabilized_rad`.
        settings: `min_paired_trials`.

    Returns:
        {"objects": {object: {"n_paired", "alpha_std_rad": {condition: std}, "alpha_ratio",
        "theta_init_std_deg": {condition: {channel: std}}, "theta_init_ratio": {channel: ratio},
        "theta_init_total_std_deg": {condition: std}, "theta_init_total_ratio", "tau_total_std_counts":
        {condition: std}, "tau_total_ratio", "tau_zscore_total_std": {condition: std}, "tau_zscore_total_ratio"}},
        "summary": {"alpha", "theta_init_total", "tau_total", "tau_zscore_total", "theta_init_<channel>":
        {"n_objects", "n_below_1", "median_ratio"}}, "left_out": {object: n_paired}}. Ratios are stabilized /
        benchmark (NaN when the benchmark's spread is 0). tau's total spread is over its 24 taxels, in counts
        and standardized within each trial as the learning sees it (`normalize_tau`).
    """
    ok = df[df["status"] == "ok"]
    objects: dict[str, Any] = {}
    left_out: dict[str, int] = {}
    channels = [_channel(c) for c in THETA_GRASP_INIT]
    for obj in sorted(ok["object"].unique()):
        rows = {c: ok[(ok["object"] == obj) & (ok["condition"] == c)].set_index("trial") for c in CONDITIONS}
        paired = sorted(set(rows["stabilized"].index) & set(rows["benchmark"].index))
        if len(paired) < settings.min_paired_trials:
            left_out[str(obj)] = len(paired)
            continue
        alpha = {c: float(rows[c].loc[paired, ALPHA_COLUMN].std(ddof=1)) for c in CONDITIONS}
        theta = {c: rows[c].loc[paired, list(THETA_GRASP_INIT)].std(ddof=1).to_numpy(float) for c in CONDITIONS}
        total = {c: float(np.sqrt(np.sum(theta[c] ** 2))) for c in CONDITIONS}
        tau = {c: rows[c].loc[paired, list(TAU)].to_numpy(float) for c in CONDITIONS}
        tau_total = {c: _total_std(tau[c]) for c in CONDITIONS}
        tau_pattern = {c: _total_std(normalize_tau(tau[c])) for c in CONDITIONS}
        objects[str(obj)] = {
            "n_paired": len(paired),
            "alpha_std_rad": alpha,
            "alpha_ratio": _ratio(alpha["stabilized"], alpha["benchmark"]),
            "theta_init_std_deg": {c: dict(zip(channels, theta[c].tolist())) for c in CONDITIONS},
            "theta_init_ratio": {ch: _ratio(s, b) for ch, s, b in zip(channels, theta["stabilized"],
                                                                       theta["benchmark"])},
            "theta_init_total_std_deg": total,
            "theta_init_total_ratio": _ratio(total["stabilized"], total["benchmark"]),
            "tau_total_std_counts": tau_total,
            "tau_total_ratio": _ratio(tau_total["stabilized"], tau_total["benchmark"]),
            "tau_zscore_total_std": tau_pattern,
            "tau_zscore_total_ratio": _ratio(tau_pattern["stabilized"], tau_pattern["benchmark"]),
        }
    summary = {
        "alpha": _summary([o["alpha_ratio"] for o in objects.values()]),
        "theta_init_total": _summary([o["theta_init_total_ratio"] for o in objects.values()]),
        "tau_total": _summary([o["tau_total_ratio"] for o in objects.values()]),
        "tau_zscore_total": _summary([o["tau_zscore_total_ratio"] for o in objects.values()]),
    }
    for ch in channels:
        summary[f"theta_init_{ch}"] = _summary([o["theta_init_ratio"][ch] for o in objects.values()])
    return {"objects": objects, "summary": summary, "left_out": left_out}


def _ok_trials_by_object(df: pd.DataFrame):
    """(condition, the condition's ok trials grouped by object, sorted) for each condition with ok trials."""
    ok = df[df["status"] == "ok"]
    for condition in CONDITIONS:
        rows = ok[ok["condition"] == condition]
        if not rows.empty:
            yield condition, rows.groupby("object", sort=True, observed=True)


def squeeze(df: pd.DataFrame, softness: Mapping[str, str]) -> dict[str, Any]:
    """Proximal deflection by the squeeze, Theta_grasp^fin - Theta_grasp^init, per object and softness class.

    Args:
        df: the dataset.
        softness: object key -> "soft", "compliant" or "hard".

    Returns:
        {condition: {"objects": {object: {"softness", "n_ok", "thumb_1_deg", "middle_1_deg", "pinch_deg"}},
        "classes": {class: {"n_objects", "thumb_1_deg", "middle_1_deg", "pinch_deg"}}}}: means over the ok
        trials (objects), then over the class's objects (classes).
    """
    out: dict[str, Any] = {}
    for condition, groups in _ok_trials_by_object(df):
        per_object: dict[str, Any] = {}
        for obj, group in groups:
            th = (group["grasp_fin_thumb_1_deg"] - group["grasp_init_thumb_1_deg"]).mean()
            mi = (group["grasp_fin_middle_1_deg"] - group["grasp_init_middle_1_deg"]).mean()
            per_object[str(obj)] = {"softness": softness[str(obj)], "n_ok": int(len(group)),
                                    "thumb_1_deg": float(th), "middle_1_deg": float(mi), "pinch_deg": float(th + mi)}
        classes: dict[str, Any] = {}
        for cls in SOFTNESS_ORDER:
            members = [v for v in per_object.values() if v["softness"] == cls]
            if members:
                classes[cls] = {"n_objects": len(members),
                                **{k: float(np.mean([m[k] for m in members]))
                                   for k in ("thumb_1_deg", "middle_1_deg", "pinch_deg")}}
        out[condition] = {"objects": per_object, "classes": classes}
    return out


def _taxel_distance_mm() -> np.ndarray:
    from workbench.sim.tactile import TAXEL_POSITIONS_M

    return -1000.0 * TAXEL_POSITIONS_M[:, 0]  # the taxel frame's -x runs from the distal joint to the tip


def taxels(df: pd.DataFrame, settings: AnalysisSettings = AnalysisSettings()) -> dict[str, Any]:
    """Total response, active taxels and contact centroid of each pinch fingertip after the squeeze.

    Args:
        df: the dataset.
        settings: `active_threshold_counts`.

    Returns:
        {condition: {"objects": {object: {"n_ok", "<finger>": {"total_counts", "active_taxels",
        "centroid_mm"}, "fingertip_mean": {...}}}, "range": {quantity: [min, max] over the objects of the
        fingertip mean}}}. The centroid is NaN for a trial whose fingertip reads nothing (left out of the mean).
    """
    distance = _taxel_distance_mm()
    out: dict[str, Any] = {}
    for condition, groups in _ok_trials_by_object(df):
        per_object: dict[str, Any] = {}
        for obj, group in groups:
            entry: dict[str, Any] = {"n_ok": int(len(group))}
            for finger in PINCH_FINGERS:
                counts = group[[c for c in TAU if c.startswith(f"tau_{finger}_")]].to_numpy(float)
                total = counts.sum(axis=1)
                with np.errstate(invalid="ignore", divide="ignore"):
                    centroid = np.where(total > 0, counts @ distance / total, np.nan)
                entry[finger] = {
                    "total_counts": float(total.mean()),
                    "active_taxels": float((counts > settings.active_threshold_counts).sum(axis=1).mean()),
                    "centroid_mm": float(np.nanmean(centroid)) if np.isfinite(centroid).any() else float("nan"),
                }
            entry["fingertip_mean"] = {k: float(np.mean([entry[f][k] for f in PINCH_FINGERS]))
                                       for k in ("total_counts", "active_taxels", "centroid_mm")}
            per_object[str(obj)] = entry
        ranges = {}
        for k in ("total_counts", "active_taxels", "centroid_mm"):
            values = [v["fingertip_mean"][k] for v in per_object.values() if np.isfinite(v["fingertip_mean"][k])]
            ranges[k] = [float(min(values)), float(max(values))] if values else [float("nan")] * 2
        out[condition] = {"objects": per_object, "range": ranges}
    return out


def _failure_phase(row: pd.Series) -> str:
    """The phase a failed trial ended in: the protocol stamps the end of the phase it fails in, so the last
    phase with an end time."""
    reached = [p for p in PHASES if np.isfinite(row[f"t_{p}_end_s"])]
    return reached[-1] if reached else PHASES[0]


def outcomes(df: pd.DataFrame) -> dict[str, Any]:
    """Ok rates and failure reasons per object and condition.

    Returns:
        {"per_condition": {condition: {"n", "n_ok", "ok_rate", "statuses": {status: k}}}, "objects": {object:
        {condition: {"n", "n_ok", "ok_rate", "failures": {status: k}, "phases": {phase: k}}}},
        "n_objects_ok_95_both": objects with an ok rate >= 95 % in every condition present}.
    """
    objects: dict[str, Any] = {}
    per_condition: dict[str, Any] = {}
    has_phases = all(f"t_{p}_end_s" in df.columns for p in PHASES)
    for condition in CONDITIONS:
        rows = df[df["condition"] == condition]
        if rows.empty:
            continue
        n_ok = int((rows["status"] == "ok").sum())
        per_condition[condition] = {"n": int(len(rows)), "n_ok": n_ok, "ok_rate": n_ok / len(rows),
                                    "statuses": {str(k): int(v) for k, v in rows["status"].value_counts().items()}}
        for obj, group in rows.groupby("object", sort=True, observed=True):
            failed = group[group["status"] != "ok"]
            k_ok = int(len(group) - len(failed))
            entry = {"n": int(len(group)), "n_ok": k_ok, "ok_rate": k_ok / len(group),
                     "failures": {str(k): int(v) for k, v in failed["status"].value_counts().sort_index().items()}}
            if has_phases:
                phases = failed.apply(_failure_phase, axis=1) if len(failed) else pd.Series(dtype=str)
                entry["phases"] = {p: int((phases == p).sum()) for p in PHASES if (phases == p).any()}
            objects.setdefault(str(obj), {})[condition] = entry
    good = [o for o, by in objects.items() if len(by) == len(per_condition)
            and all(v["ok_rate"] >= 0.95 for v in by.values())]
    return {"per_condition": per_condition, "objects": objects, "n_objects_ok_95_both": len(good)}


def wrap_rank(df: pd.DataFrame, settings: AnalysisSettings = AnalysisSettings()) -> dict[str, Any]:
    """Effective rank of the 9 Theta_wrap channels over the stabilized ok trials.

    Returns:
        {"n_trials", "singular_values_deg", "variance_fractions", "effective_rank", "threshold"}; the rank is
        None with fewer than 2 trials.
    """
    ok = df[(df["status"] == "ok") & (df["condition"] == "stabilized")]
    X = ok[list(THETA_WRAP)].to_numpy(float)
    result: dict[str, Any] = {"n_trials": int(len(X)), "channels": [_channel(c) for c in THETA_WRAP],
                              "threshold": settings.rank_variance_fraction}
    if len(X) < 2:
        return {**result, "singular_values_deg": [], "variance_fractions": [], "effective_rank": None}
    s = np.linalg.svd(X - X.mean(axis=0), compute_uv=False)
    total = float(np.sum(s**2))
    fractions = (s**2 / total) if total > 0 else np.zeros_like(s)
    return {**result, "singular_values_deg": s.tolist(), "variance_fractions": fractions.tolist(),
            "effective_rank": int((fractions >= settings.rank_variance_fraction).sum())}


def analyze(df: pd.DataFrame, *, softness: Mapping[str, str] | None = None,
            settings: AnalysisSettings = AnalysisSettings()) -> dict[str, Any]:
    """Every mechanism measurement of a dataset (module docstring), as one JSON-able dict.

    Args:
        df: one row per trial (`workbench.data.schema.validate_dataset`), with the `x_alpha_stabilized_rad`
            diagnostic column.
        softness: object key -> softness class; None reads the object catalog.
        settings: thresholds.

    Returns:
        {"spread", "pad_contact" (`workbench.learning.pad_contact.pad_contact`), "squeeze", "taxels", "outcomes", "wrap_rank", "counters"
        (`workbench.learning.counters.sensing_counters`), "settings", "n_trials", "n_objects",
        "provenance" (`workbench.learning.provenance.report_provenance` of the dataset's manifest)}.

    Raises:
        DatasetError: the table fails validation or lacks the alpha_o column.
        UnknownObjectError: `softness` is None and an object is not in the catalog.
    """
    from workbench.core.atomic import jsonable
    from workbench.data.schema import validate_dataset

    from workbench.learning.provenance import report_provenance

    validate_dataset(df)
    provenance = report_provenance(manifest=df.attrs.get("workbench"))
    if ALPHA_COLUMN not in df.columns:
        raise DatasetError(f"dataset has no {ALPHA_COLUMN!r} column; expected a dataset collected by "
                           "`workbench collect` (the protocol reports alpha_o at the end of the stabilization)")
    df = df.assign(**{c: df[c].astype(object) for c in ("object", "condition", "status")})
    objects = sorted(df["object"].unique())
    if softness is None:
        from workbench.objects.catalog import load_catalog

        catalog = load_catalog()
        softness = {o: catalog[o].softness for o in objects}
    missing = [o for o in objects if o not in softness]
    if missing:
        raise DatasetError(f"no softness class for object(s) {', '.join(missing)}; expected one of "
                           f"{', '.join(SOFTNESS_ORDER)} for every object")
    return jsonable({
        "n_trials": int(len(df)),
        "n_objects": len(objects),
        "spread": spread(df, settings),
        "pad_contact": pad_contact(df),
        "squeeze": squeeze(df, softness),
        "taxels": taxels(df, settings),
        "outcomes": outcomes(df),
        "wrap_rank": wrap_rank(df, settings),
        "counters": sensing_counters(df),
        "settings": asdict(settings),
        "provenance": provenance,
    })
