"""What one physics step costs in a held pinch, and what the solver's settings change (docs/env.md, "Speed").

    python docs/scripts/step_cost.py [--objects tennis_ball,potted_meat_can,wood_cube] [--steps 500]

For each object: a benchmark trial up to the end of its stabilization, then `--steps` physics steps (with the
motor model before each, as in a trial) from the same saved state under each setting, timing stepSimulation
alone; then the same with the fingers' torques withheld, so that the grip opens and the contacts go (the cost of
a step without contacts). Timings are wall clock: run it on an idle machine.
"""

from __future__ import annotations

import argparse
import time

import pybullet as p

from workbench.sim.env import HandEnv
from workbench.protocol.trial import ScriptedProtocol

#: PyBullet's default solverResidualThreshold (its quickstart guide, setPhysicsEngineParameter); the world
#: does not change it and getPhysicsEngineParameters does not report it.
DEFAULT_RESIDUAL = 1e-7

SETTINGS = {
    "20 iterations (default)": {},
    "10 iterations": {"numSolverIterations": 10},
    "5 iterations": {"numSolverIterations": 5},
    "1 iteration": {"numSolverIterations": 1},
    "residual threshold 1e-4": {"solverResidualThreshold": 1e-4},
}


def step_us(world, n: int) -> float:
    start = world.step_wall_s
    world.step(n)
    return (world.step_wall_s - start) / n * 1e6


def bare_step_us(world, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        p.stepSimulation(physicsClientId=world.client)
    return (time.perf_counter() - t0) / n * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--objects", default="tennis_ball,potted_meat_can,wood_cube")
    parser.add_argument("--steps", type=int, default=500)
    args = parser.parse_args()
    for key in args.objects.split(","):
        with HandEnv() as env:
            ScriptedProtocol(env, "benchmark", stop_after="stabilize").run(key, 0)
            world, c = env.world, env.world.client
            contacts = len(p.getContactPoints(world.hand.body, world.object_body, physicsClientId=c))
            saved = p.saveState(physicsClientId=c)
            default = p.getPhysicsEngineParameters(physicsClientId=c)
            row = []
            for name, change in SETTINGS.items():
                p.restoreState(saved, physicsClientId=c)
                p.setPhysicsEngineParameter(numSolverIterations=default["numSolverIterations"],
                                            solverResidualThreshold=DEFAULT_RESIDUAL,
                                            physicsClientId=c)
                if change:
                    p.setPhysicsEngineParameter(physicsClientId=c, **change)
                row.append(f"{name} {step_us(world, args.steps):.0f} us")
            p.restoreState(saved, physicsClientId=c)
            p.setPhysicsEngineParameter(numSolverIterations=default["numSolverIterations"],
                                        solverResidualThreshold=DEFAULT_RESIDUAL,
                                        physicsClientId=c)
            bare_step_us(world, args.steps)  # no torques: the grip opens, the contacts go
            left = len(p.getContactPoints(world.hand.body, world.object_body, physicsClientId=c))
            row.append(f"no contacts ({left} left) {bare_step_us(world, args.steps):.0f} us")
            print(f"{key} ({contacts} contact points): " + "; ".join(row), flush=True)


if __name__ == "__main__":
    main()
