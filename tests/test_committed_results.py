"""The committed held-out results are this code's: trials of docs/results/replicate's datasets, rerun from each
dataset's own manifest (`workbench.data.reopen.rerun`, what `workbench trial --from` does), give their rows'
status and 45 features bit for bit. A change of the physics or the protocol that moves any trial fails here
until the replicate is run again and committed (the README's headline comes from it)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from workbench.data.reopen import rerun
from workbench.data.trial_id import TrialId

REPLICATE = Path(__file__).resolve().parents[1] / "docs" / "results" / "replicate"


def _picks() -> list[tuple[str, str, str, int]]:
    """Per committed collection: a meshed object, a soft one and a primitive, alternating conditions, and every
    collection's first failed trial (a drop is the physics' most sensitive outcome)."""
    picks = []
    datasets = sorted(REPLICATE.glob("seed-*/dataset.parquet"))
    objects = ("potted_meat_can", "sponge", "tennis_ball", "apple", "plush_toy", "rubiks_cube", "yellow_cup")
    for k, dataset in enumerate(datasets):
        frame = pd.read_parquet(dataset, columns=["object", "condition", "trial", "status"])
        for j in range(3):
            key = objects[(3 * k + j) % len(objects)]
            condition = ("stabilized", "benchmark")[(k + j) % 2]
            picks.append((dataset.parent.name, key, condition, (7 * k + 3 * j) % 20))
        failed = frame[frame["status"] != "ok"]
        if len(failed):
            row = failed.iloc[0]
            picks.append((dataset.parent.name, str(row["object"]), str(row["condition"]), int(row["trial"])))
    return picks


def test_the_replicate_is_committed_with_its_datasets():
    import json

    data = json.loads((REPLICATE / "replicate.json").read_text(encoding="utf-8"))
    folders = sorted(p.parent.name for p in REPLICATE.glob("seed-*/dataset.parquet"))
    assert folders == [f"seed-{s}" for s in data["collections"]] and len(folders) >= 5
    for folder in folders:
        frame = pd.read_parquet(REPLICATE / folder / "dataset.parquet", columns=["object", "condition"])
        assert len(frame) == 30 * 20 * 2 and frame["object"].nunique() == 30


@pytest.mark.slow
@pytest.mark.parametrize("folder,object_key,condition,trial", _picks())
def test_a_committed_replicate_trial_reruns_bit_for_bit(folder, object_key, condition, trial):
    again = rerun(TrialId(REPLICATE / folder / "dataset.parquet", object_key, condition, trial), record_series=False)
    assert again.matches_dataset, (f"{folder} {object_key}/{condition}/{trial}: {again.row['status']} in the "
                                   f"dataset, {again.result.status} now; largest difference {again.largest_difference}")
