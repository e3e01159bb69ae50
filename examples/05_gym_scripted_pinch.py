"""The paper's pinch as a scripted policy in gymnasium's action space: approach, then the force and object-position
loops (the protocol's controllers) on the observation alone, then the squeeze; prints the squeezed taxels.

Shows the gymnasium adapter (`workbench.sim.gym`, the optional extra `gym`): `gym.make`, `reset(seed=...,
options={"object": ...})`, flat observations read by part, motor commands turned into actions. The benchmark
condition's references: alpha_o^r is the object position at first contact, the other motors stay open.
Run: python examples/05_gym_scripted_pinch.py [OBJECT] [SEED]
"""

import sys

import gymnasium as gym
import numpy as np

import workbench.sim.gym  # noqa: F401 - registers the environment
from workbench.protocol.controllers import ForceController, ForceControllerConfig, GripController, GripControllerConfig
from workbench.sim.env import OPEN_POSE
from workbench.protocol.config import ProtocolConfig


def main(argv: list[str]) -> int:
    key = argv[0] if argv else "tennis_ball"
    seed = int(argv[1]) if len(argv) > 1 else 0
    pc = ProtocolConfig()
    env = gym.make(workbench.sim.gym.ENV_ID, max_ticks=400)
    adapter = env.unwrapped
    obs, info = env.reset(seed=seed, options={"object": key})
    fingers = {"thumb": 0, "middle": 2}  # their places in the force estimates
    force = {f: ForceController(ForceControllerConfig()) for f in fingers}
    grip = GripController(GripControllerConfig())
    commands = {**OPEN_POSE, "thumb_proximal": pc.approach_duty, "middle_proximal": pc.approach_duty,
                "index_proximal": 0.0}
    alpha_ref, phase, t_phase, total = None, "approach", 0.0, 0.0
    dt = 0.02
    while True:
        f_now = adapter.part(obs, "force_n")
        alpha = float(adapter.part(obs, "object_position_rad")[0])
        t = float(adapter.part(obs, "time_s")[0])
        if phase == "approach" and all(f_now[i] > pc.contact_threshold_n for i in fingers.values()):
            phase, t_phase, alpha_ref = "stabilize", t, alpha
            for f in fingers:
                force[f].reset(pc.approach_duty)
        elif phase == "stabilize" and t - t_phase >= pc.stabilize_s:
            phase, t_phase = "squeeze", t
        elif phase == "squeeze" and t - t_phase >= 1.0:
            break
        if phase != "approach":
            strength = pc.grip_init_n if phase == "stabilize" else pc.grip_squeeze_n
            refs = dict(zip(fingers, grip.step(alpha_ref, alpha, strength, dt)))
            for f, i in fingers.items():
                commands[f"{f}_proximal"] = force[f].step(refs[f], float(f_now[i]), dt)
        obs, reward, terminated, truncated, info = env.step(adapter.action_of(commands))
        total += reward
        if terminated or truncated:
            print(f"{key} (seed {seed}): episode ended in {phase} at {t:.2f} s "
                  f"({'dropped' if terminated else 'out of time'})")
            env.close()
            return 1
    taxels = adapter.part(obs, "taxels_counts").reshape(5, 12)
    print(f"{key} (seed {seed}): pinched at alpha_o^r = {alpha_ref:.3f} rad, held {total * dt:.2f} s; "
          f"alpha_o now {alpha:.3f} rad; forces {f_now[0]:.2f} N (thumb), {f_now[2]:.2f} N (middle)")
    print("squeezed taxels, thumb: " + " ".join(f"{v:.0f}" for v in taxels[0]))
    print("squeezed taxels, middle: " + " ".join(f"{v:.0f}" for v in taxels[2]))
    env.close()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
