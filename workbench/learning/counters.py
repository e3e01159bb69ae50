"""What the trials decided on that the sensors did not measure: the sensing counters of a dataset, per condition.

Every trial counts (`workbench.protocol.trial.ScriptedProtocol.counters`, docs/dataset.md): `x_tactile_fallbacks`,
the reads of a fingertip the controller used whose force went on the fallback patch (the solver reported force
where the object's geometry found no intrusion into the cover); `x_no_contact_reads`, the reads of the thumb or
middle fingertip after both first touched that summed to 0 counts, so that the pad centre stood in for the contact
point; and `x_made_up_geometry` (0 or 1), whether such a pad-centre alpha_o or d steered the hand.
`sensing_counters` sums them per condition, counts the marked trials (and how many of them are ok, so enter the
recognition), and names the objects with the most; `workbench evaluate` and `workbench analyze` report it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from workbench.protocol.results import CONDITIONS

__all__ = ["COUNTER_COLUMNS", "MARK_COLUMN", "format_counters", "sensing_counters"]

#: The per-trial counts, by dataset column.
COUNTER_COLUMNS: tuple[str, ...] = ("x_tactile_fallbacks", "x_no_contact_reads")
#: The per-trial mark: 1.0 when a decision used a pad-centre contact point.
MARK_COLUMN = "x_made_up_geometry"
#: How many objects each "most" list names.
TOP_OBJECTS = 5
#: How many marked trials the text names (the JSON lists them all).
MARKED_SHOWN = 10


def _name(column: str) -> str:
    return column.removeprefix("x_")


def sensing_counters(df: pd.DataFrame, *, top: int = TOP_OBJECTS) -> dict[str, Any]:
    """The sensing counters of a dataset: totals per condition, the marked trials, the objects with the most.

    Args:
        df: one row per trial, with the `COUNTER_COLUMNS` and `MARK_COLUMN` (a dataset collected before they
            existed has none of them: the result says so and holds nothing else).
        top: how many objects each "most" list names (those with a count of 0 are left out).

    Returns:
        {"recorded": True, "per_condition": {condition: {"n_trials" (rows with counts), "n_uncounted" (rows
        without: collected before the counters), "tactile_fallbacks", "no_contact_reads" (totals), "n_trials_with_fallbacks", "n_trials_with_no_contact_reads", "n_marked" (trials marked
        `made_up_geometry`), "n_marked_ok" (of them, ok: they enter the recognition)}}, "most": {"tactile_fallbacks",
        "no_contact_reads", "made_up_geometry": [[object, total over both conditions], ...] (largest first, ties
        by name)}, "marked": [[object, condition, trial], ...]}; or {"recorded": False, "missing": [columns]}.
    """
    columns = COUNTER_COLUMNS + (MARK_COLUMN,)
    missing = [c for c in columns if c not in df.columns]
    if missing:
        return {"recorded": False, "missing": missing}
    values = df[list(columns)].apply(pd.to_numeric, errors="coerce")
    # a row without counts (a part collected before the counters, in a resumed collection) is left out, and said so
    counted = values.notna().all(axis=1)
    rows = pd.concat([df[["object", "condition", "status"]].astype(object), values.fillna(0.0)], axis=1)
    rows = rows[counted.to_numpy()]
    if "trial" in df.columns:
        rows["trial"] = df["trial"]
    per_condition: dict[str, Any] = {}
    for condition in CONDITIONS:
        part = rows[rows["condition"] == condition]
        n_rows = int((df["condition"].astype(object) == condition).sum())
        if n_rows == 0:
            continue
        marked = part[MARK_COLUMN] > 0
        per_condition[condition] = {
            "n_trials": int(len(part)),
            "n_uncounted": n_rows - int(len(part)),
            **{_name(c): int(part[c].sum()) for c in COUNTER_COLUMNS},
            **{f"n_trials_with_{_name(c)}": int((part[c] > 0).sum()) for c in COUNTER_COLUMNS},
            "n_marked": int(marked.sum()),
            "n_marked_ok": int((marked & (part["status"] == "ok")).sum()),
        }
    most: dict[str, list] = {}
    for column in columns:
        totals = rows.groupby("object", sort=True)[column].sum()
        totals = totals[totals > 0]
        ranked = sorted(totals.items(), key=lambda kv: (-kv[1], str(kv[0])))[:top]
        most[_name(column)] = [[str(obj), int(np.rint(total))] for obj, total in ranked]
    flagged = rows[rows[MARK_COLUMN] > 0]
    marked = sorted(([str(r.object), str(r.condition), int(r.trial) if "trial" in rows else None]
                     for r in flagged.itertuples(index=False)),
                    key=lambda m: (CONDITIONS.index(m[1]) if m[1] in CONDITIONS else len(CONDITIONS), m[0],
                                   -1 if m[2] is None else m[2]))
    return {"recorded": True, "per_condition": per_condition, "most": most, "marked": marked}


def format_counters(counters: dict[str, Any] | None) -> list[str]:
    """Text lines of a `sensing_counters` result (a block of the evaluation's and the analysis' reports)."""
    title = "Sensing counters (reads the controller used: fallback patches; pad centres standing in after contact)"
    if not counters or not counters.get("recorded"):
        missing = ", ".join((counters or {}).get("missing", ())) or "the counter columns"
        return [title, f"  not recorded: the dataset has no {missing} (collected before the counters existed)"]
    lines = [title]
    for condition, c in counters["per_condition"].items():
        lines.append(f"  {condition}: {c['tactile_fallbacks']} fallback reads in {c['n_trials_with_tactile_fallbacks']}"
                     f" of {c['n_trials']} trials, {c['no_contact_reads']} no-contact reads in "
                     f"{c['n_trials_with_no_contact_reads']}; {c['n_marked']} trials decided on made-up geometry "
                     f"({c['n_marked_ok']} of them ok)"
                     + (f"; {c['n_uncounted']} rows without counts (collected before them)" if c["n_uncounted"] else ""))
    for key, label in (("tactile_fallbacks", "fallback reads"), ("no_contact_reads", "no-contact reads"),
                       ("made_up_geometry", "marked trials")):
        ranked = counters["most"][key]
        lines.append(f"  most {label}: " + (", ".join(f"{o} {n}" for o, n in ranked) if ranked else "none"))
    marked = counters["marked"]
    if marked:
        shown = ", ".join(f"{o}/{c}/{t}" for o, c, t in marked[:MARKED_SHOWN])
        lines.append(f"  marked trials (object/condition/trial): {shown}"
                     + (f" and {len(marked) - MARKED_SHOWN} more" if len(marked) > MARKED_SHOWN else ""))
    return lines
