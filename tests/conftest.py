"""Fakes shared by several test files: a stand-in trial function, a synthetic dataset writer, an idle trial
worker, and a stand-in `workbench` command for the web UI's background jobs (`fake_command`).

The `slow` marker (pyproject.toml) marks every test that runs full simulated trials, collections on worker
processes or Ray, whole ablations, or other work of seconds; `pytest -m "not slow and not browser"` is the fast
tier (all the logic), and CI runs the whole suite.

`--browser-rounds N` runs the browser tier (the tests marked `browser`) N times in one pytest run: round 1 where
the tests are, rounds 2..N after every other test, each round the whole tier in its usual order, the ids carrying
the round (`test_x[round-2]`). Every fixture is torn down at the end of a round and set up again in the next.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import zlib

import workbench  # noqa: F401  (first: it pins OpenBLAS's kernels before numpy loads; README, "Same seed, same bits")

import numpy as np
import pandas as pd
import pytest

from workbench.protocol.features import FEATURE_COLUMNS
from workbench.protocol.trial import TrialConfig
from workbench.protocol.results import TrialResult

#: The name of the parameter that `--browser-rounds` gives every browser test.
BROWSER_ROUND = "browser_round"


def pytest_addoption(parser):
    parser.addoption("--browser-rounds", type=int, default=1, metavar="N",
                     help="run the browser tier (tests marked 'browser') N times: round 1 in place, rounds 2..N "
                          "after all other tests, each the whole tier in order (default 1)")


def _browser_rounds(config) -> int:
    rounds = config.getoption("--browser-rounds")
    if rounds < 1:
        raise pytest.UsageError(f"--browser-rounds {rounds}: expected a whole number of rounds, 1 or more")
    return rounds


def pytest_configure(config):
    _browser_rounds(config)  # a bad value stops the run before anything is collected


def pytest_generate_tests(metafunc):
    rounds = _browser_rounds(metafunc.config)
    if rounds > 1 and metafunc.definition.get_closest_marker("browser") is not None:
        metafunc.fixturenames.append(BROWSER_ROUND)
        metafunc.parametrize(BROWSER_ROUND, range(1, rounds + 1), ids=[f"round-{r}" for r in range(1, rounds + 1)])


def _round(item) -> int:
    callspec = getattr(item, "callspec", None)
    return callspec.params.get(BROWSER_ROUND, 1) if callspec is not None else 1


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_protocol(item, nextitem):
    """The last test of a round tears every fixture down (as the session's last test does), so that the next
    round's module fixtures (a server, a page) start afresh rather than from the state the round left them in."""
    if nextitem is not None and _round(item) != _round(nextitem):
        return item.ihook.pytest_runtest_protocol(item=item, nextitem=None)
    return None


@pytest.hookimpl(trylast=True)  # after pytest's own ordering (fixtures' scopes), which it then keeps per round
def pytest_collection_modifyitems(config, items):
    if _browser_rounds(config) == 1:
        return
    first, later = [], {}
    for item in items:
        r = _round(item)
        (first.append(item) if r == 1 else later.setdefault(r, []).append(item))
    items[:] = first + [item for r in sorted(later) for item in later[r]]


#: The objects of the synthetic datasets (`write_dataset`).
OBJECTS = ("apple", "orange", "tennis_ball", "sponge")

PLACEMENT = ("place_dx_m", "place_dy_m", "place_dz_m", "place_roll_rad", "place_pitch_rad", "place_yaw_rad")
SEEN: list[tuple[str, str, int, float]] = []


def stand_in_trial(object_key, condition, seed, *, config=None, record_series=False):
    """Each object a fixed feature mean; the spread grows with the taxel noise, the benchmark and the position
    pinch, and shrinks with the narrow operator spread. The placement depends on the seed only."""
    config = config or TrialConfig()
    SEEN.append((object_key, condition, seed, config.operator.lateral_range_m))
    centre = np.random.default_rng(zlib.crc32(object_key.encode())).normal(0.0, 0.3, size=45)
    rng = np.random.default_rng(seed)
    placement = rng.uniform(-1, 1, size=6)
    spread = 0.3 + 0.05 * config.world.tactile.noise_counts
    spread *= 3.0 if condition == "benchmark" else 1.0
    spread *= 3.0 if config.protocol.pinch == "position" else 1.0
    spread *= config.operator.lateral_range_m / 0.006
    features = centre + spread * rng.normal(size=45)
    ends = {p: float(k) for k, p in enumerate(("open", "place", "approach", "stabilize", "squeeze", "wrap"))}
    return TrialResult(object_key=object_key, condition=condition, seed=seed, status="ok",
                       features=dict(zip(FEATURE_COLUMNS, features.tolist())),
                       placement={c: float(v) * config.operator.lateral_range_m for c, v in zip(PLACEMENT, placement)},
                       phase_end_s=ends, extras={"alpha_stabilized_rad": 1.5 + 0.01 * spread * rng.normal()})


def write_dataset(path, *, objects=OBJECTS, conditions=("stabilized", "benchmark"), n_trials=6, seed=3):
    """Each object a random feature mean, its trials scattered around it; written as Parquet."""
    rng = np.random.default_rng(seed)
    rows = []
    for condition in conditions:
        for k, obj in enumerate(objects):
            centre = np.random.default_rng([seed, k]).normal(size=len(FEATURE_COLUMNS))
            for t in range(n_trials):
                rows.append({"object": obj, "source": "ycb", "condition": condition, "trial": t, "seed": 100 + t,
                             "status": "ok",
                             **dict(zip(FEATURE_COLUMNS, centre + 0.3 * rng.normal(size=len(FEATURE_COLUMNS))))})
    df = pd.DataFrame(rows).astype({c: "string" for c in ("object", "source", "condition", "status")})
    df.to_parquet(path)
    return path


class IdleWorker:
    """A trial worker that never runs anything, for a `WorkbenchApp` whose trials a test does not need."""

    config = None
    fatal = None
    pid = None

    def wait_ready(self, timeout=None):
        return True

    def set_config(self, config):
        self.config = config

    def close(self, timeout_s=3.0):
        pass


#: The stand-in `workbench --result PATH COMMAND ...`: writes the files and the outcome it is told, exits so.
_FAKE_COMMAND = """
import json, os, pathlib, sys
from workbench.core.command_result import write_result
result, command, plan = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
for path, text in plan["files"].items():
    pathlib.Path(path).parent.mkdir(parents=True, exist_ok=True)
    pathlib.Path(path).write_text(text)
if plan["outcome"] is not None:
    write_result(result, command=command, **plan["outcome"])
elif plan["raw"] is not None:
    pathlib.Path(result).write_text(plan["raw"])
print("wrote nothing the job may read", flush=True)
if plan["exit_code"] < 0:
    os.kill(os.getpid(), -plan["exit_code"])  # killed by that signal, as Popen reports it
sys.exit(plan["exit_code"])
"""


@pytest.fixture
def fake_command(monkeypatch):
    """Replace the `workbench` command that `workbench.web.background`'s jobs start by a stand-in.

    Call the fixture's value with what the stand-in does: `files` (path -> text to write, e.g. the dataset a
    collection makes), `outcome` (the keyword arguments of `workbench.core.command_result.write_result`, or None: no outcome
    file, as if it were killed), `raw` (text written as the outcome file instead), `exit_code` (negative:
    killed by that signal). Returns the
    argv of the last job started (the real command's arguments follow the stand-in's script).
    """
    from workbench.web import background

    started: list[list[str]] = []

    def install(*, files=None, outcome=None, raw=None, exit_code=0):
        plan = json.dumps({"files": {str(k): v for k, v in (files or {}).items()}, "outcome": outcome, "raw": raw,
                           "exit_code": exit_code})

        def cli(result, *args):
            argv = [sys.executable, "-c", _FAKE_COMMAND, str(result), args[0], plan, *args[1:]]
            started.append(argv)
            return argv

        monkeypatch.setattr(background, "_cli", cli)
        return started

    return install


#: The environment variable naming the folder of `held_trial`'s hold files (a browser test's tmp_path).
HOLD_DIR_ENV = "WORKBENCH_TEST_HOLD_DIR"
#: How long a hold waits for its file to go before the trial goes on by itself (s): only a test that died
#: leaves one behind, and its server is stopped with it.
HOLD_LIMIT_S = 600.0


def held_trial(object_key, condition, seed, *, config=None, on_tick=None):
    """`run_trial`, stopping where a browser test asks, so that what the page shows at that point stays to be read.

    `workbench serve --trial-fn conftest:held_trial` (tests/ on PYTHONPATH, `HOLD_DIR_ENV` set). A test arms a
    hold by creating `<hold dir>/hold-<seed>-<phase>` before it asks for the trial; the trial then stops at that
    phase's first tick (the tick is streamed first, so the stage shows it) and prints
    `held_trial: seed S held at PHASE` until the test deletes the file, then `held_trial: seed S released at
    PHASE`. Phase "end" holds after the last tick, before the result is returned. Once simulated it prints
    `held_trial: seed S simulated to its end`. Without hold files it is `run_trial` itself, tick for tick.
    """
    import os
    import time
    from pathlib import Path

    from workbench.protocol.trial import run_trial

    folder = Path(os.environ[HOLD_DIR_ENV])
    passed: set[str] = set()

    def hold(phase):
        passed.add(phase)
        file = folder / f"hold-{seed}-{phase}"
        if not file.exists():
            return
        print(f"held_trial: seed {seed} held at {phase}", flush=True)
        deadline = time.monotonic() + HOLD_LIMIT_S
        while file.exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        print(f"held_trial: seed {seed} released at {phase}", flush=True)

    def tick(t):
        if on_tick is not None:
            on_tick(t)
        if t.phase not in passed:
            hold(t.phase)

    kwargs = {} if config is None else {"config": config}
    result = run_trial(object_key, condition, seed, on_tick=tick, **kwargs)
    print(f"held_trial: seed {seed} simulated to its end", flush=True)
    hold("end")
    return result


def wait_for_log(server, pattern: str, *, count: int = 1, timeout_s: float = 300.0) -> list[str]:
    """The server's log lines matching `pattern`, once there are `count` of them (a state: log lines stay).

    Args:
        server: a `workbench.web.measure.ServerProcess`.
        pattern: a regular expression searched in each line.
        count: how many matching lines to wait for.
        timeout_s: a safety net for a line that never comes (then AssertionError with the log's tail).
    """
    import time

    deadline = time.monotonic() + timeout_s
    while len(server.log(pattern)) < count:
        if time.monotonic() > deadline or (server.process is not None and server.process.poll() is not None):
            raise AssertionError(f"the server's log has {len(server.log(pattern))} of {count} lines matching "
                                 f"{pattern!r}; its last lines:\n" + "\n".join(server.lines[-30:]))
        time.sleep(0.05)
    return server.log(pattern)


def collision_extent(cid: int, body: int, axis: int) -> tuple[float, float]:
    """(min, max) of the body's contact surface along a world axis, probed with a large flat plate.

    `getAABB` pads convex meshes by a few mm and cylinders by their margin, so it overstates what a fingertip
    touches; the closest distance to a plate is what the contact solver sees.
    """
    import pybullet as p

    half = [0.3, 0.3, 0.3]
    half[axis] = 0.005
    plate = p.createMultiBody(0, p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=cid),
                              physicsClientId=cid)
    ends = []
    for sign in (-1.0, 1.0):
        pos = [0.0, 0.0, 0.0]
        pos[axis] = sign * 0.5
        p.resetBasePositionAndOrientation(plate, pos, [0, 0, 0, 1], physicsClientId=cid)
        gap = min(c[8] for c in p.getClosestPoints(body, plate, 2.0, physicsClientId=cid))
        ends.append(sign * (0.5 - 0.005 - gap))
    p.removeBody(plate, physicsClientId=cid)
    return ends[0], ends[1]


def config_leaves(config, prefix: str = "") -> dict:
    """Every leaf setting of a config dataclass, by dotted path (the single-change and guess tests compare them)."""
    out = {}
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        path = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value):
            out.update(config_leaves(value, path + "."))
        else:
            out[path] = value
    return out
