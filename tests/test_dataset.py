"""Batch collection: seeds, serial/parallel/Ray/resumed identity, crash safety, manifest checks, schema doc.

The collection machinery is exercised with `fake_trial`, a fast deterministic trial function with
`run_trial`'s signature defined here at module level (so spawned workers and Ray workers can import it).
"""

from __future__ import annotations

import dataclasses
import fcntl
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import workbench
from workbench.data import dataset
from workbench.commands.cli import main
from workbench.data.dataset import (
    BASE_COLUMNS,
    EXTRA_PREFIX,
    collect,
    dataset_columns,
    parts_dir,
    read_dataset,
    read_series,
    series_path,
    trial_seed,
)
from workbench.core.errors import ConfigError, DatasetError, UnknownObjectError, WorkbenchError
from workbench.protocol.features import FEATURE_COLUMNS
from workbench.objects.catalog import Catalog, load_catalog
from workbench.protocol.results import CONDITIONS, PHASES, PLACEMENT_COLUMNS, TrialResult

TESTS_DIR = Path(__file__).resolve().parent
REPO = TESTS_DIR.parent
DOC = REPO / "docs" / "dataset.md"

#: Read by the collector into the manifest (the plug-in contract for versioning a trial function).
PROTOCOL_VERSION = "fake-1"


#: Stands for an input outside the config that decides results (a trained model file); see `provenance`.
MODEL_DIGEST = {"model": "aaaa"}


def provenance(config: FakeConfig | None) -> dict[str, str]:
    """The plug-in hook the collector records in the manifest."""
    return dict(MODEL_DIGEST)


@dataclasses.dataclass(frozen=True)
class FakeConfig:
    """A result-determining setting of the fake trial function."""

    gain: float = 1.0


def fake_trial(
    object_key: str, condition: str, seed: int, *, config: FakeConfig | None = None, record_series: bool = False
) -> TrialResult:
    """A deterministic stand-in for `run_trial`: everything drawn from generators seeded by `seed`.

    The placement depends on the seed only (as the operator's draw does); the outcome also on the condition.
    About one trial in five fails (dropped, or physics_error without a series); failed and ok trials carry
    different diagnostics so the dataset has to merge them.
    """
    gain = (config or FakeConfig()).gain
    place_rng = np.random.default_rng(seed)
    placement = {c: float(place_rng.normal(0.0, 0.01)) for c in PLACEMENT_COLUMNS}
    rng = np.random.default_rng([seed, CONDITIONS.index(condition), zlib.crc32(object_key.encode())])
    draw = rng.random()
    status = "ok" if draw > 0.2 else ("dropped" if draw > 0.07 else "physics_error")
    durations = rng.uniform(0.5, 4.0, size=len(PHASES))
    ends = np.cumsum(durations)
    last = len(PHASES) if status == "ok" else int(rng.integers(1, len(PHASES)))
    features: dict[str, float] = {}
    extras: dict[str, float]
    if status == "ok":
        features = {c: float(gain * v) for c, v in zip(FEATURE_COLUMNS, rng.normal(30.0, 10.0, size=45))}
        extras = {"alpha_o_final_rad": float(rng.normal(0.0, 0.1)), "d_final_m": float(rng.uniform(0.02, 0.1))}
    else:
        extras = {"drop_speed_m_s": float(rng.uniform(0.0, 1.0))}
    series = None
    if record_series and status != "physics_error":
        n = int(rng.integers(3, 9))
        series = pd.DataFrame(
            {"t_s": np.arange(n) * 0.02, "alpha_o_rad": rng.normal(0.0, 0.1, size=n), "tick": np.arange(n)}
        )
    return TrialResult(
        object_key=object_key,
        condition=condition,
        seed=seed,
        status=status,
        message="" if status == "ok" else f"fake {status}",
        features=features,
        placement=placement,
        phase_end_s={p: float(t) for p, t in zip(PHASES[:last], ends[:last])},
        wall_time_s=float(rng.uniform(0.5, 1.5)),
        sim_time_s=float(ends[last - 1]),
        step_time_s=float(rng.uniform(0.1, 0.4)),
        extras=extras,
        series=series,
    )


