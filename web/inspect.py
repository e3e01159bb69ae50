"""From a confusion to its grasps: what the wide view (`workbench.web.panels.inspect`) shows, made without viser.

- `TrialAddress`: a dataset's trial as the page names it, "<dataset>:<object>/<condition>/<trial>" (the address
  `?trial=...` and the "open trial" box take the same text); `resolve_trial` checks it against the server's data
  directories and the dataset (`workbench.data.trial_id.TrialId`: a trial not in the dataset, a dataset without
  its manifest are refused by name).
- `Prediction` and `predictions_of`: the per-trial out-of-fold predictions of an evaluation (the report's
  `predictions`, `workbench.learning`); `confusion_cells` groups them by (true, predicted) object, as the
  confusion matrix counts them, and `cell_markdown` lists a cell's trials.
- `outcome_markdown`: each object's trials by status (ok, dropped, unstable, ...), the failed ones with the phase
  they failed in.
- `feature_difference_markdown` and `aligned_series`: two trials compared, feature by feature and on one time axis.

Nothing here imports viser (tests/test_web_logic.py).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from workbench.core.errors import ConfigError
from workbench.core.formatting import MISSING_MARKDOWN, number
from workbench.data.trial_id import KEY_SEPARATOR, TrialId
from workbench.protocol.features import FEATURE_SET_SYMBOLS, FEATURE_SETS
from workbench.protocol.results import PHASES
from workbench.web import validation

#: The query parameter of the page's address that opens a trial: `/?trial=<dataset>:<object>/<condition>/<trial>`.
TRIAL_PARAM = "trial"
#: Separates the dataset from the trial's key in a trial address (the last one: a path may hold colons).
DATASET_SEPARATOR = ":"
#: How many of a trial's top scores a cell's list shows.
TOP_SHOWN = 3


@dataclass(frozen=True)
class TrialAddress:
    """A dataset's trial as typed: the dataset text ("" : the tab's current dataset) and the key.

    Attributes:
        dataset: the dataset path as typed, relative to the server's root or absolute ("": the current one).
        key: "object/condition/trial".
    """

    dataset: str
    key: str

    @classmethod
    def parse(cls, text: str) -> TrialAddress:
        """"<dataset>:<object>/<condition>/<trial>" or "<object>/<condition>/<trial>".

        Raises:
            ConfigError: empty, or the key is not three parts "object/condition/trial".
        """
        text = (text or "").strip()
        if not text:
            raise ConfigError("trial id is empty; expected '<dataset>:<object>/<condition>/<trial>', e.g. "
                              "'runs/web.parquet:tennis_ball/stabilized/3'")
        dataset, _, key = text.rpartition(DATASET_SEPARATOR)
        if key.count(KEY_SEPARATOR) != 2:
            raise ConfigError(f"trial id {text!r}: expected '<dataset>:<object>/<condition>/<trial>', e.g. "
                              "'runs/web.parquet:tennis_ball/stabilized/3'")
        return cls(dataset.strip(), key.strip())


def resolve_trial(text: str, *, current: Path | None, root: Path, within: Sequence[Path],
                  also: Sequence[Path] = ()) -> tuple[TrialId, pd.DataFrame, dict[str, Any]]:
    """A typed trial id checked all the way: its dataset inside the data directories, the dataset's manifest, the
    trial in it.

    Args:
        text: "<dataset>:<object>/<condition>/<trial>" (without the dataset: `current`).
        current: the tab's current dataset (None: none yet).
        root: base of relative paths.
        within: the server's data directories.
        also: single files allowed besides (the `--dataset`).

    Returns:
        (the trial's id, the dataset, the trial's row).

    Raises:
        ConfigError, AccessError, DatasetError: the id is malformed, the path outside the data directories or not
            a dataset, the dataset has no manifest, or it does not hold the trial (the message lists what it holds).
    """
    address = TrialAddress.parse(text)
    if address.dataset:
        path = validation.parse_dataset_path(address.dataset, base=root, within=within, also=also)
    elif current is not None:
        path = Path(current)
    else:
        raise ConfigError(f"trial id {text!r} names no dataset and this tab has none yet; expected "
                          "'<dataset>:<object>/<condition>/<trial>'")
    tid = TrialId.parse_key(path, address.key)
    frame, row = tid.load()
    return tid, frame, row


# ================================================================================================ predictions


@dataclass(frozen=True)
class Prediction:
    """One trial's out-of-fold prediction (an entry of the evaluation's `predictions`).

    Attributes:
        trial_id: "object/condition/trial".
        object: the true object.
        condition: "stabilized" or "benchmark".
        trial: the trial index.
        feature_set: the feature set it was predicted from.
        predicted: the predicted object.
        fold: the fold in which it was tested.
        top: the best scores, [(object, score), ...], best first (empty when not recorded).
    """

    trial_id: str
    object: str
    condition: str
    trial: int
    feature_set: str
    predicted: str
    fold: int
    top: tuple[tuple[str, float], ...] = ()

    @classmethod
    def from_dict(cls, entry: Mapping[str, Any]) -> Prediction:
        try:
            return cls(trial_id=str(entry["trial_id"]), object=str(entry["object"]),
                       condition=str(entry["condition"]), trial=int(entry["trial"]),
                       feature_set=str(entry["feature_set"]), predicted=str(entry["predicted"]),
                       fold=int(entry["fold"]),
                       top=tuple((str(k), float(s)) for k, s in (entry.get("top") or ())))
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"a prediction of the report lacks or mangles {exc}; expected the fields trial_id, "
                              "object, condition, trial, feature_set, predicted, fold (and top)") from None

    @property
    def correct(self) -> bool:
        return self.predicted == self.object


def predictions_of(report: Mapping[str, Any]) -> list[Prediction]:
    """The per-trial predictions of an evaluation report: its `predictions`, condition -> feature set -> entries
    (`workbench.learning.crossval.CrossValidationResult.predictions`); [] when it has none (an older report).
    Entries without a trial id (a table without trial indices) are left out: no trial can be opened from them."""
    nested = report.get("predictions") or {}
    entries = [e for by_set in nested.values() for es in by_set.values() for e in es]
    return [Prediction.from_dict(e) for e in entries if e.get("trial_id") is not None]


def confusion_cells(predictions: Iterable[Prediction], *, condition: str, feature_set: str
                    ) -> dict[tuple[str, str], list[Prediction]]:
    """The trials behind each cell of a confusion matrix: (true, predicted) -> its trials, by trial index."""
    cells: dict[tuple[str, str], list[Prediction]] = {}
    for p in predictions:
        if p.condition == condition and p.feature_set == feature_set:
            cells.setdefault((p.object, p.predicted), []).append(p)
    for trials in cells.values():
        trials.sort(key=lambda p: p.trial)
    return dict(sorted(cells.items()))


def cell_label(predicted: str, count: int) -> str:
    """A cell's button in its row of the confusion grid: the predicted object and how many trials."""
    return f"{predicted} ×{count}"


