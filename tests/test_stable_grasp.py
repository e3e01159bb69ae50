"""The committed stable-grasp model and its demonstrations: regenerable, and sensible."""

import numpy as np
import pandas as pd
import pytest

from workbench.commands.cli import main
from workbench.protocol.demonstrate import CANDIDATE_RANGES, judge_candidate
from workbench.protocol.stable_grasp import DEFAULT_MODEL, OUTPUT_MOTORS, StableGraspModel
from workbench.core.errors import WorkbenchError

DEMOS = DEFAULT_MODEL.parent / "demonstrations.csv"


def test_committed_model_predicts_within_the_demonstrated_ranges():
    model = StableGraspModel.load()
    demos = pd.read_csv(DEMOS)
    for d in np.linspace(demos.d_m.min(), demos.d_m.max(), 7):
        pred = model.predict(d)
        lo, hi = CANDIDATE_RANGES["alpha_ref_rad"]
        assert lo - 0.05 <= pred.alpha_ref_rad <= hi + 0.05
        for m in OUTPUT_MOTORS:
            lo, hi = CANDIDATE_RANGES[m]
            assert lo - 0.1 <= pred.theta_np_rad[m] <= hi + 0.1


@pytest.mark.slow
def test_a_committed_demonstration_is_judged_stable_again():
    # On the machine that made the demonstrations this is the same trial bit for bit; another CPU or other
    # releases of the numerical libraries change last bits that the trial's contact dynamics grow (README,
    # "Results"). On a second machine d, the model's input, came out 3.4 um apart; the object's move under the
    # perturbation push, 0.40 mm against 0.32: what that move decides, the stability, must agree.
    demos = pd.read_csv(DEMOS)
    row = demos.iloc[0]
    theta = {m: float(row[f"{m}_rad"]) for m in OUTPUT_MOTORS}
    judged = judge_candidate(row.object, int(row.placement_seed), float(row.alpha_ref_rad), theta)
    assert judged["stable"]
    assert judged["d_m"] == pytest.approx(row.d_m, abs=5e-5)


def test_committed_demonstrations_use_the_demonstration_seed_domain():
    # the model must not be fitted on the placements of evaluation trials (issue 12)
    from workbench.data.dataset import trial_seed

    demos = pd.read_csv(DEMOS)
    for obj, seeds in demos.groupby("object")["placement_seed"]:
        allowed = {trial_seed(0, obj, k, domain="demonstration") for k in range(10)}
        assert set(seeds.astype(int)) <= allowed, obj
        assert not set(seeds.astype(int)) & {trial_seed(0, obj, k) for k in range(100)}, obj


@pytest.mark.slow
def test_an_unreachable_target_is_not_stable():
    demos = pd.read_csv(DEMOS)
    row = demos.iloc[0]
    theta = {"thumb_opposition": 1.57, "thumb_distal": 0.0, "middle_distal": 0.0}
    judged = judge_candidate(row.object, int(row.placement_seed), 2.2, theta)  # alpha far outside the hand's range
    assert not judged["stable"]


def test_missing_model_is_a_clear_error(tmp_path):
    with pytest.raises(WorkbenchError, match="workbench demonstrate"):
        StableGraspModel.load(tmp_path / "none.json")


def test_demonstrate_refuses_unknown_objects(capsys):
    assert main(["demonstrate", "--objects", "golf_bal"]) == 2
    assert "unknown object 'golf_bal'" in capsys.readouterr().err