def slow_fake_trial(
    object_key: str, condition: str, seed: int, *, config: FakeConfig | None = None, record_series: bool = False
) -> TrialResult:
    """`fake_trial` that takes 50 ms of wall time, so a collection can be killed in the middle."""
    time.sleep(0.05)
    return fake_trial(object_key, condition, seed, config=config, record_series=record_series)


def wrong_seed_trial(
    object_key: str, condition: str, seed: int, *, config: FakeConfig | None = None, record_series: bool = False
) -> TrialResult:
    """Breaks the contract: reports another seed than it was given."""
    return dataclasses.replace(fake_trial(object_key, condition, seed), seed=seed + 1)


def failing_trial(
    object_key: str, condition: str, seed: int, *, config: FakeConfig | None = None, record_series: bool = False
) -> TrialResult:
    """Raises (a bug, not a failed status) on trial seeds divisible by 3."""
    if seed % 3 == 0:
        raise RuntimeError("boom")
    return fake_trial(object_key, condition, seed)


@pytest.fixture(scope="module")
def keys() -> list[str]:
    catalog = load_catalog()
    ycb = [k for k in catalog.keys if catalog[k].is_ycb]
    extra = [k for k in catalog.keys if not catalog[k].is_ycb]
    return (ycb[:2] + extra[:1]) if extra else ycb[:3]


def run(tmp_path: Path, name: str, keys: list[str], **kwargs) -> pd.DataFrame:
    options = dict(objects=keys, trials=4, conditions="stabilized,benchmark", workers=1, progress=False)
    options.update(kwargs)
    options.setdefault("trial_fn", fake_trial)
    return collect(out=tmp_path / name / "d.parquet", **options)


# --------------------------------------------------------------------------------------------- seeds


def test_trial_seed_is_stable_and_distinct():
    # A regression value: changing the derivation silently would change every dataset.
    assert trial_seed(0, "apple", 0) == trial_seed(0, "apple", 0)
    entropy = [7, zlib.crc32(b"evaluation"), zlib.crc32(b"apple"), 3]
    assert trial_seed(7, "apple", 3) == int(np.random.SeedSequence(entropy).generate_state(1, np.uint32)[0])
    seeds = {trial_seed(s, k, i) for s in (0, 1) for k in ("apple", "orange", "prune") for i in range(20)}
    assert len(seeds) == 2 * 3 * 20
    assert all(0 <= s < 2**32 for s in seeds)
    code = "from workbench.data.dataset import trial_seed; print(trial_seed(7, 'apple', 3))"
    other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                           env={**os.environ, "PYTHONHASHSEED": "123"})  # fmt: skip
    assert int(other.stdout) == trial_seed(7, "apple", 3)


def test_demonstration_and_evaluation_seed_streams_are_disjoint():
    # The stable-grasp model must not be fitted on the placements of the trials it is evaluated on: for the same
    # (seed, object, index) the two domains give different seeds, and no demonstration seed is any evaluation
    # trial's seed.
    from workbench.protocol.demonstrate import DEMO_OBJECTS
    from workbench.objects.catalog import load_catalog
    from workbench.sim.presentation import draw_placement

    keys = [s.key for s in load_catalog().select("all")]
    evaluation = {trial_seed(s, k, i) for s in (0, 1) for k in keys for i in range(20)}
    demonstration = {trial_seed(s, k, i, domain="demonstration") for s in (0, 1) for k in DEMO_OBJECTS
                     for i in range(20)}
    assert len(evaluation) == 2 * len(keys) * 20 and len(demonstration) == 2 * len(DEMO_OBJECTS) * 20
    assert not evaluation & demonstration
    # and the placements drawn from them (the operator's stream of a trial seed, as the protocol spawns it)
    pads = (np.array([0.0, -0.045, 0.0]), np.array([0.0, 0.045, 0.0]))
    for key in DEMO_OBJECTS:
        for i in range(3):
            draws = []
            for domain in ("evaluation", "demonstration"):
                stream = np.random.SeedSequence(trial_seed(0, key, i, domain=domain)).spawn(6)[0]
                draws.append(draw_placement(np.random.default_rng(stream), thumb_pad_m=pads[0], middle_pad_m=pads[1],
                                            grasp_width_m=0.05).as_dict())
            assert draws[0] != draws[1]
    with pytest.raises(ConfigError, match=r"domain='training'.*evaluation, demonstration"):
        trial_seed(0, "apple", 0, domain="training")


