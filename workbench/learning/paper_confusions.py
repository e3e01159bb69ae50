"""The object pairs the paper names as confused, and whether its account of what separates them reproduces.

The paper (docs/method.md) names five confusions and the feature that resolves each: tennis ball / tea box and
sponge / soft soccer ball look alike at the first contact (Theta_grasp^init) and are told apart by the squeeze
(Theta_grasp); soft soccer ball / water bottle and yellow cup / gelatin box by the wrap (Theta_wrap, which only
the theta_all and all feature sets contain, so theta_all against theta_grasp); chips can / tomato soup can are
confused on the tactile pattern tau and separated by the encoders (theta_all).

The counts are derived from the evaluation's per-trial predictions (`CrossValidationResult.predictions`, the
report's "predictions"), so a saved report.json can be re-read: the count of a pair on a feature set is the
number of its trials predicted as the other object of the pair, both ways (the symmetric confusion count
C[a, b] + C[b, a] of `CrossValidationResult.top_pairs`).

Criterion (`REPRODUCES`): a pair reproduces when it is confused on the paper's feature set (count >= 1) and the
resolving feature set has at most half as many confusions of it. Statuses: "reproduces"; "not confused" (count
0 on the paper's set: the confusion itself is absent); "not resolved" (confused, but the resolving set keeps
more than half); "not collected" (an object is not in the dataset); "left out" (in the dataset but not evaluated
in this condition: too few ok trials); "not evaluated" (a needed feature set was not run).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from workbench.protocol.features import FEATURE_SET_LABELS

__all__ = ["PAPER_PAIRS", "PaperPair", "REPRODUCES", "STATUSES", "aggregate_paper_confusions", "format_paper_confusions",
           "paper_confusions"]

#: The criterion, as the report states it.
REPRODUCES = ("confused on the paper's feature set (count >= 1) and at most half as many confusions on the "
              "resolving one")
STATUSES = ("reproduces", "not confused", "not resolved", "not collected", "left out", "not evaluated")


@dataclass(frozen=True)
class PaperPair:
    """One confusion the paper names.

    Attributes:
        objects: the two catalog keys.
        confused_on: the feature set on which the paper sees them confused.
        resolved_by: the feature set that, in the paper, separates them.
        mechanism: what the paper credits for the separation.
    """

    objects: tuple[str, str]
    confused_on: str
    resolved_by: str
    mechanism: str


PAPER_PAIRS: tuple[PaperPair, ...] = (
    PaperPair(("tennis_ball", "tea_box"), "theta_grasp_init", "theta_grasp", "the squeeze (Theta_grasp)"),
    PaperPair(("sponge", "soft_soccer_ball"), "theta_grasp_init", "theta_grasp", "the squeeze (Theta_grasp)"),
    PaperPair(("soft_soccer_ball", "water_bottle"), "theta_grasp", "theta_all", "the wrap (Theta_wrap)"),
    PaperPair(("yellow_cup", "gelatin_box"), "theta_grasp", "theta_all", "the wrap (Theta_wrap)"),
    PaperPair(("chips_can", "tomato_soup_can"), "tau", "theta_all", "the encoders (theta_all)"),
)


def _status(counts: Mapping[str, int], pair: PaperPair) -> str:
    if pair.confused_on not in counts or pair.resolved_by not in counts:
        return "not evaluated"
    before, after = counts[pair.confused_on], counts[pair.resolved_by]
    if before == 0:
        return "not confused"
    return "reproduces" if 2 * after <= before else "not resolved"


def paper_confusions(predictions: Mapping[str, Mapping[str, Sequence[Mapping[str, Any]]]], *,
                     labels: Sequence[str] | None = None,
                     pairs: Sequence[PaperPair] = PAPER_PAIRS) -> dict[str, Any]:
    """The paper's pairs counted in the per-trial predictions.

    Args:
        predictions: condition -> feature set -> records with "object", "predicted", "trial_id" (the report's
            "predictions").
        labels: the dataset's object keys (None: the objects found in the predictions); an object of a pair not
            among them is "not collected", one among them but absent from a condition "left out".
        pairs: the pairs (default the paper's).

    Returns:
        {"criterion", "pairs": [{"objects", "confused_on", "resolved_by", "mechanism", "conditions": {condition:
        {"status", "reproduces" (bool, None unless confused-and-evaluated or reproducing), "n_trials" (the
        pair's trials), "counts": {feature set: count}, "confused_trials": {feature set: [trial ids]}}}}]}.
    """
    seen = {str(r["object"]) for per_set in predictions.values() for records in per_set.values() for r in records}
    dataset = set(labels) if labels is not None else seen
    out_pairs = []
    for pair in pairs:
        a, b = pair.objects
        entry: dict[str, Any] = {"objects": [a, b], "confused_on": pair.confused_on, "resolved_by": pair.resolved_by,
                                 "mechanism": pair.mechanism, "conditions": {}}
        for condition, per_set in predictions.items():
            present = {str(r["object"]) for records in per_set.values() for r in records}
            if a not in dataset or b not in dataset:
                entry["conditions"][condition] = {"status": "not collected", "reproduces": None, "n_trials": 0,
                                                  "counts": {}, "confused_trials": {}}
                continue
            if a not in present or b not in present:
                entry["conditions"][condition] = {"status": "left out", "reproduces": None, "n_trials": 0,
                                                  "counts": {}, "confused_trials": {}}
                continue
            counts, trials, n_trials = {}, {}, 0
            for name, records in per_set.items():
                mine = [r for r in records if r["object"] in (a, b)]
                n_trials = len(mine)
                wrong = [r for r in mine if r["predicted"] == (b if r["object"] == a else a)]
                counts[name] = len(wrong)
                trials[name] = [r["trial_id"] for r in wrong]
            status = _status(counts, pair)
            entry["conditions"][condition] = {
                "status": status,
                "reproduces": {"reproduces": True, "not resolved": False, "not confused": False}.get(status),
                "n_trials": n_trials, "counts": counts, "confused_trials": trials,
            }
        out_pairs.append(entry)
    return {"criterion": REPRODUCES, "pairs": out_pairs}


def aggregate_paper_confusions(per_collection: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The paper's pairs over several independent collections (`workbench replicate`).

    Args:
        per_collection: one `paper_confusions` result per collection, same pairs in the same order.

    Returns:
        {"criterion", "n_collections", "pairs": [{"objects", "confused_on", "resolved_by", "mechanism",
        "conditions": {condition: {"status" (of the summed counts), "reproduces", "n_trials" (summed),
        "counts" (summed per feature set), "per_collection": {feature set: [count of each collection]},
        "statuses": [each collection's status], "n_reproduce" (collections whose counts reproduce)}}}]}.
    """
    if not per_collection:
        raise ValueError("aggregate_paper_confusions needs at least one collection's paper_confusions")
    first = per_collection[0]["pairs"]
    pairs = []
    for i, head in enumerate(first):
        pair = PaperPair(tuple(head["objects"]), head["confused_on"], head["resolved_by"], head["mechanism"])
        entry = {k: head[k] for k in ("objects", "confused_on", "resolved_by", "mechanism")}
        entry["conditions"] = {}
        conditions = list(dict.fromkeys(c for pc in per_collection for c in pc["pairs"][i]["conditions"]))
        for condition in conditions:
            cells = [pc["pairs"][i]["conditions"].get(condition) for pc in per_collection]
            statuses = [c["status"] if c is not None else "left out" for c in cells]
            counted = [c for c in cells if c is not None and c["counts"]]
            names = list(dict.fromkeys(n for c in counted for n in c["counts"]))
            per = {n: [c["counts"][n] if c is not None and n in c["counts"] else None for c in cells] for n in names}
            summed = {n: sum(v for v in per[n] if v is not None) for n in names}
            if not counted:
                status = "not collected" if all(s == "not collected" for s in statuses) else "left out"
            else:
                status = _status(summed, pair)
            entry["conditions"][condition] = {
                "status": status,
                "reproduces": {"reproduces": True, "not resolved": False, "not confused": False}.get(status),
                "n_trials": sum(c["n_trials"] for c in counted), "counts": summed, "per_collection": per,
                "statuses": statuses, "n_reproduce": sum(s == "reproduces" for s in statuses),
            }
        pairs.append(entry)
    return {"criterion": REPRODUCES, "n_collections": len(per_collection), "pairs": pairs}


def format_paper_confusions(data: Mapping[str, Any]) -> list[str]:
    """Text lines of a `paper_confusions` (or aggregated) result: one line per pair and condition."""
    n = data.get("n_collections")
    lines = [f"The paper's confusions (trials of one object predicted as the other, both ways"
             + (f", summed over {n} collections" if n else "") + f"; reproduces: {data['criterion']})"]
    for p in data["pairs"]:
        a, b = p["objects"]
        for condition, c in p["conditions"].items():
            head = f"  {condition:11} {a + '/' + b:32}"
            if not c["counts"]:
                lines.append(f"{head} {c['status']}")
                continue
            before, after = (FEATURE_SET_LABELS[p[k]] for k in ("confused_on", "resolved_by"))
            shift = (f"{before} {c['counts'].get(p['confused_on'], '-')} -> {after} "
                     f"{c['counts'].get(p['resolved_by'], '-')}")
            every = ", ".join(f"{FEATURE_SET_LABELS[k]} {v}" for k, v in c["counts"].items())
            tally = f"; {c['n_reproduce']}/{n} collections reproduce" if n else ""
            lines.append(f"{head} {shift:30} {c['status']:13} by {p['mechanism']} ({c['n_trials']} trials: "
                         f"{every}{tally})")
    return lines
