"""Where a default trial's wall time goes: stepSimulation, the motor model, the senses, the presentation, the rest.

    python docs/scripts/trial_breakdown.py [--seed 1] [--objects tennis_ball,tomato_soup_can,...]

Runs the bench's objects (`workbench.commands.bench.BENCH_OBJECTS`) in both conditions, one trial each, in one reused
environment (one warm-up trial first, so that the SDF grids and caches are built), with a wall-clock timer around
each of these calls (the timers cost about half a microsecond a call):

- `pybullet.stepSimulation`;
- `Hand.apply`, the motor model before every physics step (voltage motors' torque-speed lines, tendon springs);
- `HandEnv.observe`, the robot's senses at every control tick, and within it `Fingertip.read` (the taxel model);
- `HandEnv.reset`, the hand opened and the operator's presentation search (`clear_of_hand` within it);
- `World.update_softness`, the foam's stiffness per tick;
- the rest: the protocol's phases and controllers, the divergence and drop checks, the recording of the row.

Used for the speed issue's figures in docs/env.md. Wall times move with the machine's load: compare shares.
"""

from __future__ import annotations

import argparse
import collections
import functools
import time

from workbench.commands.bench import BENCH_OBJECTS
from workbench.core.bullet import pybullet as p


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--objects", default=",".join(BENCH_OBJECTS))
    args = ap.parse_args(argv)

    from workbench.sim import env as env_module
    from workbench.sim import hand
    from workbench.sim import tactile
    from workbench.sim import world
    from workbench.protocol.trial import run_trial

    spent: dict[str, float] = collections.defaultdict(float)
    calls: collections.Counter = collections.Counter()

    def timed(owner, name: str, label: str) -> None:
        original = getattr(owner, name)

        @functools.wraps(original)
        def wrapper(*a, **k):
            t0 = time.perf_counter()
            try:
                return original(*a, **k)
            finally:
                spent[label] += time.perf_counter() - t0
                calls[label] += 1
        setattr(owner, name, wrapper)

    order = ("stepSimulation", "motor model (Hand.apply)", "senses (HandEnv.observe)",
             "  of which taxels (Fingertip.read)", "presentation (HandEnv.reset)",
             "  of which the search (clear_of_hand)", "foam update (World.update_softness)")
    timed(p, "stepSimulation", "stepSimulation")
    timed(hand.Hand, "apply", "motor model (Hand.apply)")
    timed(env_module.HandEnv, "observe", "senses (HandEnv.observe)")
    timed(tactile.Fingertip, "read", "  of which taxels (Fingertip.read)")
    timed(env_module.HandEnv, "reset", "presentation (HandEnv.reset)")
    timed(env_module.HandEnv, "clear_of_hand", "  of which the search (clear_of_hand)")
    timed(world.World, "update_softness", "foam update (World.update_softness)")

    objects = args.objects.split(",")
    with env_module.HandEnv() as env:
        run_trial(objects[0], "stabilized", args.seed + 1000, env=env)  # warm-up
        spent.clear()
        calls.clear()
        n, t0 = 0, time.perf_counter()
        for key in objects:
            for condition in ("stabilized", "benchmark"):
                run_trial(key, condition, args.seed, env=env)
                n += 1
        wall = time.perf_counter() - t0
    print(f"{n} trials, {1e3 * wall / n:.0f} ms wall per trial")
    top = [k for k in order if not k.startswith(" ")]
    for label in order:
        seconds = spent[label]
        print(f"  {label:40s} {1e3 * seconds / n:7.1f} ms per trial ({100 * seconds / wall:4.1f} %), "
              f"{calls[label] / n:6.0f} calls of {1e6 * seconds / max(calls[label], 1):7.1f} us")
    rest = wall - sum(spent[k] for k in top)
    print(f"  {'the rest (protocol, controllers, checks)':40s} {1e3 * rest / n:7.1f} ms per trial "
          f"({100 * rest / wall:4.1f} %)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
