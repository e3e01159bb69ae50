"""Reopening one trial of a dataset (`workbench.data.trial_id`, `workbench.data.reopen`): the id and its key, the
refusals, a rerun that reproduces its row bit for bit (the protocol, both conditions, a meshed object), and a replay
from the stored series that steps no physics."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from conftest import stand_in_trial
from workbench.core.errors import ConfigError, DatasetError
from workbench.data.dataset import collect
from workbench.data.reopen import SCENE_COLUMNS, compare_features, replay, replay_frames, rerun
from workbench.data.schema import MANIFEST_META, read_dataset, series_path
from workbench.data.trial_id import TrialId
from workbench.protocol.features import FEATURE_COLUMNS
from workbench.protocol.results import TrialResult
from workbench.protocol.series import SCENE_JOINT_COLUMNS


def series_trial(object_key, condition, seed, *, config=None, record_series=False):
    """`stand_in_trial` with a series of 10 ticks over the approach and the stabilize phases, carrying the scene's
    columns (the object's pose, every joint's angle)."""
    result = stand_in_trial(object_key, condition, seed, config=config)
    result.phase_end_s = {"open": 0.0, "place": 0.1, "approach": 0.5, "stabilize": 1.0, "squeeze": 1.5,
                          "wrap": 2.0}
    if record_series:
        t = np.round(0.1 + 0.1 * np.arange(10), 3)
        frame = {"t_s": t, "phase": ["approach"] * 4 + ["stabilize"] * 5 + ["squeeze"]}
        frame.update({c: np.full(10, 0.5) for c in SCENE_COLUMNS if c != "t_s"})
        frame["obj_x_m"] = float(seed % 7) + t
        result.series = pd.DataFrame(frame)
    return result


def _collect(out, trial_fn, *, series=False, objects="apple,tennis_ball", trials=2):
    return collect(objects=objects, trials=trials, out=out, workers=1, seed=4, trial_fn=trial_fn, series=series,
                   progress=False)


@pytest.fixture(scope="module")
def stand_in(tmp_path_factory):
    out = tmp_path_factory.mktemp("reopen") / "d.parquet"
    _collect(out, series_trial, series=True)
    return out


# --------------------------------------------------------------------------------------------- TrialId


def test_a_trial_id_key_round_trips_and_bad_keys_are_refused(tmp_path):
    tid = TrialId(tmp_path / "d.parquet", "tennis_ball", "stabilized", 3)
    assert tid.key == "tennis_ball/stabilized/3"
    assert TrialId.parse_key(tmp_path / "d.parquet", tid.key) == tid
    assert TrialId(str(tmp_path / "d.parquet"), "tennis_ball", "benchmark", np.int64(2)).trial == 2
    for key, says in (("tennis_ball/stabilized", "object/condition/trial"), ("a/b/c/1", "object/condition/trial"),
                      ("tennis_ball/stabilised/1", "unknown condition 'stabilised'"),
                      ("tennis_ball/benchmark/-1", "not an integer >= 0"), ("/benchmark/1", "a catalog key")):
        with pytest.raises(ConfigError, match=says):
            TrialId.parse_key(tmp_path / "d.parquet", key)
    for trial in (-1, 1.5, True, "2"):
        with pytest.raises(ConfigError, match="trial index"):
            TrialId(tmp_path / "d.parquet", "tennis_ball", "benchmark", trial)


def test_check_names_what_the_dataset_holds(stand_in):
    frame = read_dataset(stand_in)
    row = TrialId(stand_in, "apple", "benchmark", 1).check(frame)
    assert (row["object"], row["condition"], row["trial"]) == ("apple", "benchmark", 1)
    assert isinstance(row["seed"], int) and isinstance(row[FEATURE_COLUMNS[0]], float)
    with pytest.raises(DatasetError, match=r"trial 7 of 'apple' \(benchmark\) is not in dataset .*its trials are 0-1"):
        TrialId(stand_in, "apple", "benchmark", 7).check(frame)
    with pytest.raises(DatasetError, match="object 'plum' is not in dataset .*it holds: apple, tennis_ball"):
        TrialId(stand_in, "plum", "benchmark", 0).check(frame)
    one_condition = frame[frame["condition"] == "stabilized"].copy()
    one_condition.attrs = frame.attrs
    with pytest.raises(DatasetError, match="condition 'benchmark' of object 'apple' is not in .*it holds: stabilized"):
        TrialId(stand_in, "apple", "benchmark", 0).check(one_condition)


def test_a_dataset_without_a_manifest_is_refused(stand_in, tmp_path):
    bare = tmp_path / "bare.parquet"
    table = pq.read_table(stand_in)
    metadata = {k: v for k, v in (table.schema.metadata or {}).items() if k != MANIFEST_META}
    pq.write_table(table.replace_schema_metadata(metadata), bare)
    with pytest.raises(DatasetError, match="carries no collection manifest"):
        rerun(TrialId(bare, "apple", "stabilized", 0))
    csv = tmp_path / "d.csv"
    read_dataset(stand_in).to_csv(csv, index=False)
    with pytest.raises(DatasetError, match="carries no collection manifest"):
        replay(TrialId(csv, "apple", "stabilized", 0))
    with pytest.raises(DatasetError, match="does not exist"):
        rerun(TrialId(tmp_path / "none.parquet", "apple", "stabilized", 0))


# --------------------------------------------------------------------------------------------- rerun


def test_a_rerun_of_the_stand_in_reproduces_every_row(stand_in):
    frame = read_dataset(stand_in)
    for row in frame.itertuples():
        again = rerun(TrialId(stand_in, row.object, row.condition, row.trial))
        assert again.matches_dataset is True and again.largest_difference is None
        assert again.result.seed == row.seed
        assert again.row["seed"] == row.seed
    summary = again.summary()
    assert summary["trial_id"] == f"{row.object}/{row.condition}/{row.trial}"
    assert json.loads(json.dumps(summary, allow_nan=False))["matches_dataset"] is True


def test_compare_features_names_the_largest_difference_and_matches_nan_with_nan():
    features = {c: float(i) for i, c in enumerate(FEATURE_COLUMNS)}
    row = {"status": "ok", **features}
    same = TrialResult(object_key="a", condition="benchmark", seed=1, status="ok", features=dict(features))
    assert compare_features(row, same) == (True, None)
    off = dict(features, **{FEATURE_COLUMNS[3]: 3.5, FEATURE_COLUMNS[9]: 9.0 + 2.0 ** -40})
    assert compare_features(row, TrialResult("a", "benchmark", 1, "ok", features=off)) == (False, (FEATURE_COLUMNS[3], 0.5))
    failed = TrialResult("a", "benchmark", 1, "dropped")
    matches, largest = compare_features(row, failed)
    assert not matches and largest[1] == math.inf
    nan_row = {"status": "dropped", **{c: math.nan for c in FEATURE_COLUMNS}}
    assert compare_features(nan_row, failed) == (True, None)
    assert compare_features(nan_row, TrialResult("a", "benchmark", 1, "unstable")) == (False, None)


def test_a_row_the_manifest_seed_does_not_give_is_refused(stand_in, tmp_path):
    copy = tmp_path / "d.parquet"
    table = pq.read_table(stand_in)
    seeds = table.column("seed").to_numpy().copy()
    seeds[0] += 1
    table = table.set_column(table.schema.get_field_index("seed"), "seed", [seeds])
    pq.write_table(table, copy)
    first = read_dataset(copy).iloc[0]
    with pytest.raises(DatasetError, match="the row was not collected by this manifest"):
        rerun(TrialId(copy, first["object"], first["condition"], int(first["trial"])))


def test_watching_another_trial_function_is_refused(stand_in):
    with pytest.raises(ConfigError, match="cannot be watched"):
        rerun(TrialId(stand_in, "apple", "stabilized", 0), on_tick=lambda tick: None)


# --------------------------------------------------------------------------------------------- replay


def test_a_replay_returns_the_stored_trial_and_its_series(stand_in):
    frame = read_dataset(stand_in)
    row = frame[(frame["object"] == "tennis_ball") & (frame["condition"] == "benchmark") & (frame["trial"] == 1)]
    stored = replay(TrialId(stand_in, "tennis_ball", "benchmark", 1))
    assert stored.replayed and stored.matches_dataset and stored.notices == []
    assert stored.result.status == "ok"
    assert stored.result.feature_vector().tolist() == row[list(FEATURE_COLUMNS)].iloc[0].tolist()
    assert stored.result.phase_end_s["stabilize"] == 1.0
    series = stored.result.series
    assert len(series) == 10 and "object" not in series.columns
    assert series["obj_x_m"].tolist() == (float(int(row["seed"].iloc[0]) % 7) + series["t_s"]).tolist()
    assert set(SCENE_JOINT_COLUMNS) <= set(series.columns)


def test_a_replay_whose_series_disagrees_with_its_row_says_so(stand_in, tmp_path):
    out = tmp_path / "d.parquet"
    shutil.copy(stand_in, out)
    table = pq.read_table(series_path(stand_in)).to_pandas()
    table.loc[table["phase"] == "stabilize", "t_s"] += 5.0
    table.to_parquet(series_path(out), index=False)
    stored = replay(TrialId(out, "apple", "stabilized", 0))
    assert not stored.matches_dataset
    assert any("phase 'stabilize'" in n for n in stored.notices)


def test_replay_without_a_series_is_refused(tmp_path):
    out = tmp_path / "d.parquet"
    _collect(out, stand_in_trial, objects="apple", trials=1)
    with pytest.raises(DatasetError, match="has no series table .*collect it with --series"):
        replay(TrialId(out, "apple", "stabilized", 0))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.parquet", "d.parquet.parts"]


# --------------------------------------------------------------------------------------------- the protocol


@pytest.fixture(scope="module")
def collected(tmp_path_factory):
    """One trial per condition of a built-in primitive and a meshed object, with series."""
    out = tmp_path_factory.mktemp("reopen_protocol") / "p.parquet"
    collect(objects="tennis_ball,potted_meat_can", trials=1, out=out, workers=1, seed=2, series=True, progress=False)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("object_key", ["tennis_ball", "potted_meat_can"])
@pytest.mark.parametrize("condition", ["stabilized", "benchmark"])
def test_a_rerun_reproduces_the_collected_row_bit_for_bit(collected, object_key, condition):
    ticks = []
    again = rerun(TrialId(collected, object_key, condition, 0), on_tick=ticks.append)
    assert again.notices == []
    assert again.matches_dataset is True, again.largest_difference
    assert again.result.status == again.row["status"]
    assert again.result.to_row()["seed"] == again.row["seed"]
    assert len(ticks) == len(again.result.series) > 100
    stored = pd.read_parquet(series_path(collected))
    stored = stored[(stored["object"] == object_key) & (stored["condition"] == condition)].drop(
        columns=["object", "condition", "trial"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(again.result.series[stored.columns], stored, check_exact=True)


@pytest.mark.slow
def test_a_replay_steps_no_physics_and_draws_the_scene_the_trial_showed(collected, monkeypatch):
    import pybullet

    from workbench.sim.world import World

    tid = TrialId(collected, "potted_meat_can", "benchmark", 0)
    live = []
    rerun(tid, on_tick=live.append, record_series=False)

    def refuse(*args, **kwargs):
        raise AssertionError("a replay stepped the physics")

    monkeypatch.setattr(pybullet, "stepSimulation", refuse)
    monkeypatch.setattr(World, "step", refuse)
    stored = replay(tid)
    assert stored.replayed and stored.matches_dataset and stored.notices == []
    assert set(SCENE_COLUMNS) <= set(stored.result.series.columns)
    joints = stored.result.series[list(SCENE_JOINT_COLUMNS)].to_numpy()
    assert np.isfinite(joints).all() and joints.max() > 0.1  # the fingers closed on the object
    frames = replay_frames(stored.result.series)
    assert len(frames) == len(live) > 100
    for tick, frame in zip(live, frames):  # the scene a live viewer was shown, tick for tick, bit for bit
        assert frame.time_s == tick.time_s and frame.links.keys() == tick.frame.links.keys()
        assert all(np.array_equal(frame.links[k], tick.frame.links[k]) for k in frame.links)
        assert np.array_equal(frame.object_pose, tick.frame.object_pose)
    with pytest.raises(AssertionError, match="stepped the physics"):
        rerun(tid)


def test_replay_frames_refuse_a_series_without_the_scene(stand_in):
    series = replay(TrialId(stand_in, "apple", "stabilized", 0)).result.series
    with pytest.raises(DatasetError, match="lacks the scene's columns joint_thumb_0_rad"):
        replay_frames(series.drop(columns=["joint_thumb_0_rad"]))
    frames = replay_frames(series.iloc[:2])
    assert [f.time_s for f in frames] == series["t_s"].iloc[:2].tolist()
    assert frames[0].object_pose[0] == series["obj_x_m"].iloc[0] and len(frames[0].links) > 20
