"""The collaborative operator of the paper's protocol: presents an object between thumb and middle finger.

Each presentation is drawn from a seeded `numpy.random.Generator` (documented distribution):

- position: the pinch centre plus an offset along the pinch axis ~ U(-m, m) with
  m = min(6 mm, (aperture - grasp width)/2 - 2 mm - the centre's own shift along the axis), and offsets along
  the two other axes ~ U(-6 mm, 6 mm). The pinch centre is where the thumb and middle pads meet an object of
  that width: their midpoint with both proximal joints closed until the pads are the grasp width apart (the
  open hand's pad midpoint when not given). The fingertips move on arcs, not along the open hand's pinch line:
  closing to 27 mm moves the thumb pad 15 mm across that line and the midpoint 9 mm across and 3 mm down, so a
  small cube handed at the open hand's midpoint was missed by the thumb (docs/holding.md);
- orientation: the object's local x on the pinch axis and local z up, then rotated by roll about the pinch axis
  ~ U(-20, 20) deg, pitch ~ U(-10, 10) deg and yaw about world up ~ U(-15, 15) deg.

The operator holds the object still (kinematically) until both fingertips press on it, then lets go.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from workbench.core.errors import ConfigError


@dataclass(frozen=True)
class OperatorConfig:
    """The presentation distribution.

    Attributes:
        lateral_range_m: half-width of the uniform offsets across the pinch axis (m).
        axial_range_m: largest half-width of the uniform offset along the pinch axis (m).
        clearance_m: gap kept between the object and each open fingertip (m).
        roll_range_deg: half-width of the roll about the pinch axis (deg).
        pitch_range_deg: half-width of the pitch (deg).
        yaw_range_deg: half-width of the yaw about world up (deg).
    """

    lateral_range_m: float = 0.006
    axial_range_m: float = 0.006
    clearance_m: float = 0.002
    roll_range_deg: float = 20.0
    pitch_range_deg: float = 10.0
    yaw_range_deg: float = 15.0

    def __post_init__(self) -> None:
        for name in ("lateral_range_m", "axial_range_m", "clearance_m"):
            if not 0 <= getattr(self, name) <= 0.03:
                raise ConfigError.out_of_range(name, getattr(self, name), "in [0, 0.03] m")
        for name in ("roll_range_deg", "pitch_range_deg", "yaw_range_deg"):
            if not 0 <= getattr(self, name) <= 180:
                raise ConfigError.out_of_range(name, getattr(self, name), "in [0, 180] deg")


@dataclass(frozen=True)
class Placement:
    """One presentation: offsets in the pinch frame (m) and rotations (rad), plus the resulting world pose."""

    dx_m: float
    dy_m: float
    dz_m: float
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    position_m: tuple[float, float, float]
    orientation_xyzw: tuple[float, float, float, float]

    def as_dict(self) -> dict[str, float]:
        return {"place_dx_m": self.dx_m, "place_dy_m": self.dy_m, "place_dz_m": self.dz_m,
                "place_roll_rad": self.roll_rad, "place_pitch_rad": self.pitch_rad, "place_yaw_rad": self.yaw_rad}


def pinch_frame(thumb_pad_m: np.ndarray, middle_pad_m: np.ndarray) -> np.ndarray:
    """Rotation (3x3, columns = axes in world) with x from thumb pad to middle pad and z as close to up as can be."""
    x = np.asarray(middle_pad_m, float) - np.asarray(thumb_pad_m, float)
    x /= np.linalg.norm(x)
    up = np.array([0.0, 0.0, 1.0])
    z = up - (up @ x) * x
    z /= np.linalg.norm(z)
    return np.column_stack([x, np.cross(z, x), z])


def draw_placement(rng: np.random.Generator, *, thumb_pad_m: np.ndarray, middle_pad_m: np.ndarray,
                   grasp_width_m: float, config: OperatorConfig = OperatorConfig(),
                   pinch_centre_m: np.ndarray | None = None) -> Placement:
    """Draw one presentation of an object of the given pinch width between the open fingertips.

    Args:
        thumb_pad_m, middle_pad_m: the pad points of the open hand (world, m): the pinch axis and aperture.
        grasp_width_m: the object's width across the pinch (m).
        config: the presentation distribution.
        pinch_centre_m: where the pads meet an object of this width (world, m); None: the open pads' midpoint.
    """
    aperture = float(np.linalg.norm(np.asarray(middle_pad_m) - np.asarray(thumb_pad_m)))
    frame = pinch_frame(thumb_pad_m, middle_pad_m)
    open_centre = (np.asarray(thumb_pad_m, float) + np.asarray(middle_pad_m, float)) / 2.0
    centre = open_centre if pinch_centre_m is None else np.asarray(pinch_centre_m, float)
    if centre.shape != (3,) or not np.all(np.isfinite(centre)):
        raise ConfigError(f"pinch_centre_m={pinch_centre_m!r}: expected a finite 3-vector (m)")
    margin = (aperture - grasp_width_m) / 2.0 - config.clearance_m - abs(float((centre - open_centre) @ frame[:, 0]))
    if margin < 0:
        raise ConfigError(f"object of grasp width {grasp_width_m * 1000:.1f} mm does not fit the open hand's "
                          f"{aperture * 1000:.1f} mm aperture (with {config.clearance_m * 1000:.1f} mm clearance)")
    axial = min(config.axial_range_m, margin)
    lat = config.lateral_range_m
    dx = rng.uniform(-axial, axial)
    dy = rng.uniform(-lat, lat)
    dz = rng.uniform(-lat, lat)
    roll = np.radians(rng.uniform(-config.roll_range_deg, config.roll_range_deg))
    pitch = np.radians(rng.uniform(-config.pitch_range_deg, config.pitch_range_deg))
    yaw = np.radians(rng.uniform(-config.yaw_range_deg, config.yaw_range_deg))
    position = centre + frame @ np.array([dx, dy, dz])
    return Placement(float(dx), float(dy), float(dz), float(roll), float(pitch), float(yaw),
                     tuple(float(v) for v in position),
                     presentation_orientation(frame, yaw_rad=yaw, roll_rad=roll, pitch_rad=pitch))


def presentation_orientation(frame: np.ndarray, *, yaw_rad: float = 0.0, roll_rad: float = 0.0,
                             pitch_rad: float = 0.0) -> tuple[float, float, float, float]:
    """An object's orientation (xyzw) in a pinch frame: its local x on the frame's pinch axis and local z up,
    rolled about the pinch axis and pitched, then turned by the yaw about world up. The one composition of
    `draw_placement`, `level_orientation` (the drawn yaw alone) and `square_orientation` (no turn at all)."""
    world = Rotation.from_matrix(frame)
    if yaw_rad:  # a zero turn is left out, not composed: composing the identity changes the quaternion's last bits
        world = Rotation.from_euler("z", yaw_rad) * world
    if roll_rad or pitch_rad:
        world = world * Rotation.from_euler("xyz", [roll_rad, pitch_rad, 0.0])
    return tuple(float(v) for v in world.as_quat())


def level_orientation(placement: Placement, thumb_pad_m: np.ndarray, middle_pad_m: np.ndarray) -> tuple:
    """The placement's orientation without its roll and pitch (xyzw): the drawn yaw about the vertical applied
    to the pinch frame of the open pads."""
    return presentation_orientation(pinch_frame(thumb_pad_m, middle_pad_m), yaw_rad=placement.yaw_rad)


def square_orientation(thumb_pad_m: np.ndarray, middle_pad_m: np.ndarray) -> tuple:
    """The pinch frame of the pads closed on the object (xyzw): the object's pinch axis on the line between the
    pads as they meet it, local z up; no roll, pitch or yaw (a box's faces square to the fingertips)."""
    return presentation_orientation(pinch_frame(thumb_pad_m, middle_pad_m))