def test_demonstrate_uses_the_demonstration_domain(monkeypatch, tmp_path):
    import workbench.protocol.demonstrate as demonstrate

    seen = []
    monkeypatch.setattr(demonstrate, "_judge", lambda task: seen.append(task[1]) or {
        "object": task[0], "placement_seed": task[1], "alpha_ref_rad": task[2], "shift_m": float("nan"),
        "stable": False, "held": False})
    with pytest.raises(ConfigError, match="stable demonstrations"):
        demonstrate.demonstrate(objects=("apple",), placements=2, candidates=1, workers=1,
                                out_csv=tmp_path / "d.csv", out_model=tmp_path / "m.json")
    assert seen == [trial_seed(0, "apple", 0, domain="demonstration"),
                    trial_seed(0, "apple", 1, domain="demonstration")]


def test_the_seeds_live_in_core_and_the_dataset_keeps_their_names():
    from workbench.core import seeds

    assert dataset.trial_seed is seeds.trial_seed and dataset.SEED_DOMAINS is seeds.SEED_DOMAINS


def test_the_runner_pickles_and_runs_a_task_as_the_trial_function_would():
    import pickle

    from workbench.data.backends import TrialRunner, TrialTask

    runner = TrialRunner(fake_trial, config=FakeConfig(gain=2.0), record_series=True)
    copy = pickle.loads(pickle.dumps(runner))
    assert copy == runner and copy.trial_fn is fake_trial
    task = TrialTask(object_key="apple", condition="benchmark", trial=0, seed=trial_seed(0, "apple", 0))
    got, want = copy(task), fake_trial("apple", "benchmark", task.seed, config=FakeConfig(gain=2.0), record_series=True)
    assert got.to_row() == want.to_row()
    assert (got.series is None and want.series is None) or got.series.equals(want.series)


def test_trial_seed_rejects_bad_input():
    with pytest.raises(ConfigError, match=r"seed=-1.*whole number in \[0, 4294967295\]"):
        trial_seed(-1, "apple", 0)
    with pytest.raises(ConfigError, match=r"seed=4294967296.*whole number in \[0, 4294967295\]"):
        trial_seed(2**32, "apple", 0)
    with pytest.raises(ConfigError, match=r"trial_index=1.5"):
        trial_seed(0, "apple", 1.5)


def test_conditions_are_paired(tmp_path, keys):
    frame = run(tmp_path, "a", keys)
    stab = frame[frame.condition == "stabilized"].set_index(["object", "trial"]).sort_index()
    bench = frame[frame.condition == "benchmark"].set_index(["object", "trial"]).sort_index()
    pd.testing.assert_series_equal(stab["seed"], bench["seed"])
    pd.testing.assert_frame_equal(stab[list(PLACEMENT_COLUMNS)], bench[list(PLACEMENT_COLUMNS)])
    assert stab["seed"].nunique() == len(stab)


# --------------------------------------------------------------------------------------------- dataset


