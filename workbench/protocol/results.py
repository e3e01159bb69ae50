"""What one trial produces: status, the 45 features, phase timings, and the sampled time series."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import pandas as pd

from workbench.core.seeds import MAX_SEED, check_seed  # noqa: F401  (re-exported: TrialResult's seed range)
from workbench.protocol.features import FEATURE_COLUMNS

Condition = Literal["stabilized", "benchmark"]
CONDITIONS: tuple[str, ...] = ("stabilized", "benchmark")

#: ok, or why the trial is not a valid row. A failed trial never carries features into a dataset.
Status = Literal["ok", "no_contact", "dropped", "unstable", "timeout", "physics_error"]
STATUSES: tuple[str, ...] = ("ok", "no_contact", "dropped", "unstable", "timeout", "physics_error")

PHASES: tuple[str, ...] = ("open", "place", "approach", "stabilize", "squeeze", "wrap")

#: Placement columns: the operator's draw (see `workbench.sim.presentation`).
PLACEMENT_COLUMNS: tuple[str, ...] = (
    "place_dx_m", "place_dy_m", "place_dz_m", "place_roll_rad", "place_pitch_rad", "place_yaw_rad",
)


@dataclass
class TrialResult:
    """The outcome of one exploratory trial.

    Attributes:
        object_key: catalog key of the object.
        condition: "stabilized" (full stabilizer) or "benchmark" (stable-grasp model off).
        seed: the trial's seed; every random draw of the trial flows from it.
        status: "ok" or the reason the trial is not valid.
        message: a human-readable detail for a failed status ("" when ok).
        features: the 45 named features (degrees, counts); empty unless status is "ok".
        placement: the operator's draw, `PLACEMENT_COLUMNS` -> value.
        phase_end_s: simulated time (s) at which each phase ended.
        wall_time_s: wall-clock duration of the trial (s).
        sim_time_s: simulated duration (s).
        step_time_s: wall time spent inside `stepSimulation` (s).
        extras: scalar diagnostics (final alpha_o, d, ...), stored with the row.
        series: time series sampled at the control period (one row per control tick), or None.
    """

    object_key: str
    condition: str
    seed: int
    status: str
    message: str = ""
    features: dict[str, float] = field(default_factory=dict)
    placement: dict[str, float] = field(default_factory=dict)
    phase_end_s: dict[str, float] = field(default_factory=dict)
    wall_time_s: float = 0.0
    sim_time_s: float = 0.0
    step_time_s: float = 0.0
    extras: dict[str, float] = field(default_factory=dict)
    series: pd.DataFrame | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def feature_vector(self) -> np.ndarray:
        """The 45 features in `FEATURE_COLUMNS` order, shape (45,); NaN where missing."""
        return np.array([self.features.get(c, math.nan) for c in FEATURE_COLUMNS], dtype=float)

    def to_row(self) -> dict[str, Any]:
        """One flat dataset row (features NaN unless ok)."""
        row: dict[str, Any] = {
            "object": self.object_key,
            "condition": self.condition,
            "seed": int(self.seed),
            "status": self.status,
            "message": self.message,
        }
        row.update({c: float(self.placement.get(c, math.nan)) for c in PLACEMENT_COLUMNS})
        row.update({c: float(self.features.get(c, math.nan)) if self.ok else math.nan for c in FEATURE_COLUMNS})
        row.update({f"t_{p}_end_s": float(self.phase_end_s.get(p, math.nan)) for p in PHASES})
        row["wall_time_s"] = float(self.wall_time_s)
        row["sim_time_s"] = float(self.sim_time_s)
        row["step_time_s"] = float(self.step_time_s)
        row.update({f"x_{k}": float(v) for k, v in sorted(self.extras.items())})
        return row

    def summary(self) -> dict[str, Any]:
        """Status, features and timings as plain JSON-able data (no time series)."""
        return {
            "object": self.object_key,
            "condition": self.condition,
            "seed": int(self.seed),
            "status": self.status,
            "message": self.message,
            "features": {c: float(self.features[c]) for c in FEATURE_COLUMNS if c in self.features},
            "placement": dict(self.placement),
            "phase_end_s": dict(self.phase_end_s),
            "wall_time_s": self.wall_time_s,
            "sim_time_s": self.sim_time_s,
            "step_time_s": self.step_time_s,
            "extras": dict(self.extras),
        }
