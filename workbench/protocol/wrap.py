"""The wrap's stop rule (paper, Section IV-B, phase 6; the iCub controller's two stages) on the robot's own sensors.

`WrapStop` decides, tick by tick, when each of the index, ring and little fingers stops closing; `wrap_press_rad`
sizes the lag by which a stalled finger's motor leads its encoders. `workbench.protocol.trial.ScriptedProtocol.wrap`
drives the motors with them.
"""

from __future__ import annotations

import numpy as np

from workbench.protocol.config import ProtocolConfig
from workbench.sim.hand import COUPLING, ENCODER_CHANNELS

WRAP_FINGERS = ("index", "ring", "little")
# the wrap's tendon-coupled joints -> their coupling ratio (joint angle per motor angle)
RATIO = {j: r for m in ("index_distal", "ring_little") for j, r in COUPLING[m]}
# distal joint to the middle of the taxel span (10.3-20.9 mm, urdf/README.md): where a wrap press is sized
WRAP_PRESS_LEVER_M = 0.0156


def wrap_press_rad(config: ProtocolConfig, tendon, ratio: float) -> float:
    """The motor angle above the encoders' reading that a stalled finger's motor is set back to (rad): the lag
    that makes the distal tendon press the fingertip with `wrap_press_n` at the pad's centre,
    press = F * lever / (k * ratio), with lever the distal joint to the middle of the taxel span (15.6 mm:
    taxels 10.3-20.9 mm from the joint axis, urdf/README.md) and ratio the coupling (1/2 index, 1/3 ring+little).
    """
    return config.wrap_press_n * WRAP_PRESS_LEVER_M / (tendon.stiffness_n_m_per_rad * ratio)


class WrapStop:
    """The wrap's stop rule, in the iCub controller's two stages, on the robot's own sensors only.

    Stage 1, proximal closure: a closing finger stops when its fingertip's force estimate exceeds the contact
    threshold (it touched) or when its three encoders stall (a phalanx is blocked, or it reached its range).
    Stage 2, distal closure (`start_distal`): the fingers that stopped on a touch close again and stop only on a
    stall, so that each phalanx wraps as far as the object lets it; taxels no longer stop them. The index's
    stall is then judged on its distal pair (index_2, index_3), the joints its distal motor drives.
    A stall: none of the judged channels moved faster than `stall_speed_deg_s` over the last `stall_ticks`
    ticks; not judged in a stage's first `stall_ticks` ticks, while the fingers start moving.

    Attributes:
        stage: "proximal" or "distal".
        closing: finger -> still closing.
        reason: finger -> "taxels", "stall", or "" while closing.
        touched: finger -> its fingertip touched in stage 1.
    """

    def __init__(self, config: ProtocolConfig, dt_ctrl_s: float):
        self.config = config
        self.dt = dt_ctrl_s
        self.stage = "proximal"
        self.closing = {f: True for f in WRAP_FINGERS}
        self.reason = {f: "" for f in WRAP_FINGERS}
        self.touched = {f: False for f in WRAP_FINGERS}
        self._channels = {f: [ENCODER_CHANNELS.index(f"{f}_{k}") for k in (1, 2, 3)] for f in WRAP_FINGERS}
        self._history: list[np.ndarray] = []

    def start_distal(self) -> None:
        """Enter stage 2: fingers stopped on a touch (or still closing) close on until they stall."""
        self.stage = "distal"
        self._history = []
        self._channels["index"] = [ENCODER_CHANNELS.index(f"index_{k}") for k in (2, 3)]
        for f in WRAP_FINGERS:
            if self.reason[f] != "stall":
                self.closing[f], self.reason[f] = True, ""

    def update(self, enc_deg: np.ndarray, force_n: dict[str, float]) -> set[str]:
        """One control tick: the encoder reading (deg, shape (15,)) and the fingertip force estimates (N).
        Returns the fingers that stalled at this tick."""
        pc, n = self.config, self.config.stall_ticks
        self._history.append(np.asarray(enc_deg, dtype=float))
        if len(self._history) > n + 1:
            del self._history[0]
        stalled = set()
        for f in WRAP_FINGERS:
            if not self.closing[f]:
                continue
            if self.stage == "proximal" and force_n[f] > pc.contact_threshold_n:
                self.closing[f], self.reason[f], self.touched[f] = False, "taxels", True
            elif len(self._history) > n:
                ch = self._channels[f]
                speed = np.abs(self._history[-1][ch] - self._history[0][ch]).max() / (n * self.dt)
                if speed < pc.stall_speed_deg_s:
                    self.closing[f], self.reason[f] = False, "stall"
                    stalled.add(f)
        return stalled