def test_rows_columns_and_failed_trials(tmp_path, keys):
    frame = run(tmp_path, "a", keys, trials=6)
    catalog = load_catalog()
    extras = [c for c in frame.columns if c.startswith(EXTRA_PREFIX)]
    assert list(frame.columns) == dataset_columns(extras)
    assert extras == ["x_alpha_o_final_rad", "x_d_final_m", "x_drop_speed_m_s"]
    assert len(frame) == len(keys) * 2 * 6
    assert list(frame[["condition", "object", "trial"]].itertuples(index=False, name=None)) == sorted(
        (c, k, i) for k in keys for c in CONDITIONS for i in range(6)
    )
    assert frame["trial"].dtype == np.int64 and frame["seed"].dtype == np.int64
    assert frame[list(FEATURE_COLUMNS)].dtypes.eq(np.float64).all()
    for row in frame.itertuples(index=False):
        expected = fake_trial(row.object, row.condition, trial_seed(0, row.object, row.trial))
        assert row.seed == expected.seed and row.status == expected.status
        assert row.source == ("ycb" if catalog[row.object].is_ycb else "extra")
    ok = frame["status"] == "ok"
    assert ok.any() and (~ok).any(), "the fake should give both ok and failed trials"
    assert frame.loc[ok, list(FEATURE_COLUMNS)].notna().all().all()
    assert frame.loc[~ok, list(FEATURE_COLUMNS)].isna().all().all()
    assert frame.loc[ok, "x_drop_speed_m_s"].isna().all() and frame.loc[~ok, "x_d_final_m"].isna().all()
    assert (frame.loc[~ok, "message"] != "").all() and (frame.loc[ok, "message"] == "").all()
    pd.testing.assert_frame_equal(read_dataset(tmp_path / "a" / "d.parquet", ok_only=True),
                                  frame[ok].reset_index(drop=True))  # fmt: skip
    manifest = read_dataset(tmp_path / "a" / "d.parquet").attrs["workbench"]
    assert manifest["seed"] == 0 and manifest["workbench_version"] == workbench.__version__
    # the environment that ran the trials, for tracing a difference between machines
    import numpy
    import platform
    env = manifest["environment"]
    assert env["numpy"] == numpy.__version__ and env["python"] == platform.python_version() and env["pybullet"]


@pytest.mark.slow
def test_serial_parallel_and_resumed_are_identical(tmp_path, keys):
    serial = run(tmp_path, "serial", keys)
    parallel = run(tmp_path, "parallel", keys, workers=2)
    pd.testing.assert_frame_equal(serial, parallel)

    # A collection interrupted half-way: half of the parts gone, a leftover temp file, a torn part.
    shutil.copytree(parts_dir(tmp_path / "serial" / "d.parquet"), parts_dir(tmp_path / "resumed" / "d.parquet"))
    parts = parts_dir(tmp_path / "resumed" / "d.parquet")
    rows = sorted(parts.glob("*.row.json"))
    for path in rows[::2]:
        path.unlink()
    (parts / f".{rows[1].name}.999.abcd.tmp").write_bytes(b'{"row": {"obj')
    rows[3].write_bytes(rows[3].read_bytes()[:40])
    resumed = run(tmp_path, "resumed", keys, workers=2)
    pd.testing.assert_frame_equal(serial, resumed)
    assert sorted(p.name for p in parts.glob("*.row.json")) == [p.name for p in rows]
    assert not list(parts.glob(".*.tmp"))

    # Resuming a finished collection runs nothing and rewrites the same table.
    again, stats = dataset.collect_with_stats(
        objects=keys, trials=4, conditions=CONDITIONS, out=tmp_path / "resumed" / "d.parquet", workers=2, seed=0,
        backend="local", address=None, csv=False, series=False, config=None, progress=False,
        trial_fn=fake_trial, clean_parts=False, catalog=None,
    )  # fmt: skip
    assert (stats.n_run, stats.n_resumed) == (0, len(serial))
    pd.testing.assert_frame_equal(serial, again)


