"""Where on the fingertip pad the contact lands, and how much of that the operator's placement decides.

tau is the pattern over each fingertip's 12 taxels after the squeeze, so it repeats only as far as the contact
lands on the same part of the pad. For each ok trial and pinch fingertip (thumb, middle) the contact's place on
the pad is the response-weighted centroid of the taxel centres in the taxel frame (`urdf/fingertip_taxels.csv`),
from the squeeze's averaged counts (the tau features):

- along the finger: the distance from the distal joint axis (mm; -x of the taxel frame: 10.3 mm for the first pad
  row, 14.1 mm for the second, 20.9 mm for the tip taxel);
- across the finger: the offset from the pad's midline (mm; z of the taxel frame: the side rows sit at +-3.8 mm).

`pad_contact` gives, per condition, fingertip and coordinate: the within-object spread (standard deviation over
the object's trials, ddof=1; the median over objects and each object's), the ratio stabilized / benchmark of the
spreads, and how much of the spread the operator's placement explains. The latter pools the trials of every
object, each centred on its object's mean (the objects' own positions are not the placement's doing), and fits
the coordinate on the six placement values (`PLACEMENT_COLUMNS`: the offsets dx, dy, dz in mm, along the pinch
axis, across it and up; roll, pitch and yaw in deg) by least squares: "placement_r2" is the share of the
coordinate's within-object variance the six explain together, "by_placement" each value's own share (the square
of its pooled within-object correlation) and the slope of the joint fit (mm per mm, or mm per deg). A
coordinate the stabilizer corrects keeps a small share in the stabilized condition; one it cannot correct keeps
the share it has in the benchmark. Both conditions use the trial indices ok in both (the same placements).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from workbench.protocol.features import TAU
from workbench.protocol.results import CONDITIONS, PLACEMENT_COLUMNS

__all__ = ["COORDINATES", "PINCH_FINGERS", "pad_contact", "pad_coordinates"]

PINCH_FINGERS: tuple[str, ...] = ("thumb", "middle")
#: The contact's two coordinates on the pad (mm).
COORDINATES: tuple[str, ...] = ("along_mm", "across_mm")
#: An object enters with at least this many paired ok trials (a centred fit needs more than one).
MIN_TRIALS = 3


def _taxel_coordinates_mm() -> np.ndarray:
    """(12, 2): each taxel's distance from the distal joint axis and its offset across the pad (mm)."""
    from workbench.sim.tactile import TAXEL_POSITIONS_M

    return np.column_stack([-1000.0 * TAXEL_POSITIONS_M[:, 0], 1000.0 * TAXEL_POSITIONS_M[:, 2]])


def _placement_in_display_units(rows: pd.DataFrame) -> np.ndarray:
    """(n, 6): the placement offsets in mm and its angles in deg (NaN where a table has no placement columns)."""
    if any(c not in rows.columns for c in PLACEMENT_COLUMNS):
        return np.full((len(rows), len(PLACEMENT_COLUMNS)), np.nan)
    values = rows[list(PLACEMENT_COLUMNS)].to_numpy(float)
    scale = np.array([1000.0 if c.endswith("_m") else np.degrees(1.0) for c in PLACEMENT_COLUMNS])
    return values * scale


def pad_coordinates(df: pd.DataFrame) -> pd.DataFrame:
    """The contact's place on each pinch fingertip's pad, per trial.

    Args:
        df: dataset rows with the 24 tau columns.

    Returns:
        The rows' index with columns `<finger>_<coordinate>` (mm), NaN where the fingertip read 0 counts.
    """
    coords = _taxel_coordinates_mm()
    out = {}
    for finger in PINCH_FINGERS:
        counts = df[[c for c in TAU if c.startswith(f"tau_{finger}_")]].to_numpy(float)
        total = counts.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            centroid = np.where(total[:, None] > 0, counts @ coords / total[:, None], np.nan)
        for k, name in enumerate(COORDINATES):
            out[f"{finger}_{name}"] = centroid[:, k]
    return pd.DataFrame(out, index=df.index)


