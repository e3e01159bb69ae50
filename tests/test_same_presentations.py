"""Same seed, same presentations: the operator's presentation of every catalog object against its committed
fingerprint (tests/data/same_presentations.json).

A HandEnv is reset for trials 0..4 of collection seed 0 (the evaluation trials' seeds, as `workbench collect`
derives them): each presented pose (position m, orientation xyzw), the move the operator needed (m; NaN: no
presentation fitted) and whether the pinch is antipodal. No trial is run, only the hand's kinematic preview.
"""

from __future__ import annotations

import pytest

from fingerprint import canonical, check
from workbench.data.dataset import trial_seed
from workbench.objects.catalog import open_catalog
from workbench.sim.env import HandEnv

TRIALS = 5


@pytest.mark.slow
def test_every_objects_presentations_are_bit_identical():
    now = {}
    with HandEnv() as env:
        for spec in open_catalog(None):
            for k in range(TRIALS):
                _, info = env.reset(object_key=spec.key, seed=trial_seed(0, spec.key, k), observe=False)
                pos, orn = info["presented_pose"]
                now[f"{spec.key}/{k}"] = canonical({"pose": [*map(float, pos), *map(float, orn)],
                                                    "move_m": float(info["presentation_move_m"]),
                                                    "antipodal": bool(info.get("presentation_antipodal", False))})
    check("same_presentations", now)
