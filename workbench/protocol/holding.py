"""Whether the hand still holds the object: the checks that end a trial early with a status.

The object's position and speed are ground truth: they label a trial ("dropped", "unstable"), the robot never acts
on them (docs/method.md lists each place). The other drop test, both fingertips reading no force, uses the
robot's force estimates.
"""

from __future__ import annotations

import numpy as np

from workbench.protocol.config import ProtocolConfig
from workbench.sim.env import PINCH_FINGERS, HandEnv

#: A fingertip reading less than this (N) has lost contact (`HoldCheck.check_held`).
LOST_FORCE_N = 0.02


class TrialFailed(Exception):
    """Ends a trial early with a status ("dropped", "unstable", "no_contact", "physics_error").

    Attributes:
        status: the trial's status.
    """

    def __init__(self, status: str, message: str):
        super().__init__(message)
        self.status = status


class HoldCheck:
    """The drop and stillness checks of one trial, with what they remember between control ticks.

    Args:
        env: the trial's environment.
        config: the protocol's settings (`drop_distance_m`, `unstable_speed_m_s`).
        dt_ctrl_s: the control period (s).

    Attributes:
        grasp_centre: the object's position (m, shape (3,)) when both fingertips first touched it; None before.
    """

    def __init__(self, env: HandEnv, config: ProtocolConfig, dt_ctrl_s: float):
        self.env = env
        self.config = config
        self.dt_ctrl = dt_ctrl_s
        self.grasp_centre: np.ndarray | None = None
        self._lost_ticks = 0
        self._lost_since: dict[str, tuple[float, str]] = {}  # finger -> (time, phase) its contact was lost

    def check_held(self, force_n: dict[str, float], phase: str) -> None:
        """The object left the hand ("dropped"): it moved more than `drop_distance_m` from where both fingertips
        first touched it, or both fingertips read no force for 0.2 s. The message names the phase, the fingertip
        that lost contact first and how far (and which way) the object moved.

        Args:
            force_n: the fingertip force estimates of this tick (finger -> N).
            phase: the running phase.

        Raises:
            TrialFailed: status "dropped".
        """
        pos = self.env.object_position_m()
        for f in PINCH_FINGERS:  # the start of each fingertip's current loss of contact
            if force_n[f] < LOST_FORCE_N:
                self._lost_since.setdefault(f, (self.env.time_s, phase))
            else:
                self._lost_since.pop(f, None)
        if self.grasp_centre is not None and np.linalg.norm(pos - self.grasp_centre) > self.config.drop_distance_m:
            raise TrialFailed("dropped", self.drop_message(pos, "the object left the hand", phase))
        lost = [f for f in PINCH_FINGERS if force_n[f] < LOST_FORCE_N]
        if len(lost) == 2:
            self._lost_ticks += 1
            if self._lost_ticks * self.dt_ctrl >= 0.2:
                raise TrialFailed("dropped", self.drop_message(pos, "both fingertips lost the object", phase))
        else:
            self._lost_ticks = 0

    def drop_message(self, pos: np.ndarray, what: str, phase: str) -> str:
        """'<what> during <phase> at <t> s: <finger> fingertip lost contact first (<phase>, <t> s); object moved
        <n> mm (<down> mm down) from where it was grasped'."""
        t = self.env.time_s
        if self._lost_since:
            first = min(self._lost_since, key=lambda f: self._lost_since[f][0])
            t_lost, phase_lost = self._lost_since[first]
            who = f"{first} fingertip lost contact first ({phase_lost}, {t_lost:.2f} s)"
        else:
            who = "both fingertips still touching (the object slid between them)"
        move = pos - self.grasp_centre if self.grasp_centre is not None else np.zeros(3)
        return (f"{what} during {phase} at {t:.2f} s: {who}; object moved {np.linalg.norm(move) * 1000:.0f} mm "
                f"({-move[2] * 1000:.0f} mm down) from where it was grasped")

    def object_speed_m_s(self) -> float:
        """The object's mean speed over the last 0.1 s (m/s; 0 before enough ticks)."""
        recent = self.env.recent_object_positions_m()
        n = max(1, int(round(0.1 / self.dt_ctrl)))
        if len(recent) <= n:
            return 0.0
        return float(np.linalg.norm(recent[-1] - recent[-1 - n]) / (n * self.dt_ctrl))

    def check_still(self, what: str, phase: str) -> None:
        """The object must not drift when a feature is read: its mean speed over the last 0.1 s (contact
        vibration of a light soft object averages out; slip does not).

        Args:
            what: the feature being read, for the message.
            phase: the running phase.

        Raises:
            TrialFailed: status "unstable".
        """
        speed = self.object_speed_m_s()
        if speed > self.config.unstable_speed_m_s:
            raise TrialFailed("unstable", f"object moving at {speed:.3f} m/s when {what} was recorded "
                                          f"(end of {phase}, {self.env.time_s:.2f} s)")
