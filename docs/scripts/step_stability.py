"""Whether the hand's explicit motor and tendon torques are stable at a physics step (docs/env.md, "The physics
step").

    python docs/scripts/step_stability.py --steps 0.002,0.0021,0.0022,0.0025 --ticks 10

For each step (s) it presents the golf ball (trial seed 0) and holds the open hand still for `--ticks` control
ticks (no command: only the motors' back-EMF and the tendon springs act), recording every driven joint's speed
before each physics step. It prints the joint that reversed at every step with the largest speeds
(`Hand.step_oscillation`), and that joint's speed over the first 40 steps: at a stable step they stay near
zero; past it they flip sign at every step and grow, to PyBullet's 100 rad/s clamp. The divergence check of
`HandEnv.step` is switched off here, so that the growth can be seen.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

import workbench.sim.env as env_module
from workbench.sim.env import HandEnv
from workbench.protocol.trial import TrialConfig


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", default="0.002,0.0021,0.0022,0.0025", help="physics steps (s), comma-separated")
    parser.add_argument("--ticks", type=int, default=10, help="control ticks to hold the hand still")
    args = parser.parse_args()
    env_module.HAND_OSCILLATION_RAD_S = float("inf")  # watch the divergence instead of stopping at it
    base = TrialConfig()
    for dt in (float(v) for v in args.steps.split(",")):
        config = replace(base, world=replace(base.world, physics=replace(base.world.physics, time_step_s=dt)))
        with HandEnv(config) as env:
            env.reset(object_key="golf_ball", seed=0, observe=False)
            hand = env.world.hand
            speeds, worst = [], ("", 0.0)
            apply = hand.apply

            def recorded_apply():
                nonlocal worst
                apply()
                speeds.append([s[1] for s in hand._states])
                joint, speed = hand.step_oscillation()
                if speed > worst[1]:
                    worst = (joint, speed)

            hand.apply = recorded_apply
            env.step(n_ticks=args.ticks)
            speeds = np.array(speeds)
            joint = worst[0] or hand._torque_joint_names[int(np.abs(speeds).max(axis=0).argmax())]
            column = hand._torque_joint_names.index(joint)
            print(f"{1e3 * dt:g} ms: largest reversal at every step {worst[1]:.2f} rad/s ({joint or '-'}); "
                  f"{joint} over the first 40 steps (rad/s): {np.round(speeds[:40, column], 1).tolist()}")


if __name__ == "__main__":
    main()