def _explained(y: np.ndarray, X: np.ndarray) -> dict[str, Any]:
    """The share of y's variance X explains (y, X centred within objects already), jointly and one by one."""
    total = float(y @ y)
    names = [c.removeprefix("place_") for c in PLACEMENT_COLUMNS]
    if len(y) <= X.shape[1] or total <= 0 or not np.all(np.isfinite(X)):
        return {"placement_r2": float("nan"),
                "by_placement": {n: {"r2": float("nan"), "slope": float("nan")} for n in names}}
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    resid = y - X @ coef
    by = {}
    for j, name in enumerate(names):
        x = X[:, j]
        sxx = float(x @ x)
        r2 = float((x @ y) ** 2 / (sxx * total)) if sxx > 0 else float("nan")
        by[name] = {"r2": r2, "slope": float(coef[j])}
    return {"placement_r2": float(1.0 - (resid @ resid) / total), "by_placement": by}


def pad_contact(df: pd.DataFrame) -> dict[str, Any]:
    """Where the contact lands on each pinch fingertip's pad, its within-object spread, and the placement's share.

    Args:
        df: one row per trial (`workbench.data.schema.validate_dataset`), with the tau and placement columns.

    Returns:
        {"n_objects", "placement_recorded" (False: the table has no placement columns, the shares are NaN),
        "objects_left_out": {object: paired ok trials} (fewer than `MIN_TRIALS`), "conditions":
        {condition: {finger: {coordinate: {"mean_mm" (over the trials), "within_object_std_mm" (median over the
        objects), "objects": {object: std mm}, "placement_r2", "by_placement": {dx_m, dy_m, dz_m, roll_rad,
        pitch_rad, yaw_rad: {"r2", "slope" (mm per mm or per deg)}}, "n_trials"}}}}, "ratio": {finger:
        {coordinate: median over the objects of the stabilized / benchmark spread}}} (module docstring).
    """
    ok = df[df["status"] == "ok"]
    rows = {c: ok[ok["condition"] == c] for c in CONDITIONS}
    paired: dict[str, list] = {}
    left_out: dict[str, int] = {}
    for obj in sorted(ok["object"].astype(object).unique()):
        trials = [set(r.loc[r["object"] == obj, "trial"]) for r in rows.values()]
        both = sorted(set.intersection(*trials)) if all(trials) else []
        if len(both) >= MIN_TRIALS:
            paired[str(obj)] = both
        else:
            left_out[str(obj)] = len(both)
    conditions: dict[str, Any] = {}
    spreads: dict[str, dict[str, dict[str, dict[str, float]]]] = {}
    for condition, part in rows.items():
        keep = part[[str(o) in paired and t in paired[str(o)] for o, t in zip(part["object"], part["trial"])]]
        if keep.empty:
            continue
        coords = pad_coordinates(keep)
        place = _placement_in_display_units(keep)
        objects = keep["object"].astype(object).map(str).to_numpy()
        per_finger: dict[str, Any] = {}
        for finger in PINCH_FINGERS:
            per_coord: dict[str, Any] = {}
            for name in COORDINATES:
                values = coords[f"{finger}_{name}"].to_numpy(float)
                fine = np.isfinite(values)
                ys, xs, stds = [], [], {}
                for obj in sorted(set(objects)):
                    sel = (objects == obj) & fine
                    if sel.sum() < 2:
                        continue
                    stds[obj] = float(np.std(values[sel], ddof=1))
                    ys.append(values[sel] - values[sel].mean())
                    xs.append(place[sel] - place[sel].mean(axis=0))
                y = np.concatenate(ys) if ys else np.zeros(0)
                X = np.concatenate(xs) if xs else np.zeros((0, len(PLACEMENT_COLUMNS)))
                per_coord[name] = {
                    "mean_mm": float(np.mean(values[fine])) if fine.any() else float("nan"),
                    "within_object_std_mm": float(np.median(list(stds.values()))) if stds else float("nan"),
                    "objects": stds, "n_trials": int(fine.sum()), **_explained(y, X),
                }
                spreads.setdefault(finger, {}).setdefault(name, {})[condition] = stds
            per_finger[finger] = per_coord
        conditions[condition] = per_finger
    ratio: dict[str, dict[str, float]] = {}
    for finger, by_name in spreads.items():
        for name, by_condition in by_name.items():
            s, b = by_condition.get("stabilized", {}), by_condition.get("benchmark", {})
            ratios = [s[o] / b[o] for o in s if o in b and b[o] > 0]
            ratio.setdefault(finger, {})[name] = float(np.median(ratios)) if ratios else float("nan")
    return {"n_objects": len(paired), "objects_left_out": left_out, "conditions": conditions, "ratio": ratio,
            "placement_recorded": all(c in df.columns for c in PLACEMENT_COLUMNS)}
