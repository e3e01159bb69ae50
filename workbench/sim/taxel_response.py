"""The taxel response pipeline as pure functions (steps 2-5 of `workbench.sim.tactile`'s model): the object's
intrusion into the cover, the pressure loads that carry the solver's force, the taxels' responses through the
cover's blur, the per-trial imperfections and the final counts, and the paper's force estimate with its
calibration (K_cal) and the hard probes that check it.

`workbench.sim.tactile` re-exports every public name here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from workbench.core import libm
from workbench.core.errors import ConfigError
from workbench.sim.taxels import (CALIBRATION_SPHERE_RADIUS_M, CALIBRATION_STIFFNESS_N_PER_M, COVER_RADIUS_M,
                                  MAX_COUNTS, N_TAXELS, TAXEL_NORMALS, TactileConfig, sensor_geometry)

def cell_intrusion(intrusion_m: np.ndarray, spacing_m: float) -> np.ndarray:
    """Mean intrusion (m) over each sample point's cell, from the intrusion at its centre.

    The point stands for a cell about `spacing_m` across; an object surface crossing the cell with unit slope
    (the signed distance changes by at most 1 m per m) intrudes on average (rho + delta)^2 / (4 rho) into it for
    |delta| < rho = spacing / 2, and delta beyond. Without this an edge whose intrusion is narrower than the
    spacing could fall between the points; for intrusions deeper than rho nothing changes.
    """
    rho = 0.5 * spacing_m
    d = np.asarray(intrusion_m, dtype=float)
    # np.minimum/np.maximum in place of np.clip (the same floats, without clip's Python-level dispatch: this runs
    # at every fingertip read)
    ramp = np.square(np.minimum(np.maximum(d + rho, 0.0), 2.0 * rho)) / (4.0 * rho)
    return np.where(d >= rho, d, ramp)


def pressure_loads(intrusion_m: np.ndarray, normal_force_n: float, config: TactileConfig) -> np.ndarray | None:
    """Per-sample-point normal loads (N), shape (n,), whose total is `normal_force_n`; None without intrusion.

    Thin elastic layer: pressure proportional to the (cell-averaged) intrusion, load = pressure x the point's
    area, scaled so that the loads add up to the solver's normal force.
    """
    sparse = sparse_loads(np.asarray(intrusion_m, dtype=float), normal_force_n, config)
    if sparse is None:
        return None
    idx, loads = sparse
    out = np.zeros(len(intrusion_m))
    out[idx] = loads
    return out


def sparse_loads(intrusion_m: np.ndarray, normal_force_n: float,
                  config: TactileConfig) -> tuple[np.ndarray, np.ndarray] | None:
    """The loaded points only: (indices, loads N); None without intrusion. Same model as `pressure_loads`."""
    return _sparse_loads(intrusion_m, normal_force_n, config.sample_spacing_m, sensor_geometry(config).areas_m2)


def _sparse_loads(intrusion_m: np.ndarray, normal_force_n: float, spacing_m: float,
                  areas_m2: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """`sparse_loads` with the settings it needs already looked up (a fingertip read holds them)."""
    idx = np.flatnonzero(intrusion_m > -0.5 * spacing_m)
    if idx.size == 0:
        return None
    return _loads_at(idx, intrusion_m[idx], normal_force_n, spacing_m, areas_m2)


def _loads_at(idx: np.ndarray, intrusion_m: np.ndarray, normal_force_n: float, spacing_m: float,
              areas_m2: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """`_sparse_loads` from the loaded points already found: their indices (ascending) and their intrusions (m).

    A fingertip read that culls the cover's unloaded points (`workbench.sim.tactile.Fingertip`) hands over the
    same indices and intrusions, in the same order, as the full search would: the loads come out bit for bit."""
    weight = cell_intrusion(intrusion_m, spacing_m) * areas_m2[idx]
    total = weight.sum()
    if not total > 0:
        return None
    return idx, weight * (normal_force_n / total)


def fallback_loads(contact_point_taxel_m: np.ndarray, penetration_m: float, normal_force_n: float,
                   config: TactileConfig) -> np.ndarray:
    """Loads (N) of a patch at a contact point when the geometry finds no intrusion (the solver's margin).

    A Gaussian over the cover's sample points centred on the contact point, of variance R_c d / 5 (a Hertz patch
    of the cover's radius pressed d) plus the sample spacing squared, carrying the whole force.
    """
    geo = sensor_geometry(config)
    var = COVER_RADIUS_M * max(penetration_m, 0.0) / 5.0 + config.sample_spacing_m**2
    r2 = ((geo.points_taxel_m - np.asarray(contact_point_taxel_m)) ** 2).sum(axis=1)
    weight = libm.exp(-r2 / (2 * var)) * geo.areas_m2
    return weight * (normal_force_n / weight.sum())


def responses_from_loads(loads_n: np.ndarray, config: TactileConfig) -> np.ndarray:
    """Noise-free, unsaturated taxel responses (counts, (12,)) to normal loads (N) on the cover's sample points."""
    return config.gain_counts_per_n * (sensor_geometry(config).blur @ loads_n)


def object_points(sdf, rotation: np.ndarray, translation_m: np.ndarray, config: TactileConfig) -> np.ndarray:
    """The object's signed distance (m) at the cover's sample points, the object's pose given in the taxel frame.

    Args:
        sdf: the object's `workbench.objects.sdf.SDF`.
        rotation: (3, 3), object frame -> taxel frame.
        translation_m: (3,), the object frame's origin in the taxel frame (m).
        config: the model's settings.
    """
    geo = sensor_geometry(config)
    return sdf.distance((geo.points_taxel_m - translation_m) @ rotation)


def taxel_responses(sdf, rotation: np.ndarray, translation_m: np.ndarray, normal_force_n: float,
                    config: TactileConfig) -> np.ndarray:
    """Noise-free, unsaturated responses (counts, (12,)) to an object at a pose carrying a normal force.

    Args:
        sdf: the object's `workbench.objects.sdf.SDF`.
        rotation: (3, 3), object frame -> taxel frame.
        translation_m: (3,), the object frame's origin in the taxel frame (m).
        normal_force_n: the solver's normal force on the fingertip (N).
        config: the model's settings.

    Returns:
        Responses (12,); zeros if the object does not intrude into the cover.
    """
    loads = pressure_loads(-object_points(sdf, rotation, translation_m, config), normal_force_n, config)
    if loads is None:
        return np.zeros(N_TAXELS)
    return responses_from_loads(loads, config)


@dataclass(frozen=True)
class Imperfections:
    """One fingertip's imperfections for one trial: gain factor (1), offsets (12,) counts, drift (12,) counts/s."""

    gain: float
    offset_counts: np.ndarray
    drift_counts_per_s: np.ndarray
    start_s: float

    @classmethod
    def draw(cls, rng: np.random.Generator, config: TactileConfig, start_s: float) -> "Imperfections":
        """Draw the per-trial values (always the same number of draws, whatever the settings)."""
        z = rng.standard_normal(1 + 2 * N_TAXELS)
        return cls(gain=float(max(0.0, 1.0 + config.gain_spread * z[0])),
                   offset_counts=config.baseline_offset_counts * z[1:1 + N_TAXELS],
                   drift_counts_per_s=config.drift_counts_per_s * z[1 + N_TAXELS:],
                   start_s=float(start_s))


def finalize_counts(raw: np.ndarray, config: TactileConfig, rng: np.random.Generator | None, *,
                    imperfections: Imperfections | None = None, time_s: float = 0.0) -> np.ndarray:
    """Apply gain factor, baseline offset and drift, white noise, the driver's touch threshold; round to whole
    counts; saturate to 0..255. Without `imperfections` (a noise-free read) only rounding and saturation."""
    s = np.asarray(raw, dtype=float)
    if imperfections is not None:
        baseline = imperfections.offset_counts + imperfections.drift_counts_per_s * (time_s - imperfections.start_s)
        s = imperfections.gain * s + (baseline - config.touch_threshold_counts)
        if config.noise_counts > 0 and rng is not None:
            s += config.noise_counts * rng.standard_normal(N_TAXELS)
    # np.maximum/np.minimum: np.clip's floats without its Python-level dispatch (twice per control tick);
    # + 0.0: no negative zero (it printed as "-0")
    return np.minimum(np.maximum(np.rint(s), 0.0), MAX_COUNTS) + 0.0


def force_vector_counts(counts: np.ndarray) -> np.ndarray:
    """sum_i s_i n_i (counts), in the taxel frame; `counts` shape (..., 12) -> (..., 3)."""
    return np.asarray(counts, dtype=float) @ TAXEL_NORMALS


def pad_probe_pose(position_x_m: float, angle_rad: float, radius_m: float,
                   depth_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose (taxel frame) of a sphere of `radius_m` pressed `depth_m` into the cover on the pad.

    Returns (rotation (3, 3), translation (3,) m, inward normal (3,)): the sphere touches the cover at x =
    `position_x_m`, `angle_rad` from the pad normal (+y) towards +z.
    """
    n = np.array([0.0, math.cos(angle_rad), math.sin(angle_rad)])
    centre = np.array([position_x_m, 0.0, 0.0]) + (COVER_RADIUS_M + radius_m - depth_m) * n
    return np.eye(3), centre, -n


#: The hard probes of the sensor-level checks (`probe_counts`): a box face along the pad, a 90 deg box edge across
#: the finger, spheres of 30 and 75 mm.
PROBES = ("face", "edge", "sphere30", "sphere75")
PROBE_BOX_HALF_M = 0.02


def probe_counts(kind: str, force_n: float, config: TactileConfig, x_m: float = -0.0103,
                 angle_rad: float = 0.0) -> np.ndarray:
    """Counts (12,) of a hard probe pressed into the cover by force / k on the pad, carrying `force_n`.

    k is the calibration's series stiffness (the 8 kN/m cover and a 200 kN/m object). `config`'s imperfections
    are not applied (pass `config.noise_free()` for noise-free counts; only rounding and saturation either way).

    Args:
        kind: "face" (a box face along the pad), "edge" (a 90 deg box edge along z, across the finger),
            "sphereD" (a sphere of diameter D mm, e.g. "sphere30").
        force_n: the normal force the probe carries (N).
        config: the taxel model's settings.
        x_m: the pad point along the finger (taxel frame, m).
        angle_rad: the pad point's angle about the finger from +y (rad).
    """
    from scipy.spatial.transform import Rotation

    from workbench.objects.sdf import BoxSDF, SphereSDF

    d = force_n / CALIBRATION_STIFFNESS_N_PER_M
    n = np.array([0.0, math.cos(angle_rad), math.sin(angle_rad)])
    axis_point = np.array([x_m, 0.0, 0.0])
    half = PROBE_BOX_HALF_M
    if kind.startswith("sphere"):
        r = float(kind[6:]) / 2000.0
        rot, centre, _ = pad_probe_pose(x_m, angle_rad, r, d)
        sdf = SphereSDF(r)
    elif kind == "face":
        sdf = BoxSDF((half,) * 3)
        rot = Rotation.from_rotvec([angle_rad, 0.0, 0.0]).as_matrix()
        centre = axis_point + (COVER_RADIUS_M + half - d) * n
    elif kind == "edge":  # the box turned 45 deg about z: an edge along z, across the finger, towards the pad
        sdf = BoxSDF((half,) * 3)
        rot = (Rotation.from_rotvec([angle_rad, 0.0, 0.0]) * Rotation.from_rotvec([0.0, 0.0, math.pi / 4])).as_matrix()
        centre = axis_point + (COVER_RADIUS_M + half * math.sqrt(2.0) - d) * n
    else:
        raise ConfigError(f"unknown probe {kind!r}; expected 'face', 'edge' or 'sphereD' (D in mm)")
    return finalize_counts(taxel_responses(sdf, rot, centre, force_n, config), config, None)


def calibration_counts_per_n(config: TactileConfig) -> float:
    """K_cal: mean ||sum_i s_i n_i|| of a 1 N hard 30 mm sphere push over the pad (counts / N), noise-free.

    The imperfections do not enter: the robot's calibration is the nominal sensor's.
    """
    return _calibration_of(config)


@lru_cache(maxsize=8)
def _calibration_of(config: TactileConfig) -> float:
    # the noise-free copy (a dataclasses.replace) took a third of a force estimate's time at every read
    return _calibration(config.noise_free())


@lru_cache(maxsize=8)
def _calibration(ideal: TactileConfig) -> float:
    from workbench.objects.sdf import SphereSDF

    sdf = SphereSDF(CALIBRATION_SPHERE_RADIUS_M)
    depth = 1.0 / CALIBRATION_STIFFNESS_N_PER_M
    values = []
    for x in (-0.0103, -0.0122, -0.0141):
        for angle in np.radians([-30.0, 0.0, 30.0]):
            rot, centre, _ = pad_probe_pose(x, angle, CALIBRATION_SPHERE_RADIUS_M, depth)
            s = taxel_responses(sdf, rot, centre, 1.0, ideal)
            values.append(np.linalg.norm(force_vector_counts(s)))
    return float(np.mean(values))


def force_estimate_n(counts: np.ndarray, config: TactileConfig) -> np.ndarray:
    """The paper's fingertip force f = ||sum_i s_i n_i||, in newtons; counts shape (..., 12) -> (...)."""
    v = force_vector_counts(counts)
    if v.ndim == 1:
        # one fingertip (every observation): np.linalg.norm's arithmetic on floats, (x x + y y) + z z summed
        # left to right, then the square root (the same bits, without its dispatch)
        x, y, z = v.tolist()
        return np.float64(math.sqrt(x * x + y * y + z * z)) / calibration_counts_per_n(config)
    return np.linalg.norm(v, axis=-1) / calibration_counts_per_n(config)