def cell_markdown(true: str, predicted: str, trials: Sequence[Prediction]) -> str:
    """A cell's trials: id, true and predicted object, the top scores, the fold."""
    verdict = "recognized" if true == predicted else "taken for"
    head = f"**{true}** {verdict} **{predicted}**: {len(trials)} trial{'s' if len(trials) != 1 else ''}"
    if not trials:
        return head
    rows = ["| trial | true | predicted | top scores | fold |", "|---|---|---|---|---:|"]
    for p in trials:
        top = ", ".join(f"{k} {s:+.3f}" for k, s in p.top[:TOP_SHOWN]) or MISSING_MARKDOWN
        rows.append(f"| `{p.trial_id}` | {p.object} | {p.predicted} | {top} | {p.fold} |")
    return head + "\n\n" + "\n".join(rows)


# ================================================================================================ outcomes


def failed_phase(row: Mapping[str, Any]) -> str:
    """The phase a trial failed in: the first whose end time is missing ("" when every phase ended)."""
    for phase in PHASES:
        value = row.get(f"t_{phase}_end_s")
        if value is None or not math.isfinite(float(value)):
            return phase
    return ""


def failed_trials(frame: pd.DataFrame, *, condition: str) -> list[tuple[str, str, str]]:
    """The failed trials of a condition: (trial id, status, the phase it failed in), by object and trial."""
    rows = frame[(frame["condition"] == condition) & (frame["status"] != "ok")].sort_values(["object", "trial"])
    return [(TrialId("-", str(r["object"]), condition, int(r["trial"])).key, str(r["status"]), failed_phase(r))
            for r in rows.to_dict("records")]


