"""The iCub v2 right hand's wiring: its 9 motors, the joints each drives (the coupling), the 15 hall-effect encoder
channels, and the kinematic table the URDF is generated from (`urdf/icub_hand_v2_joints.csv`).

The coupling table is spelled out in `workbench.sim.hand`'s docstring; `workbench.sim.hand` re-exports every name here.
"""

from __future__ import annotations

import csv
import functools
import math
from typing import Literal

import numpy as np

from workbench.core import paths

Finger = Literal["thumb", "index", "middle", "ring", "little"]
#: The five fingers, thumb to little.
FINGERS: tuple[str, ...] = ("thumb", "index", "middle", "ring", "little")
#: The phalanx joints that carry a hall-effect encoder: k = 1 (proximal), 2 (middle), 3 (distal).
PHALANX_JOINTS: tuple[int, ...] = (1, 2, 3)
#: The 15 hall-effect encoder channels of the iCub v2 hand, `<finger>_<k>`, in the order of `Hand.encoders_deg()`.
ENCODER_CHANNELS: tuple[str, ...] = tuple(f"{f}_{k}" for f in FINGERS for k in PHALANX_JOINTS)

#: The 9 motors (iCub arm joints 7..15), in command order (`HandEnv.step`, the gym action).
MOTORS: tuple[str, ...] = (
    "adduction", "thumb_opposition", "thumb_proximal", "thumb_distal", "index_proximal",
    "index_distal", "middle_proximal", "middle_distal", "ring_little",
)
#: Motors driven by a voltage-like (PWM) command through the DC motor model; the others are position-controlled.
VOLTAGE_MOTORS: tuple[str, ...] = ("thumb_proximal", "index_proximal", "middle_proximal")

#: motor -> ((joint suffix, ratio joint/motor), ...)
COUPLING: dict[str, tuple[tuple[str, float], ...]] = {
    "adduction": (("index_0", -1.0), ("ring_0", 1.0), ("little_0", 1.0)),
    "thumb_opposition": (("thumb_0", 1.0),),
    "thumb_proximal": (("thumb_1", 1.0),),
    "thumb_distal": (("thumb_2", 0.5), ("thumb_3", 0.5)),
    "index_proximal": (("index_1", 1.0),),
    "index_distal": (("index_2", 0.5), ("index_3", 0.5)),
    "middle_proximal": (("middle_1", 1.0),),
    "middle_distal": (("middle_2", 0.5), ("middle_3", 0.5)),
    "ring_little": tuple((f"{f}_{k}", 1.0 / 3.0) for f in ("ring", "little") for k in (1, 2, 3)),
}
#: Position-controlled motors whose coupled joints are driven through elastic tendons (spring + damper per joint);
#: the other position motors (adduction, thumb opposition) drive their joints through stiff position servos.
ELASTIC_MOTORS: tuple[str, ...] = ("thumb_distal", "index_distal", "middle_distal", "ring_little")
#: Joints that no motor drives: held at zero by a position servo.
UNACTUATED: tuple[str, ...] = ("middle_0",)

#: Centre of the palm box in the palm frame (m), as generated in urdf/generate_hand.py.
PALM_CENTER_M = (-0.031, 0.009, 0.0125)

#: finger -> its fingertip (distal) link
FINGERTIP_LINK = {f: f"r_hand_{f}_3" for f in FINGERS}


def joint_origins() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Joint suffix -> (origin position (3,) m, origin rotation (3, 3)) in the parent link's frame, from the
    kinematic table the URDF is generated from (rpy as URDF: R = Rz(yaw) Ry(pitch) Rx(roll)).

    The table is read once per process (every `Hand`, one per episode, asks for it); the arrays are shared and
    read-only."""
    return dict(_joint_origins())


@functools.lru_cache(maxsize=None)
def _joint_origins() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    out = {}
    with (paths.URDF_DIR / "icub_hand_v2_joints.csv").open() as fh:
        for r in csv.DictReader(line for line in fh if not line.startswith("#")):
            if r["type"] != "revolute":
                continue
            cr, sr = math.cos(float(r["roll"])), math.sin(float(r["roll"]))
            cp, sp = math.cos(float(r["pitch"])), math.sin(float(r["pitch"]))
            cy, sy = math.cos(float(r["yaw"])), math.sin(float(r["yaw"]))
            rot = np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                            [-sp, cp * sr, cp * cr]])
            xyz = np.array([float(r["x"]), float(r["y"]), float(r["z"])])
            xyz.flags.writeable = rot.flags.writeable = False
            out[r["child"].removeprefix("r_hand_")] = (xyz, rot)
    return out

