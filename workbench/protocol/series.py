"""What a trial records at each control tick: the series row (`TrialResult.series`, docs/dataset.md lists its
columns), and the `Tick` a live viewer is called back with.

A row carries what a replay needs to draw the scene without stepping physics (`workbench.data.reopen.replay`): the
object's pose (`obj_*`) and every hand joint's true angle (`joint_<finger>_<k>_rad`, `SCENE_JOINT_COLUMNS`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from workbench.sim.env import PINCH_FINGERS, HandEnv
from workbench.sim.hand import ENCODER_CHANNELS, FINGERS
from workbench.sim.observation import Frame


#: The series' joint-angle columns (rad, ground truth): every revolute joint of the hand, `<finger>_<0..3>`.
SCENE_JOINT_COLUMNS: tuple[str, ...] = tuple(f"joint_{f}_{k}_rad" for f in FINGERS for k in range(4))


@dataclass(frozen=True)
class Tick:
    """One control tick of a running trial, as a live viewer receives it (`on_tick(tick)`).

    Attributes:
        time_s: simulated time of the tick (s).
        phase: the running phase ("approach", "stabilize", "squeeze", "wrap").
        row: the tick's series row (the columns of `TrialResult.series`); the same row a recorded trial keeps.
        phase_end_s: phase -> its end time (s), for the phases ended so far.
        features: the features read so far (name -> value: degrees or counts; all 45 once the wrap has ended).
        frame: the hand's link poses and the object's pose at the tick (`HandEnv.frame`).
    """

    time_s: float
    phase: str
    row: Mapping[str, Any]
    phase_end_s: Mapping[str, float]
    features: Mapping[str, float]
    frame: Frame


def series_row(env: HandEnv, s: dict, *, phase: str, f_ref: Mapping[str, float], alpha_ref: float,
               grip_ref: float) -> dict[str, Any]:
    """The series row of this control tick: sensors, references, commands, and ground truth for the recording.

    Args:
        env: the trial's environment (its time, the hand's commands, motor angles, object pose).
        s: the tick's sensor reading (`ScriptedProtocol.sense`).
        phase: the running phase.
        f_ref: the fingertip force references (finger -> N).
        alpha_ref: the object-position reference (rad).
        grip_ref: the grip reference (N).

    Returns:
        The row: column -> value.
    """
    info = env.info()
    pos, orn = info["object_position_m"], info["object_orientation_xyzw"]
    enc = s["enc"]
    commands = env.hand.commands
    row = {"t_s": env.time_s, "phase": phase,
           "f_thumb_n": s["force"]["thumb"], "f_middle_n": s["force"]["middle"],
           "f_thumb_ref_n": f_ref["thumb"], "f_middle_ref_n": f_ref["middle"],
           "grip_n": (s["force"]["thumb"] + s["force"]["middle"]) / 2.0, "grip_ref_n": grip_ref,
           "alpha_rad": s["alpha"], "alpha_ref_rad": alpha_ref, "d_m": s["d"],
           "duty_thumb": float(commands[0]), "duty_middle": float(commands[2])}
    row.update({f"enc_{c}_deg": float(v) for c, v in zip(ENCODER_CHANNELS, enc)})
    mp = env.motor_positions()
    row.update({f"motor_{m}_rad": float(v) for m, v in mp.items()})
    for f, counts in s["taxels"].items():
        row.update({f"taxel_{f}_{i:02d}": float(v) for i, v in enumerate(counts)})
    row.update({"obj_x_m": pos[0], "obj_y_m": pos[1], "obj_z_m": pos[2],
                "obj_qx": orn[0], "obj_qy": orn[1], "obj_qz": orn[2], "obj_qw": orn[3]})
    for f in PINCH_FINGERS:
        row.update({f"contact_{f}_{k}_m": float(v) for k, v in zip("xyz", s["contact"][f])})
    # ground truth for a replay: with the object's pose above, every joint's angle draws the scene without physics
    row.update({f"joint_{j}_rad": float(q) for j, q in env.world.hand.joint_positions().items()})
    return row