def outcome_markdown(frame: pd.DataFrame, *, condition: str) -> str:
    """Each object's trials of a condition by status, and the failed ones with the phase they failed in."""
    rows = frame[frame["condition"] == condition]
    if rows.empty:
        return f"_no {condition} trials in this dataset_"
    statuses = ["ok"] + sorted(set(rows["status"]) - {"ok"})
    counts = rows.groupby(["object", "status"]).size().unstack(fill_value=0)
    out = [f"**Outcomes, {condition}** (trials per status)", "",
           "| object | " + " | ".join(statuses) + " |", "|---|" + "---:|" * len(statuses)]
    for obj in sorted(counts.index):
        out.append(f"| {obj} | " + " | ".join(str(int(counts.loc[obj].get(s, 0))) for s in statuses) + " |")
    failed = failed_trials(frame, condition=condition)
    if failed:
        out += ["", "| failed trial | status | in phase |", "|---|---|---|"]
        out += [f"| `{key}` | {status} | {phase or MISSING_MARKDOWN} |" for key, status, phase in failed]
    else:
        out += ["", "_every trial of this condition is ok_"]
    return "\n".join(out)


# ================================================================================================ comparison


def feature_difference_markdown(a: Mapping[str, Any], b: Mapping[str, Any], *, feature_set: str,
                                names: tuple[str, str] = ("A", "B"), largest: int | None = None) -> str:
    """Two trials' features side by side: A, B and B - A, largest difference first.

    Args:
        a, b: feature name -> value (a dataset row or a trial's summary features).
        feature_set: the features compared (a name of `FEATURE_SETS`).
        names: the two trials' names for the header.
        largest: only this many rows (None: every feature of the set).
    """
    if feature_set not in FEATURE_SETS:
        raise ConfigError(f"unknown feature set {feature_set!r}; expected one of {', '.join(FEATURE_SETS)}")
    diffs = []
    for name in FEATURE_SETS[feature_set]:
        va, vb = float(a.get(name, math.nan)), float(b.get(name, math.nan))
        diffs.append((name, va, vb, vb - va))
    diffs.sort(key=lambda d: -abs(d[3]) if math.isfinite(d[3]) else -math.inf)
    shown = diffs if largest is None else diffs[:largest]
    head = (f"**Features {FEATURE_SET_SYMBOLS.get(feature_set, feature_set)}**: {names[0]} against {names[1]} "
            "(degrees, taxel counts), largest difference first")
    rows = ["| feature | " + f"{names[0]} | {names[1]} | {names[1]} − {names[0]} |", "|---|---:|---:|---:|"]
    for name, va, vb, d in shown:
        rows.append(f"| {name} | {number(va, '.1f', missing=MISSING_MARKDOWN)} | "
                    f"{number(vb, '.1f', missing=MISSING_MARKDOWN)} | {number(d, '+.1f', missing=MISSING_MARKDOWN)} |")
    return head + "\n\n" + "\n".join(rows)


def aligned_series(rows_a: Sequence[Mapping[str, Any]], rows_b: Sequence[Mapping[str, Any]],
                   columns: Sequence[str], *, scale: float = 1.0) -> tuple[np.ndarray, ...]:
    """Two trials' series on one time axis (s since each trial's first tick), for one overlaid plot.

    Returns:
        (t, a_1, ..., a_k, b_1, ..., b_k): t is the union of both trials' tick times; a trial's values are held
        from its last tick before t, and NaN before its first or after its last tick.
    """
    def arrays(rows: Sequence[Mapping[str, Any]]) -> tuple[np.ndarray, list[np.ndarray]]:
        if not rows:
            return np.zeros(0), [np.zeros(0) for _ in columns]
        t = np.array([float(r["t_s"]) for r in rows])
        return np.round(t - t[0], 6), [np.array([float(r.get(c, math.nan)) for r in rows]) * scale for c in columns]

    ta, ya = arrays(rows_a)
    tb, yb = arrays(rows_b)
    t = np.unique(np.concatenate([ta, tb]))  # both trials' ticks, to the microsecond
    if t.size == 0:
        t = np.zeros(1)

    def on_axis(ts: np.ndarray, ys: list[np.ndarray]) -> list[np.ndarray]:
        if ts.size == 0:
            return [np.full(t.size, np.nan) for _ in ys]
        index = np.searchsorted(ts, t, side="right") - 1
        inside = (index >= 0) & (t <= ts[-1] + 1e-12)
        return [np.where(inside, y[np.clip(index, 0, ts.size - 1)], np.nan) for y in ys]

    return (t, *on_axis(ta, ya), *on_axis(tb, yb))
