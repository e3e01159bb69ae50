"""Same seed, same bits: fixed trials against their committed fingerprints (tests/data/same_results.json).

- 28 trials: 7 objects (spheres, cans, foam, a box, a plush toy) x 2 conditions x seeds 0 and 1, each one's
  dataset row, and the time series of every seed-0 trial (every recorded channel at every control tick);
- the trials that once told CPUs apart (README, "Same seed, same bits"): the committed stable-grasp
  demonstration 0 (the apple) judged again gives its recorded d; collection seed 0's stabilized duck trial 19;
  six trials (apple, tomato soup can, sponge; both conditions; seed 3). On a CPU with AVX-512, run them with
  numpy's AVX-512 kernels off too: `NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL" python -m pytest
  tests/test_same_results.py` (`workbench.core.libm` and `workbench._pin_blas_kernels` say why both pass).

A refactor or speed-up that must not change results passes these unchanged; `tests/fingerprint.py` says how to
write the fingerprints again after a change that is meant to change results.
"""

from __future__ import annotations

import pandas as pd
import pytest

from fingerprint import canonical, check, trial_fingerprint
from workbench.data.dataset import trial_seed
from workbench.protocol.trial import run_trial

KEYS = ("tennis_ball", "tomato_soup_can", "sponge", "golf_ball", "plush_toy", "rubiks_cube", "potted_meat_can")
CONDITIONS = ("stabilized", "benchmark")


@pytest.mark.slow
def test_the_28_trials_and_their_series_are_bit_identical():
    now = {f"{key}/{condition}/{seed}": trial_fingerprint(run_trial(key, condition, seed, record_series=seed == 0))
           for key in KEYS for condition in CONDITIONS for seed in (0, 1)}
    check("same_results", now)


@pytest.mark.slow
def test_the_trials_that_told_cpus_apart_are_bit_identical():
    from workbench.protocol.demonstrate import judge_candidate
    from workbench.protocol.stable_grasp import DEFAULT_MODEL, OUTPUT_MOTORS

    row = pd.read_csv(DEFAULT_MODEL.parent / "demonstrations.csv").iloc[0]
    theta = {m: float(row[f"{m}_rad"]) for m in OUTPUT_MOTORS}
    judged = judge_candidate(row.object, int(row.placement_seed), float(row.alpha_ref_rad), theta)
    assert judged["d_m"] == float(row.d_m), f"demonstration 0 ({row.object}): d {judged['d_m']!r} m, {row.d_m!r} recorded"
    assert judged["stable"]
    now = {"demonstration 0": {k: canonical(v) for k, v in judged.items()},
           "rubber_duck/stabilized/trial 19 of seed 0":
               trial_fingerprint(run_trial("rubber_duck", "stabilized", trial_seed(0, "rubber_duck", 19)))}
    for key in ("apple", "tomato_soup_can", "sponge"):
        for condition in CONDITIONS:
            now[f"{key}/{condition}/3"] = trial_fingerprint(run_trial(key, condition, 3))
    check("cpu_bits", now)
