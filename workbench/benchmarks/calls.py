"""The cost of single calls in a held pinch or a presentation: a physics step under the solver's settings, the
motor model (`Hand.apply`), the operator's presentation (`HandEnv.reset`)."""

from __future__ import annotations

import collections
import contextlib
import functools
import time
from typing import Iterator, Sequence

#: PyBullet's default solverResidualThreshold (its quickstart guide, setPhysicsEngineParameter); the world does
#: not change it and getPhysicsEngineParameters does not report it.
DEFAULT_RESIDUAL = 1e-7
#: Solver settings whose physics step is timed (PyBullet's setPhysicsEngineParameter keywords).
SOLVER_SETTINGS = {
    "20 iterations (default)": {},
    "10 iterations": {"numSolverIterations": 10},
    "5 iterations": {"numSolverIterations": 5},
    "1 iteration": {"numSolverIterations": 1},
    "residual threshold 1e-4": {"solverResidualThreshold": 1e-4},
}
SOLVER_OBJECTS = ("tennis_ball", "potted_meat_can", "wood_cube")
PRESENTATION_OBJECTS = ("tennis_ball", "tomato_soup_can", "sponge", "golf_ball", "plush_toy", "rubiks_cube",
                        "gelatin_box", "stress_ball")
#: The PyBullet calls counted per presentation.
COUNTED = ("getClosestPoints", "resetJointState")


def _held(env, object_key: str) -> None:
    from workbench.protocol.trial import ScriptedProtocol

    ScriptedProtocol(env, "benchmark", stop_after="stabilize").run(object_key, 0)


def bench_solver(object_key: str, *, steps: int = 500) -> dict:
    """A benchmark trial up to the end of its stabilization, then `steps` physics steps (the motor model before
    each, as in a trial) from the same saved state under each of `SOLVER_SETTINGS`, stepSimulation alone timed;
    then the same without the motor model, so that the grip opens and the contacts go.

    Returns:
        contacts (hand-object contact points when held), step_us (setting -> wall us per step),
        contacts_left (after the grip opened), no_contact_step_us.
    """
    from workbench.core.bullet import pybullet as p
    from workbench.sim.env import HandEnv

    with HandEnv() as env:
        _held(env, object_key)
        world, c = env.world, env.world.client
        contacts = len(p.getContactPoints(world.hand.body, world.object_body, physicsClientId=c))
        saved = p.saveState(physicsClientId=c)
        default = p.getPhysicsEngineParameters(physicsClientId=c)

        def restore() -> None:
            p.restoreState(saved, physicsClientId=c)
            p.setPhysicsEngineParameter(numSolverIterations=default["numSolverIterations"],
                                        solverResidualThreshold=DEFAULT_RESIDUAL, physicsClientId=c)

        step_us = {}
        for name, change in SOLVER_SETTINGS.items():
            restore()
            if change:
                p.setPhysicsEngineParameter(physicsClientId=c, **change)
            start = world.step_wall_s
            world.step(steps)
            step_us[name] = (world.step_wall_s - start) / steps * 1e6
        restore()

        def bare() -> float:
            t0 = time.perf_counter()
            for _ in range(steps):
                p.stepSimulation(physicsClientId=c)
            return (time.perf_counter() - t0) / steps * 1e6

        bare()  # no torques: the grip opens, the contacts go
        left = len(p.getContactPoints(world.hand.body, world.object_body, physicsClientId=c))
        return {"contacts": contacts, "step_us": step_us, "contacts_left": left, "no_contact_step_us": bare()}


def bench_motor_model(*, calls: int = 5000, rounds: int = 5, object_key: str = "tennis_ball") -> dict:
    """`Hand.apply` (called before every physics step) in a held pinch: `rounds` rounds of `calls` calls with no
    physics step between them.

    Returns:
        apply_us: the best round's wall time per call (us).
    """
    from workbench.sim.env import HandEnv

    with HandEnv() as env:
        _held(env, object_key)
        hand = env.world.hand
        best = float("inf")
        for _ in range(rounds):
            t0 = time.perf_counter()
            for _ in range(calls):
                hand.apply()
            best = min(best, (time.perf_counter() - t0) / calls)
    return {"apply_us": 1e6 * best}


@contextlib.contextmanager
def counted_calls(counts: collections.Counter) -> Iterator[None]:
    """Count the `COUNTED` PyBullet calls into `counts` (every module calls them through the one pybullet
    module); uncounted again on exit."""
    from workbench.core.bullet import pybullet as p

    originals = {name: getattr(p, name) for name in COUNTED}
    try:
        for name, original in originals.items():

            @functools.wraps(original)
            def wrapper(*a, _original=original, _name=name, **k):
                counts[_name] += 1
                return _original(*a, **k)

            setattr(p, name, wrapper)
        yield
    finally:
        for name, original in originals.items():
            setattr(p, name, original)


def bench_presentation(*, objects: Sequence[str] = PRESENTATION_OBJECTS, seed: int = 0, trials: int = 10) -> dict:
    """CPU time of the operator's presentation (`HandEnv.reset`: the placement draw and the kinematic search),
    over trials 0..trials-1 of collection seed `seed` per object, with the PyBullet calls it makes.

    Returns:
        object -> {cpu_ms (mean per presentation), getClosestPoints and resetJointState (calls per
        presentation)}, and "all" over every presentation.
    """
    from workbench.core.seeds import trial_seed
    from workbench.sim.env import HandEnv

    out, total = {}, collections.Counter()
    counts: collections.Counter = collections.Counter()
    with counted_calls(counts), HandEnv() as env:
        for key in objects:
            counts.clear()
            start = time.process_time()
            for k in range(trials):
                env.reset(object_key=key, seed=trial_seed(seed, key, k), observe=False)
            cpu = time.process_time() - start
            total.update(counts)
            total["cpu"] += cpu
            out[key] = {"cpu_ms": 1e3 * cpu / trials, **{name: counts[name] / trials for name in COUNTED}}
    n = trials * len(objects)
    out["all"] = {"cpu_ms": 1e3 * total["cpu"] / n, **{name: total[name] / n for name in COUNTED}}
    return out
