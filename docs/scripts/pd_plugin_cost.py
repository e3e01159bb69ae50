"""Could PyBullet's pdControlPlugin take the motor model out of Python? Its cost and its agreement, measured.

    python docs/scripts/pd_plugin_cost.py [--steps 2000]

The hand's motor model (workbench/sim/hand.py, `Hand.apply`) computes, before every 2 ms physics step, the voltage
motors' torque-speed line st * (u - qdot / w0) and the tendons' spring-damper k (r q_m - q) - c qdot, in
Python, from one getJointStates call, and sends them with one TORQUE_CONTROL call. Both laws are PD laws:
kd (qdot* - qdot) with kd = st / w0, qdot* = w0 u for the motors, and kp (q* - q) - kd qdot for the tendons, so
PyBullet's PD_CONTROL mode (computed by its pdControlPlugin before each step) could apply them with the
commands set once per 20 ms control tick. This script drives the same hand through the same commands both
ways (commands changed every 10 steps, as the control loop does) and prints the wall time of each and the
largest difference of the driven joints' angles. Used for issue 10's closing note.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from workbench.core.bullet import pybullet as p


def _drive(use_plugin: bool, steps: int) -> tuple[np.ndarray, float]:
    from workbench.sim.env import OPEN_POSE
    from workbench.protocol.config import TrialConfig
    from workbench.sim.world import World

    w = World(TrialConfig().world)
    hand, c = w.hand, w.client
    if use_plugin:
        p.loadPlugin("pdControlPlugin", physicsClientId=c)
    hand.reset(OPEN_POSE)
    elastic = [m for m, _ in hand._spring_coupling]
    traj = []
    t0 = time.perf_counter()
    for i in range(steps):
        if i % 10 == 0:  # a control tick: new commands
            u = 0.5 * np.sin(0.1 * (i // 10))
            hand.commands[:] = [u, -u, u]
            for m in set(elastic):
                hand.position_targets[m] = 0.5 + 0.4 * np.sin(0.05 * (i // 10))
            hand._targets_dirty = True
            if use_plugin:
                st, w0 = hand._stall_n_m, hand._no_load_rad_s
                cu = [min(max(float(x), -1.0), 1.0) for x in hand.commands]
                p.setJointMotorControlArray(hand.body, hand._voltage_joints, p.PD_CONTROL, targetPositions=[0.0] * 3,
                                            targetVelocities=[w0 * x for x in cu], forces=[st] * 3,
                                            positionGains=[0.0] * 3, velocityGains=[st / w0] * 3, physicsClientId=c)
                targets = [hand.position_targets[m] * r for m, r in hand._spring_coupling]
                n = len(targets)
                p.setJointMotorControlArray(hand.body, hand._spring_joints, p.PD_CONTROL, targetPositions=targets,
                                            targetVelocities=[0.0] * n, forces=[hand._tendon_max_n_m] * n,
                                            positionGains=[hand._tendon_k] * n,
                                            velocityGains=[hand._tendon_c] * n, physicsClientId=c)
        if not use_plugin:
            hand.apply()
        p.stepSimulation(physicsClientId=c)
        if i % 100 == 0:
            traj.append([s[0] for s in p.getJointStates(hand.body, hand._torque_joints, physicsClientId=c)])
    wall = time.perf_counter() - t0
    w.close()
    return np.array(traj), wall


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5, help="alternating runs of each; the minimum wall time counts")
    args = ap.parse_args(argv)
    runs = {False: [], True: []}
    for _ in range(args.repeats):
        for plugin in (False, True):
            runs[plugin].append(_drive(plugin, args.steps))
    a, t_python = runs[False][0][0], min(t for _, t in runs[False])
    b, t_plugin = runs[True][0][0], min(t for _, t in runs[True])
    print(f"{args.steps} physics steps, fastest of {args.repeats}: Python motor model {t_python:.3f} s wall, "
          f"pdControlPlugin {t_plugin:.3f} s "
          f"({t_plugin / t_python:.1f}x); largest joint-angle difference {np.abs(a - b).max():.2e} rad over a "
          f"{np.ptp(a, axis=0).max():.2f} rad range")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