def test_extending_equals_collecting_at_once(tmp_path, keys):
    run(tmp_path, "grow", keys[:2], trials=2)
    grown = run(tmp_path, "grow", keys, trials=5)
    pd.testing.assert_frame_equal(grown, run(tmp_path, "once", keys, trials=5))
    fewer = run(tmp_path, "grow", keys[:1], trials=1, conditions="benchmark")
    assert list(fewer[["object", "condition", "trial"]].itertuples(index=False, name=None)) == [
        (keys[0], "benchmark", 0)
    ]


@pytest.mark.slow
def test_resume_refuses_different_settings(tmp_path, keys, monkeypatch):
    run(tmp_path, "a", keys, seed=3, config=FakeConfig(gain=1.0))
    with pytest.raises(ConfigError, match=r"setting seed differs.*collected with 3, this run asks for 4"):
        run(tmp_path, "a", keys, seed=4, config=FakeConfig(gain=1.0))
    with pytest.raises(ConfigError, match=r"setting config\.gain differs.*1\.0.*2\.0"):
        run(tmp_path, "a", keys, seed=3, config=FakeConfig(gain=2.0))
    with pytest.raises(ConfigError, match=r"setting trial_fn differs.*test_dataset:fake_trial"):
        run(tmp_path, "a", keys, seed=3, config=FakeConfig(gain=1.0), trial_fn=slow_fake_trial)
    with monkeypatch.context() as patch:
        patch.setitem(MODEL_DIGEST, "model", "bbbb")
        with pytest.raises(ConfigError, match=r"setting provenance\.model differs.*'aaaa'.*'bbbb'"):
            run(tmp_path, "a", keys, seed=3, config=FakeConfig(gain=1.0))
    catalog = load_catalog()
    heavier = [dataclasses.replace(s, mass_kg=s.mass_kg * 2) if s.key == keys[1] else s for s in catalog]
    with pytest.raises(ConfigError, match=rf"catalog entry of object '{keys[1]}' differs"):
        run(tmp_path, "a", keys, seed=3, config=FakeConfig(gain=1.0), catalog=Catalog(heavier))
    # Settings that do not decide results may change.
    run(tmp_path, "a", keys, seed=3, config=FakeConfig(gain=1.0), workers=2, trials=5)


def test_series_table(tmp_path, keys):
    out = tmp_path / "s" / "d.parquet"
    run(tmp_path, "s", keys, trials=3)  # parts without series: redone when series are asked for
    frame = run(tmp_path, "s", keys, trials=3, series=True)
    table = read_series(out)
    assert list(table.columns[:3]) == ["object", "condition", "trial"]
    expected = []
    for row in frame.itertuples(index=False):
        result = fake_trial(row.object, row.condition, row.seed, record_series=True)
        if result.series is not None:
            expected.append(result.series.assign(object=row.object, condition=row.condition, trial=row.trial))
    expected = pd.concat(expected, ignore_index=True)[list(table.columns)]
    pd.testing.assert_frame_equal(table, expected, check_dtype=False)
    assert table["trial"].dtype == np.int64
    keys_with_series = set(table[["object", "condition", "trial"]].itertuples(index=False, name=None))
    failed = frame[frame.status == "physics_error"][["object", "condition", "trial"]]
    assert len(failed) and keys_with_series.isdisjoint(failed.itertuples(index=False, name=None))
    assert read_series(series_path(out)).equals(table)


def test_csv_copy_and_clean_parts(tmp_path, keys):
    frame = run(tmp_path, "c", keys, csv=True, clean_parts=True)
    out = tmp_path / "c" / "d.parquet"
    assert not parts_dir(out).exists()
    pd.testing.assert_frame_equal(read_dataset(out.with_suffix(".csv")), frame)


