"""What the environment hands out at a control tick: what the robot senses (`Observation`) and what a viewer draws
(`Frame`, ground truth). `workbench.sim.env.HandEnv` builds both (`observe`, `frame`); `workbench.sim.env`
re-exports them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from workbench.sim.hand import ENCODER_CHANNELS, MOTORS


@dataclass(frozen=True)
class Observation:
    """What the robot senses at one control tick, and what it computes from that alone.

    Attributes:
        time_s: simulated time (s).
        taxels_counts: fingertip -> its 12 taxel responses (raw counts 0..255, shape (12,)), for the fingertips
            read (`HandEnv.observe(fingertips=...)`; all five by default).
        force_n: fingertip -> the paper's force estimate ||sum_i s_i n_i|| / K_cal (N), same keys.
        encoders_deg: the 15 hall-effect channels, `hand.ENCODER_CHANNELS` order, shape (15,) (deg).
        motor_positions_rad: the 9 motors' own angles, `hand.MOTORS` order, shape (9,) (rad).
        voltage_commands: the latched duty cycles of the 3 proximal motors, `hand.VOLTAGE_MOTORS` order (3,).
        contact_m: thumb and middle contact points (world, m), from the taxel centroids and forward kinematics
            of the encoders, shape (2, 3).
        object_position_rad: alpha_o (paper, Fig. 2) from `contact_m` and the sensed proximal joint axes (rad).
        pinch_width_m: d, the distance between the two contact points (m).
    """

    time_s: float
    taxels_counts: Mapping[str, np.ndarray]
    force_n: Mapping[str, float]
    encoders_deg: np.ndarray
    motor_positions_rad: np.ndarray
    voltage_commands: np.ndarray
    contact_m: np.ndarray
    object_position_rad: float
    pinch_width_m: float

    def encoders(self, channels: Sequence[str]) -> np.ndarray:
        """The named encoder channels (deg), in the order given."""
        index = {c: i for i, c in enumerate(ENCODER_CHANNELS)}
        return np.array([self.encoders_deg[index[c]] for c in channels])

    def motor(self, name: str) -> float:
        """One motor's angle (rad)."""
        return float(self.motor_positions_rad[MOTORS.index(name)])


@dataclass(frozen=True)
class Frame:
    """What a viewer draws: the hand's links and the object, ground truth.

    Attributes:
        time_s: simulated time (s).
        links: link name (`r_hand`, `r_hand_thumb_0`, ...) -> world pose (7,): position (m), quaternion xyzw.
        object_pose: the object's own frame in the world (7,): position (m), quaternion xyzw; NaN without object.
    """

    time_s: float
    links: Mapping[str, np.ndarray]
    object_pose: np.ndarray = field(default_factory=lambda: np.full(7, np.nan))
