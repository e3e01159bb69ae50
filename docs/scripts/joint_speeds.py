"""How fast the hand's motor- and tendon-driven joints move at the default physics step, against the divergence
check of `HandEnv.step` (`env.HAND_OSCILLATION_RAD_S`; docs/env.md, "The physics step").

    python docs/scripts/joint_speeds.py --trials 1 --seeds 72

Two figures. (1) The fastest driven joint over the protocol: trial 0 (collection seed 0) of every catalog object
in both conditions, the joints' speeds sampled once per control tick. (2) The largest per-step reversal
(`Hand.step_oscillation`, checked before every physics step) under random gym policies: `--seeds` seeds x 3
objects (sponge, golf ball, tomato soup can) x 100 ticks of uniform random actions. The check itself is switched
off here, so that what it would see can be printed.
"""

from __future__ import annotations

import argparse

import numpy as np
import pybullet as p

import workbench.sim.env as env_module
from workbench.data.dataset import trial_seed
from workbench.sim.env import HandEnv
from workbench.sim.gym import HandGymEnv
from workbench.objects.catalog import open_catalog
from workbench.protocol.trial import ScriptedProtocol, TrialFailed


def protocol_peak(trials: int) -> tuple[float, str]:
    """(speed rad/s, joint) of the fastest driven joint over the protocol's trials, sampled per tick."""
    env = HandEnv()
    hand = env.world.hand
    peak = (0.0, "")

    def on_tick(protocol, row):
        nonlocal peak
        states = p.getJointStates(hand.body, hand._torque_joints, physicsClientId=env.world.client)
        for name, state in zip(hand._torque_joint_names, states):
            if abs(state[1]) > peak[0]:
                peak = (abs(state[1]), name)

    for key in open_catalog(None).keys:
        for condition in ("stabilized", "benchmark"):
            for trial in range(trials):
                try:
                    ScriptedProtocol(env, condition, on_tick=on_tick).run(key, trial_seed(0, key, trial))
                except TrialFailed:
                    pass
    env.close()
    return peak


def random_policy_reversal(seeds: int) -> tuple[float, str]:
    """(speed rad/s, joint) of the largest per-step reversal under random policies."""
    env = HandGymEnv(max_ticks=100)
    hand = env.env.world.hand
    worst = (0.0, "")
    apply = hand.apply

    def checked_apply():
        nonlocal worst
        apply()
        joint, speed = hand.step_oscillation()
        if speed > worst[0]:
            worst = (speed, joint)

    hand.apply = checked_apply
    for seed in range(seeds):
        for key in ("sponge", "golf_ball", "tomato_soup_can"):
            env.reset(seed=seed, options={"object": key})
            rng = np.random.default_rng(seed)
            for _ in range(100):
                _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 9).astype(np.float32))
                if terminated or truncated:
                    break
    env.close()
    return worst


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=1, help="protocol trials per object and condition")
    parser.add_argument("--seeds", type=int, default=72, help="random-policy seeds")
    args = parser.parse_args()
    limit = env_module.HAND_OSCILLATION_RAD_S
    env_module.HAND_OSCILLATION_RAD_S = float("inf")  # see what the check would see
    speed, joint = protocol_peak(args.trials)
    print(f"protocol, {args.trials} trial(s) per object and condition: fastest driven joint {speed:.1f} rad/s "
          f"({joint}), sampled per tick")
    speed, joint = random_policy_reversal(args.seeds)
    print(f"random policies, {args.seeds} seeds x 3 objects x 100 ticks: largest reversal at every step "
          f"{speed:.1f} rad/s ({joint}); HandEnv.step stops a trial above {limit:g}")


if __name__ == "__main__":
    main()
