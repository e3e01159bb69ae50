"""The task of the gymnasium adapter (`workbench.sim.gym`): when the operator lets go of the presented object,
what counts as a pinch (the reward) and what as a drop (the end of the episode).

Kept apart from the adapter, which needs gymnasium (an optional extra), so that a trial's settings can build one
without it (`workbench.protocol.config.TrialConfig.pinch_task`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from workbench.core.errors import ConfigError


@dataclass(frozen=True)
class PinchTaskConfig:
    """The pinch task's thresholds. The defaults are a default trial's (the protocol's own thresholds).

    Attributes:
        contact_threshold_n: a fingertip presses on the object when its force estimate exceeds this (N).
        release_after_s: the operator lets go this long after both the thumb's and the middle's force estimates
            first exceed the contact threshold (s).
        drop_distance_m: the object fell when it is this far below where it was presented (m).
    """

    contact_threshold_n: float = 0.15
    release_after_s: float = 0.4
    drop_distance_m: float = 0.04

    def __post_init__(self) -> None:
        for name in ("contact_threshold_n", "drop_distance_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError.out_of_range(name, v, "a finite value > 0")
        if not (isinstance(self.release_after_s, (int, float)) and math.isfinite(self.release_after_s)
                and self.release_after_s >= 0):
            raise ConfigError.out_of_range("release_after_s", self.release_after_s, "a finite value >= 0 (s)")