def test_read_dataset_rejects_bad_files(tmp_path, keys):
    with pytest.raises(DatasetError, match="missing.parquet does not exist"):
        read_dataset(tmp_path / "missing.parquet")
    frame = run(tmp_path, "a", keys)
    bad = tmp_path / "bad.parquet"
    frame.drop(columns=["seed"]).to_parquet(bad)
    with pytest.raises(DatasetError, match="bad.parquet: dataset is missing 1 required column.*seed"):
        read_dataset(bad)
    broken = frame.copy()
    broken.loc[broken.index[broken.status == "ok"][0], FEATURE_COLUMNS[4]] = math.nan
    broken.to_parquet(bad)
    with pytest.raises(DatasetError, match=rf"NaN or infinite features in 1 ok row.*{FEATURE_COLUMNS[4]} \(1 rows\)"):
        read_dataset(bad)
    pd.concat([frame, frame.iloc[:1]]).to_parquet(bad)
    with pytest.raises(DatasetError, match=r"2 rows share an \(object, condition, trial\) with another row, e.g. \["):
        read_dataset(bad)
    frame.assign(wall_time_s="slow").to_parquet(bad)
    with pytest.raises(DatasetError, match="column 'wall_time_s' has dtype .*, expected float64"):
        read_dataset(bad)
    bad.write_bytes(b"not parquet")
    with pytest.raises(DatasetError, match="cannot read"):
        read_dataset(bad)


def test_trial_function_contract(tmp_path, keys):
    with pytest.raises(WorkbenchError, match=r"returned a result for .* for trial object="):
        run(tmp_path, "w", keys, trial_fn=wrong_seed_trial)
    with pytest.raises(RuntimeError, match="boom") as info:
        run(tmp_path, "f", keys, trial_fn=failing_trial)
    assert any("while running trial object=" in note for note in info.value.__notes__)
    assert not (tmp_path / "f" / "d.parquet").exists()
    # the trials that finished before the failure are kept for the resume (serial: in scheduling order)
    tasks = [dataset.TrialTask(k, c, i, trial_seed(0, k, i)) for k in keys for c in CONDITIONS for i in range(4)]
    order = dataset._order_tasks(tasks, [])
    first_bad = next(n for n, t in enumerate(order) if t.seed % 3 == 0)
    saved = sorted(parts_dir(tmp_path / "f" / "d.parquet").glob("*.row.json"))
    assert len(saved) == first_bad
    assert all(json.loads(p.read_text())["row"]["seed"] % 3 for p in saved)


def test_concurrent_collection_is_refused(tmp_path, keys):
    out = tmp_path / "l" / "d.parquet"
    parts_dir(out).mkdir(parents=True)
    with open(parts_dir(out) / ".lock", "a+b") as handle:
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX)
        with pytest.raises(WorkbenchError, match="another collection is writing"):
            run(tmp_path, "l", keys)
    run(tmp_path, "l", keys)


def test_long_trials_are_scheduled_first():
    tasks = [dataset.TrialTask(k, "stabilized", i, 0) for k in ("a", "b", "c") for i in range(2)]
    rows = [{"object": "a", "condition": "stabilized", "wall_time_s": 1.0},
            {"object": "b", "condition": "stabilized", "wall_time_s": 9.0}]  # fmt: skip
    order = [(t.object_key, t.trial) for t in dataset._order_tasks(tasks, rows)]
    assert order == [("c", 0), ("c", 1), ("b", 0), ("b", 1), ("a", 0), ("a", 1)]
    fresh = [(t.object_key, t.trial) for t in dataset._order_tasks(tasks, [])]
    assert fresh == [("a", 0), ("b", 0), ("c", 0), ("a", 1), ("b", 1), ("c", 1)]


# --------------------------------------------------------------------------------------------- schema doc


def doc_columns() -> list[tuple[str, str]]:
    """(column, dtype) of the rows of the doc's column table (the one headed `| column | dtype | ...`)."""
    lines = DOC.read_text(encoding="utf-8").splitlines()
    start = next(i for i, line in enumerate(lines) if re.match(r"^\|\s*column\s*\|\s*dtype\s*\|", line))
    names = []
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        match = re.fullmatch(r"`([^`]+)`", cells[0])
        assert match, f"a column cell is `name` in backticks: {line!r}"
        names.append((match.group(1), cells[1]))
    return names


