"""Recognition of one trial after each phase, from the features available by then."""

import numpy as np
import pandas as pd
import pytest

from workbench.core.errors import ConfigError, DatasetError
from workbench.protocol.features import FEATURE_COLUMNS, FEATURE_SETS, THETA_GRASP_INIT
from workbench.learning.recognition import PHASE_FEATURE_SETS, Recognizer

OBJECTS = ("apple", "orange", "tennis_ball", "tea_box", "sponge", "plum")


def make_trials(*, n_trials: int, seed: int) -> pd.DataFrame:
    """Each object a random feature mean, trials scattered around it (both conditions, all ok)."""
    rng = np.random.default_rng(seed)
    centres = rng.normal(scale=1.0, size=(len(OBJECTS), len(FEATURE_COLUMNS)))
    rows = []
    for condition in ("stabilized", "benchmark"):
        for k, obj in enumerate(OBJECTS):
            for t in range(n_trials):
                features = centres[k] + 0.4 * rng.normal(size=len(FEATURE_COLUMNS))
                rows.append({"object": obj, "source": "extra" if obj in ("tea_box",) else "ycb",
                             "condition": condition, "trial": t, "seed": t, "status": "ok",
                             **dict(zip(FEATURE_COLUMNS, features))})
    df = pd.DataFrame(rows)
    return df.astype({c: "string" for c in ("object", "source", "condition", "status")})


@pytest.fixture(scope="module")
def trials():
    return make_trials(n_trials=12, seed=5)


@pytest.fixture(scope="module")
def recognizer(trials):
    train = trials[trials["trial"] < 10]  # trials 10 and 11 of every object are never seen
    return Recognizer.fit(train, condition="stabilized")


def test_unseen_trials_are_recognized_after_each_phase(trials, recognizer):
    held = trials[(trials["condition"] == "stabilized") & (trials["trial"] >= 10)]
    assert recognizer.labels == tuple(sorted(OBJECTS)) and recognizer.n_trials == {o: 10 for o in OBJECTS}
    for _, row in held.iterrows():
        for phase in PHASE_FEATURE_SETS:
            top = recognizer.after_phase(phase, row.to_dict())
            assert len(top) == 5 and top[0][0] == row["object"], (phase, row["object"], top)
            scores = [s for _, s in top]
            assert scores == sorted(scores, reverse=True)
    # all objects, best first; the predicted object is the pipeline's own prediction
    row = held.iloc[0]
    everything = recognizer.scores(row.to_dict(), feature_set="all")
    assert sorted(o for o, _ in everything) == sorted(OBJECTS)
    model = recognizer.models["all"]
    assert everything[0][0] == model.predict(row[list(FEATURE_COLUMNS)].to_numpy(float)[None])[0]


def test_after_stabilize_only_theta_grasp_init_is_needed(trials, recognizer):
    row = trials[(trials["condition"] == "stabilized") & (trials["trial"] == 11)].iloc[2]
    only = {c: row[c] for c in THETA_GRASP_INIT}
    assert recognizer.after_phase("stabilize", only, k=3)[0][0] == row["object"]
    with pytest.raises(ConfigError, match=r"'theta_grasp' needs 12 finite features; missing or not finite: "
                                          r"grasp_fin_thumb_1_deg"):
        recognizer.after_phase("squeeze", only)
    with pytest.raises(ConfigError, match=r"phase 'approach' completes no feature set"):
        recognizer.after_phase("approach", only)
    with pytest.raises(ConfigError, match=r"no model for feature set 'tau'"):
        recognizer.top_k(only, feature_set="tau")


def test_fit_checks_its_input(trials):
    with pytest.raises(ConfigError, match="unknown condition 'both'"):
        Recognizer.fit(trials, condition="both")
    with pytest.raises(ConfigError, match="feature_sets"):
        Recognizer.fit(trials, feature_sets=["texture"])
    one = trials[trials["object"] == "apple"]
    with pytest.raises(DatasetError, match="1 object"):
        Recognizer.fit(one)
    assert set(FEATURE_SETS) >= set(PHASE_FEATURE_SETS.values())
    assert np.isfinite(Recognizer.fit(trials, feature_sets=["tau"]).scores(
        trials.iloc[0].to_dict(), feature_set="tau")[0][1])


def test_two_objects_score_with_opposite_outputs(trials):
    two = trials[trials["object"].isin(["apple", "plum"])]
    r = Recognizer.fit(two, feature_sets=["all"])
    for _, row in two[two["condition"] == "stabilized"].head(6).iterrows():
        (first, s1), (second, s2) = r.top_k(row.to_dict(), feature_set="all")
        assert first == r.models["all"].predict(row[list(FEATURE_COLUMNS)].to_numpy(float)[None])[0]
        assert s1 == -s2 and {first, second} == {"apple", "plum"}
