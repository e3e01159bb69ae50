"""Wall time of the motor model, `Hand.apply` (called before every physics step), in a held pinch.

    python docs/scripts/motor_model_cost.py

A benchmark trial up to the end of its stabilization (tennis ball, seed 0), then 5 rounds of 5,000 calls of
`Hand.apply` with no physics step between them; prints the best round's time per call (docs/env.md). Run it with
another checkout first on PYTHONPATH to compare two versions.
"""

from __future__ import annotations

import time

from workbench.sim.env import HandEnv
from workbench.protocol.trial import ScriptedProtocol


def main() -> None:
    with HandEnv() as env:
        ScriptedProtocol(env, "benchmark", stop_after="stabilize").run("tennis_ball", 0)
        hand = env.world.hand
        best = float("inf")
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(5000):
                hand.apply()
            best = min(best, (time.perf_counter() - t0) / 5000)
        print(f"Hand.apply: {1e6 * best:.2f} us per call (best of 5 x 5,000)")


if __name__ == "__main__":
    main()