def test_schema_doc_lists_exactly_the_columns(tmp_path, keys):
    documented = doc_columns()
    assert documented[-1] == ("x_<name>", "float64"), "the doc's table ends with the diagnostics pattern row"
    frame = run(tmp_path, "a", keys)
    produced = [(c, "str" if pd.api.types.is_string_dtype(t) else str(t)) for c, t in frame.dtypes.items()]
    assert produced[: len(BASE_COLUMNS)] == documented[:-1]
    assert [c for c, _ in documented[:-1]] == list(BASE_COLUMNS)
    extras = produced[len(BASE_COLUMNS):]
    assert extras and all(c.startswith(EXTRA_PREFIX) and t == "float64" for c, t in extras)


# --------------------------------------------------------------------------------------------- command line


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--trials", "0"], "trials=0; expected an integer >= 1"),
        (["--workers", "0"], "workers=0; expected an integer >= 1"),
        (["--seed", "-2"], "seed=-2; expected a whole number in [0, 4294967295]"),
        (["--seed", "4294967296"], "seed=4294967296; expected a whole number in [0, 4294967295]"),
        (["--conditions", "stabilised"], "unknown condition 'stabilised'; known: stabilized, benchmark"),
        (["--objects", "tenis_ball"], "unknown object 'tenis_ball'; known: "),
        (["--address", "auto"], "address applies only to backend 'ray'"),
        (["--out", "{tmp}/dir.parquet"], "is a directory"),
        (["--out", "{tmp}"], "is a directory"),
        (["--out", "{tmp}/file/x.parquet"], "is a file"),
        (["--out", "{tmp}/x.csv"], "a path ending in .parquet"),
        (["--trial-fn", "nowhere:fn"], "cannot import 'nowhere'"),
    ],
)
def test_cli_argument_errors(tmp_path, keys, capsys, argv, message):
    (tmp_path / "file").write_text("")
    (tmp_path / "dir.parquet").mkdir()
    base = {"--objects": keys[0], "--trials": "2", "--out": str(tmp_path / "o" / "x.parquet"),
            "--trial-fn": "test_dataset:fake_trial"}  # fmt: skip
    given = dict(zip(argv[::2], (a.format(tmp=tmp_path) for a in argv[1::2])))
    args = [a for pair in {**base, **given}.items() for a in pair] + ["--no-progress"]
    assert main(["collect", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("workbench collect: error: ") and message in err
    assert not (tmp_path / "o").exists(), "nothing may be written for a bad argument"


def test_out_refuses_to_overwrite_what_is_not_this_collections_dataset(tmp_path, keys, capsys):
    notes = tmp_path / "notes.parquet"
    notes.write_bytes(b"my notes, not a dataset")
    argv = ["collect", "--objects", keys[0], "--trials", "1", "--out", str(notes), "--trial-fn",
            "test_dataset:fake_trial", "--workers", "1", "--no-progress"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"refusing to overwrite {notes}: it is not a dataset written by `workbench collect`" in err
    assert "--force" in err
    assert notes.read_bytes() == b"my notes, not a dataset" and not parts_dir(notes).exists()
    # another collection's dataset (other seed) is refused as well
    other = tmp_path / "other" / "d.parquet"
    run(tmp_path, "other", keys, trials=1, seed=1, clean_parts=True)  # no parts: only the file tells
    before = other.read_bytes()
    with pytest.raises(ConfigError, match=r"refusing to overwrite .*another collection's dataset \(setting seed "
                                           r"was 1, this run asks for 2\)"):
        run(tmp_path, "other", keys, trials=1, seed=2)
    assert other.read_bytes() == before
    # an unrelated CSV beside a new dataset path is refused when --csv would replace it
    (tmp_path / "fresh").mkdir()
    (tmp_path / "fresh" / "d.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ConfigError, match=r"refusing to overwrite .*d\.csv"):
        run(tmp_path, "fresh", keys, trials=1, csv=True)
    # this collection's own dataset may be resumed and extended; --force replaces anything
    run(tmp_path, "other", keys, trials=2, seed=1)
    assert main([*argv, "--force"]) == 0
    assert read_dataset(notes)["object"].tolist() == [keys[0], keys[0]]


def test_unknown_object_names_the_known_ones(tmp_path, keys):
    with pytest.raises(UnknownObjectError) as info:
        collect(objects=[keys[0], "tenis_ball"], trials=1, out=tmp_path / "o" / "x.parquet", trial_fn=fake_trial)
    assert "unknown object 'tenis_ball'; known: " in str(info.value) and keys[0] in str(info.value)
    assert not (tmp_path / "o").exists()


def _env() -> dict[str, str]:
    path = os.pathsep.join(p for p in (str(TESTS_DIR), os.environ.get("PYTHONPATH", "")) if p)
    return {**os.environ, "PYTHONPATH": path}


@pytest.mark.slow
def test_kill_9_then_resume(tmp_path, keys):
    out = tmp_path / "k" / "d.parquet"
    argv = [sys.executable, "-m", "workbench.commands.cli", "collect", "--objects", ",".join(keys), "--trials", "8",
            "--out", str(out), "--workers", "2", "--trial-fn", "test_dataset:slow_fake_trial",
            "--no-progress"]  # fmt: skip
    total = len(keys) * 2 * 8
    proc = subprocess.Popen(argv, env=_env(), cwd=REPO, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while len(list(parts_dir(out).glob("*.row.json"))) < total // 3:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no progress"
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        assert proc.returncode == -signal.SIGKILL
        done = len(list(parts_dir(out).glob("*.row.json")))
        assert done < total and not out.exists()
        # orphaned pool workers notice and exit
        deadline = time.monotonic() + 10
        while True:
            try:
                os.killpg(proc.pid, 0)
            except ProcessLookupError:
                break
            assert time.monotonic() < deadline, "pool workers outlived the killed collector"
            time.sleep(0.1)
    finally:
        with pytest.raises(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    again = subprocess.run(argv, env=_env(), cwd=REPO, capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr
    assert f"{done} resumed, {total - done} run" in again.stdout
    reference = run(tmp_path, "ref", keys, trials=8)
    pd.testing.assert_frame_equal(read_dataset(out), reference)
    assert len(list(parts_dir(out).glob("*.row.json"))) == total


@pytest.mark.ray
@pytest.mark.slow
def test_ray_backend_equals_local(tmp_path, keys, monkeypatch):
    pytest.importorskip("ray")
    monkeypatch.setenv("PYTHONPATH", _env()["PYTHONPATH"])  # the local Ray workers import this module
    local = run(tmp_path, "local", keys, series=True)
    on_ray = run(tmp_path, "ray", keys, series=True, backend="ray", workers=2)
    pd.testing.assert_frame_equal(local, on_ray)
    pd.testing.assert_frame_equal(read_series(tmp_path / "local" / "d.parquet"),
                                  read_series(tmp_path / "ray" / "d.parquet"))  # fmt: skip


@pytest.mark.slow
def test_real_trials_through_the_collector(tmp_path):
    """The real `run_trial` meets the collector's contract; processes and a resume give the same rows."""
    keys = load_catalog().keys[:1]
    out = tmp_path / "real" / "d.parquet"
    first = collect(objects=keys, trials=2, conditions="benchmark", out=out, workers=2, progress=False)
    assert first.attrs["workbench"]["trial_fn"] == "workbench.protocol.trial:run_trial"
    assert first.attrs["workbench"]["config"]["protocol"]["control_period_s"] > 0
    parts = sorted(parts_dir(out).glob("*.row.json"))
    parts[0].unlink()
    again = collect(objects=keys, trials=2, conditions="benchmark", out=out, workers=1, progress=False)
    timing = ["wall_time_s", "step_time_s"]
    pd.testing.assert_frame_equal(first.drop(columns=timing), again.drop(columns=timing))
