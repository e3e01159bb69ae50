"""Where a default trial's wall time goes: stepSimulation, the motor model, the senses, the presentation, the rest.

A wall-clock timer wraps each of these calls while the trials run (it costs about half a microsecond a call)
and is taken off after:

- `pybullet.stepSimulation`;
- `Hand.apply`, the motor model before every physics step (voltage motors' torque-speed lines, tendon springs);
- `HandEnv.observe`, the robot's senses at every control tick, and within it `Fingertip.read` (the taxel model);
- `HandEnv.reset`, the hand opened and the operator's presentation search (`HandEnv.clear_of_hand` within it);
- `World.update_softness`, the foam's stiffness per tick;
- the rest: the protocol's phases and controllers, the divergence and drop checks, the recording of the row.

Wall times move with the machine's load: compare shares.
"""

from __future__ import annotations

import collections
import contextlib
import functools
import time
from typing import Iterator, Sequence

from workbench.benchmarks.trials import BENCH_OBJECTS, CONDITIONS

#: (label, nested): the timed calls in print order; a nested one runs inside the one above it.
LABELS = (("stepSimulation", False), ("motor model (Hand.apply)", False), ("senses (HandEnv.observe)", False),
          ("taxels (Fingertip.read)", True), ("presentation (HandEnv.reset)", False),
          ("the search (HandEnv.clear_of_hand)", True), ("foam update (World.update_softness)", False))


def _targets() -> dict[str, tuple[object, str]]:
    from workbench.core.bullet import pybullet
    from workbench.sim.env import HandEnv
    from workbench.sim.hand import Hand
    from workbench.sim.tactile import Fingertip
    from workbench.sim.world import World

    return {"stepSimulation": (pybullet, "stepSimulation"), "motor model (Hand.apply)": (Hand, "apply"),
            "senses (HandEnv.observe)": (HandEnv, "observe"), "taxels (Fingertip.read)": (Fingertip, "read"),
            "presentation (HandEnv.reset)": (HandEnv, "reset"),
            "the search (HandEnv.clear_of_hand)": (HandEnv, "clear_of_hand"),
            "foam update (World.update_softness)": (World, "update_softness")}


@contextlib.contextmanager
def timed_calls(spent: dict[str, float], calls: collections.Counter) -> Iterator[None]:
    """Wrap each call of `LABELS` with a timer adding to spent[label] (s) and calls[label]; unwrap on exit. A
    call its owner no longer has is left out."""
    wrapped = []
    try:
        for label, (owner, name) in _targets().items():
            original = getattr(owner, name, None)
            if original is None:
                continue

            @functools.wraps(original)
            def wrapper(*a, _original=original, _label=label, **k):
                t0 = time.perf_counter()
                try:
                    return _original(*a, **k)
                finally:
                    spent[_label] += time.perf_counter() - t0
                    calls[_label] += 1

            wrapped.append((owner, name, vars(owner).get(name)))
            setattr(owner, name, wrapper)
        yield
    finally:
        for owner, name, own in reversed(wrapped):
            if own is None:  # inherited: the class's own attribute was the wrapper
                delattr(owner, name)
            else:
                setattr(owner, name, own)


def bench_breakdown(seed: int = 1, *, objects: Sequence[str] = BENCH_OBJECTS) -> dict:
    """One trial of each object in both conditions in one reused environment (after a warm-up trial, so that the
    SDF grids and caches are built), each call of `LABELS` timed.

    Returns:
        n (trials), wall_s (all of them), and per label of `LABELS`: spent_s (wall) and calls; rest_s, the wall
        time outside the top-level labels.
    """
    from workbench.protocol.trial import run_trial
    from workbench.sim.env import HandEnv

    spent: dict[str, float] = collections.defaultdict(float)
    calls: collections.Counter = collections.Counter()
    with timed_calls(spent, calls), HandEnv() as env:
        run_trial(objects[0], "stabilized", seed + 1000, env=env)  # warm-up
        spent.clear()
        calls.clear()
        n, t0 = 0, time.perf_counter()
        for key in objects:
            for condition in CONDITIONS:
                run_trial(key, condition, seed, env=env)
                n += 1
        wall = time.perf_counter() - t0
    top = [label for label, nested in LABELS if not nested]
    return {"n": n, "wall_s": wall, "rest_s": wall - sum(spent[k] for k in top),
            "spent_s": {label: spent[label] for label, _ in LABELS}, "calls": {label: calls[label] for label, _ in LABELS}}
