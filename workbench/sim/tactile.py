"""The iCub fingertip: 12 capacitive taxels whose responses come from the object's geometry and the solver's force.

Taxel centres and outward normals come from `urdf/fingertip_taxels.csv` (copied from shared/reference; source:
icub-tech-iit/electronics-boards-public, FTx2 README). Taxel frame: origin on the distal joint axis, -x along the
finger towards the tip, +y out of the pad. In the distal link's frame (x towards the tip, pad on +y, see
`workbench.sim.hand`) the taxel frame is turned by pi about y: x_link = -x_taxel, y_link = y_taxel, z_link = -z_taxel.

Response model, at each read of a fingertip, for every object in contact with its link (PyBullet's contact points
of the link say which; only those are queried):

1. Sample points. The undeformed cover surface is the fingertip's collision capsule (radius R_c = 6.5 mm around the
   taxel ring of 4.4 mm: the ~2 mm silicone foam and conductive layer; urdf/README.md) from the start of the pad
   (8 mm from the joint axis) to the tip. It is covered once, on first use, by sample points about 1 mm apart
   (`sample_spacing_m`), each with its area A_j and outward normal n_j; points too far from every electrode to
   load one (the back of the finger) are dropped: 647 remain.
2. Intrusion. The points are moved into the object's frame (the object's pose and the fingertip link's pose) and
   the object's signed distance (`workbench.objects.sdf`) gives how far the object intrudes into the cover at each of
   them: delta_j = max(0, -sdf(p_j)), averaged over the point's cell (`cell_intrusion`, so that an edge's line,
   narrower than the spacing, cannot fall between points). The solver lets the bodies overlap by its soft-contact
   penetration (d ~ F / k: 0.4 mm on a hard object at 3 N, centimetres in a foam), so the overlap's shape is the
   contact patch: a flat face loads a band along the pad, an edge a line, a small sphere a spot, a large sphere a
   wide patch, and a soft object, into which the fingertip sinks, a wide one.
3. Pressure. A thin elastic layer (Winkler foundation: the cover on a hard object, the object's surface on a
   soft one) carries pressure p_j = (E* / h) delta_j along the cover's normal n_j. The field is then scaled so
   that its total sum_j p_j A_j equals the normal force the solver applies to that fingertip (the sum of the
   normal forces of the link's contact points with that object): the force stays physical, the spread comes from
   geometry (E* / h cancels). Fallback: if the geometry finds no intrusion while the solver reports force (the
   solver's contact margin, or a body without geometry), the force is put on a patch at the force-weighted
   contact point (a Gaussian of variance R_c d / 5 + spacing^2, d the contact's penetration), so it is never lost.
4. The cover's blur, electrode integration, gain. Taxel i responds to the load on each point through the cover,
   s_i = G sum_j W_ij p_j A_j with W_ij = (1/m) sum_e A_e g(|q_ie - q_j|) max(0, n_i . n_j): the point's load
   projected radially onto the sensor surface (q_j), spread by the cover as a 2-D Gaussian g of spread
   `cover_spread_m`, integrated over the electrode (m sub-points q_ie over its disc of area A_e), and weighted by
   how much the load faces the electrode. W (12 x n) is computed once, on first use; a read gathers only the
   rows of the loaded points.
5. Imperfections (`TactileConfig`, on by default; `TactileConfig.noise_free()` turns them off): a per-fingertip
   gain factor, a per-taxel baseline offset and linear drift, all drawn once per trial from the trial's Generator
   for that fingertip on its first read, white noise drawn at every read, and the skin driver's touch threshold
   subtracted. Then rounding to whole counts and saturation at 0..255 (the raw iCub range).

Force estimate (paper, Section II-A): f = || sum_i s_i n_i || / K_cal (N). K_cal (counts per newton) is computed
from this same model (without imperfections) by `calibration_counts_per_n()`: the mean of ||sum_i s_i n_i|| over
1 N pushes of a hard 30 mm sphere on a 3 x 3 grid over the pad where a pinch touches (x = -10.3, -12.2,
-14.1 mm: the taxel rows 0-2, between them, and 5-7; +-30 deg around the pad normal), so the estimate of a pure
normal push is unbiased on average over the pad (tests/test_tactile.py gives its range over the pad for flat,
edge and spherical probes). The robot's calibration does not know a fingertip's gain factor, so with
imperfections on its estimate is off by that factor, as on the real hand.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from workbench.core import libm
from workbench.core import paths
from workbench.core.bullet import pybullet as p
from workbench.core.errors import ConfigError

N_TAXELS = 12
MAX_COUNTS = 255.0

#: Radius of the taxel (PCB) surface around the fingertip axis (m): taxels 0-2, 5-7 lie 4.4 mm off the axis.
SENSOR_RADIUS_M = 0.0044
#: Radius of the cover's outer surface (m): the fingertip's collision capsule (urdf/generate_hand.py, 6.5 mm).
COVER_RADIUS_M = 0.0065
#: Where the sensorized pad starts along the taxel frame's x (m): the capsule of radius COVER_RADIUS_M starts there.
PAD_START_X_M = -0.008
#: Centre of the fingertip's hemispherical end along the taxel frame's x (m); taxel 11 sits 4.4 mm beyond it.
CAP_CENTER_X_M = -0.0165
#: The pinch region (pad taxels) used for calibration.
PAD_TAXELS = (0, 1, 2, 5, 6, 7)
#: The hard probe of the calibration: a sphere of this radius (m), pushed with 1 N on the cover's 8 kN/m.
CALIBRATION_SPHERE_RADIUS_M = 0.015
CALIBRATION_STIFFNESS_N_PER_M = 1.0 / (1.0 / 8000.0 + 1.0 / 2.0e5)


def _load_taxels() -> tuple[np.ndarray, np.ndarray]:
    with (paths.URDF_DIR / "fingertip_taxels.csv").open() as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    pos = np.array([[float(r["x_mm"]), float(r["y_mm"]), float(r["z_mm"])] for r in rows]) / 1000.0
    nrm = np.array([[float(r["nx"]), float(r["ny"]), float(r["nz"])] for r in rows])
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    assert pos.shape == (N_TAXELS, 3)
    return pos, nrm


#: Taxel centres (m) and unit outward normals in the taxel frame, shape (12, 3) each.
TAXEL_POSITIONS_M, TAXEL_NORMALS = _load_taxels()
#: Taxel frame -> distal link frame (rotation by pi about y).
TAXEL_TO_LINK = np.diag([-1.0, 1.0, -1.0])
TAXEL_POSITIONS_LINK_M = TAXEL_POSITIONS_M @ TAXEL_TO_LINK.T
TAXEL_NORMALS_LINK = TAXEL_NORMALS @ TAXEL_TO_LINK.T


@dataclass(frozen=True)
class TactileConfig:
    """Settings of the fingertip taxel model. Sources and reasons: urdf/README.md ("Taxel model").

    Attributes:
        gain_counts_per_n: taxel gain G (counts per newton of normal force concentrated on the electrode). 150:
            the stabilizer's 6 N squeeze on the most concentrated contact of the catalog (the hard 42.7 mm golf
            ball on the pad) peaks at about 125 counts, within the 255 range, as the real fingertips are used in
            their range for grasping forces; about 25 N on a small sphere saturates the taxel under it.
        electrode_area_m2: area A_e of one taxel's electrode (m^2): the FTx2 electrodes are about 3.5 mm across.
        cover_spread_m: spread (standard deviation, m) of a point load through the cover to the electrodes.
            2.5 mm: the iCub fingertip's taxels have overlapping receptive fields (Jamali et al. 2015), a load
            between two taxels reaching both; with it a 2 N push of a box face, a box edge, a 30 mm or a 75 mm
            sphere reads 0.91-1.12 of the push anywhere on the pad (tests/test_tactile.py). The half-space
            (Boussinesq) spread through the 2.1 mm between the cover's surface and the electrodes alone would be
            1 mm, and gave 0.64-1.6: the 4 mm taxel pitch showed through.
        sample_spacing_m: spacing of the sample points on the cover's surface (m); 1 mm puts about 10 points
            on the 1.9 mm radius patch of a hard 30 mm sphere at 3 N (647 points in all).
        noise_counts: white noise of every reading (counts, standard deviation). 1 count: the least significant
            bit of the 8-bit reading, at which the iCub's raw fingertip readings fluctuate at rest (the
            capacitance-to-digital converter's noise, reduced to 8 bits; Schmitz et al. 2011, Maiolino et al.
            2013 characterise it).
        baseline_offset_counts: standard deviation of a taxel's residual baseline offset after the skin driver's
            baseline compensation (counts), drawn per taxel per trial. 1 count: the driver measures the baseline
            while nothing touches and keeps it while in contact; its residual is of the order of the noise.
        drift_counts_per_s: standard deviation of a taxel's baseline drift rate (counts per second), drawn per
            taxel per trial. 0.2 counts/s: capacitive skin drifts with temperature and foam creep by a few counts
            over tens of seconds (Schmitz et al. 2011, Maiolino et al. 2013 report thermal drift, which the skin
            driver compensates only between touches); over a 6 s trial, about 1 count.
        gain_spread: relative standard deviation of a fingertip's gain, drawn per fingertip per trial (1). 0.05:
            the foam's thickness and stiffness vary between fingertips and with its history (hysteresis, creep);
            the robot's force calibration does not know it, so its force estimate is off by the same factor.
        touch_threshold_counts: the skin driver's touch threshold, subtracted from every compensated reading
            (counts; what is below it reads 0). 2 counts: the iCub skin driver (skinManager) measures each taxel's
            noise while nothing touches and subtracts a threshold at its 95th percentile; for noise and offset of
            1 count each that is 1.96 x 1.4 = 2.8 counts, for noise alone 2. Without it an untouched fingertip's
            offsets read up to 0.25 N (measured over 200 draws), above the protocol's 0.15 N contact threshold.
        contact_force_floor_n: contacts carrying less normal force than this are ignored (N).
    """

    gain_counts_per_n: float = 150.0
    electrode_area_m2: float = 1.0e-5
    cover_spread_m: float = 0.0025
    sample_spacing_m: float = 0.001
    noise_counts: float = 1.0
    baseline_offset_counts: float = 1.0
    drift_counts_per_s: float = 0.2
    gain_spread: float = 0.05
    touch_threshold_counts: float = 2.0
    contact_force_floor_n: float = 1e-4

    def __post_init__(self) -> None:
        positive = ("gain_counts_per_n", "electrode_area_m2", "cover_spread_m", "sample_spacing_m")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ConfigError.out_of_range(name, getattr(self, name), "> 0")
        if not self.sample_spacing_m <= 0.002:
            raise ConfigError.out_of_range("sample_spacing_m", self.sample_spacing_m, "in (0, 0.002] m")
        if not 0 <= self.noise_counts <= 50:
            raise ConfigError.out_of_range("noise_counts", self.noise_counts, "in [0, 50] counts")
        if not 0 <= self.baseline_offset_counts <= 50:
            raise ConfigError.out_of_range("baseline_offset_counts", self.baseline_offset_counts, "in [0, 50] counts")
        if not 0 <= self.drift_counts_per_s <= 10:
            raise ConfigError.out_of_range("drift_counts_per_s", self.drift_counts_per_s, "in [0, 10] counts/s")
        if not 0 <= self.gain_spread <= 0.5:
            raise ConfigError.out_of_range("gain_spread", self.gain_spread, "in [0, 0.5]")
        if not 0 <= self.touch_threshold_counts <= 50:
            raise ConfigError.out_of_range("touch_threshold_counts", self.touch_threshold_counts, "in [0, 50] counts")

    def noise_free(self) -> "TactileConfig":
        """A copy with every imperfection off (noise, baseline offset and drift, gain spread, touch threshold)."""
        return dataclasses.replace(self, noise_counts=0.0, baseline_offset_counts=0.0, drift_counts_per_s=0.0,
                                   gain_spread=0.0, touch_threshold_counts=0.0)

    @property
    def imperfect(self) -> bool:
        """True when any imperfection is on."""
        return (self.noise_counts > 0 or self.baseline_offset_counts > 0 or self.drift_counts_per_s > 0
                or self.gain_spread > 0 or self.touch_threshold_counts > 0)

    def geometry_key(self) -> tuple[float, float, float]:
        """The settings the precomputed sample points and blur matrix depend on."""
        return (self.electrode_area_m2, self.cover_spread_m, self.sample_spacing_m)


def project_to_sensor(points_taxel_m: np.ndarray) -> np.ndarray:
    """Project points (taxel frame, m, shape (n, 3)) radially onto the taxel surface (cylinder + cap)."""
    pts = np.atleast_2d(points_taxel_m)
    centre = np.zeros_like(pts)
    centre[:, 0] = np.maximum(pts[:, 0], CAP_CENTER_X_M)  # nearest point of the axis segment (cap beyond it)
    v = pts - centre
    r = np.linalg.norm(v, axis=1, keepdims=True)
    v = np.where(r > 1e-9, v / np.maximum(r, 1e-12), np.array([0.0, 1.0, 0.0]))
    return centre + SENSOR_RADIUS_M * v


def _cover_points(spacing_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample points on the cover's outer surface (taxel frame): positions (n, 3), normals (n, 3), areas (n,)."""
    r = COVER_RADIUS_M
    pts, nrm, area = [], [], []
    length = PAD_START_X_M - CAP_CENTER_X_M
    n_x = max(1, math.ceil(length / spacing_m))
    n_phi = max(4, math.ceil(2 * math.pi * r / spacing_m))
    dx, dphi = length / n_x, 2 * math.pi / n_phi
    for i in range(n_x):
        x = PAD_START_X_M - (i + 0.5) * dx
        for k in range(n_phi):
            phi = (k + 0.5) * dphi
            n = np.array([0.0, math.cos(phi), math.sin(phi)])
            pts.append(np.array([x, 0.0, 0.0]) + r * n)
            nrm.append(n)
            area.append(dx * r * dphi)
    n_theta = max(1, math.ceil(0.5 * math.pi * r / spacing_m))
    dtheta = 0.5 * math.pi / n_theta
    for i in range(n_theta):
        theta = (i + 0.5) * dtheta  # from the cap's equator (theta = 0) to its pole (pi/2)
        ring = max(1, round(2 * math.pi * r * math.cos(theta) / spacing_m))
        for k in range(ring):
            phi = (k + 0.5) * 2 * math.pi / ring
            n = np.array([-math.sin(theta), math.cos(theta) * math.cos(phi), math.cos(theta) * math.sin(phi)])
            pts.append(np.array([CAP_CENTER_X_M, 0.0, 0.0]) + r * n)
            nrm.append(n)
            area.append(r * dtheta * r * math.cos(theta) * 2 * math.pi / ring)
    return np.array(pts), np.array(nrm), np.array(area)


def _electrode_points(area_m2: float, n_rings: int = 3) -> np.ndarray:
    """Sub-points of an electrode disc of this area, in its own tangent plane (k, 2), each for an equal area.

    A centre point and rings of 6, 12, 18 points; each ring sits at the mid-area radius of its annulus.
    """
    radius = math.sqrt(area_m2 / math.pi)
    total = 1 + 3 * n_rings * (n_rings + 1)
    out = [(0.0, 0.0)]
    for i in range(1, n_rings + 1):
        inner, outer = 1 + 3 * (i - 1) * i, 1 + 3 * i * (i + 1)  # points inside the ring's inner/outer edge
        rho = radius * math.sqrt((inner + outer) / (2 * total))
        count = 6 * i
        for k in range(count):
            a = 2 * math.pi * (k + 0.5 * (i % 2)) / count
            out.append((rho * math.cos(a), rho * math.sin(a)))
    return np.array(out)


@dataclass(frozen=True)
class _SensorGeometry:
    """Precomputed sample points (taxel and link frames), their areas and the blur matrix W (12, n)."""

    points_taxel_m: np.ndarray
    points_link_m: np.ndarray
    normals_taxel: np.ndarray
    areas_m2: np.ndarray
    blur: np.ndarray
    points_link_t: np.ndarray  # (3, n), for a fast affine map
    blur_t: np.ndarray  # (n, 12), rows gathered for the loaded points


@lru_cache(maxsize=8)
def _geometry(key: tuple[float, float, float]) -> _SensorGeometry:
    electrode_area, spread, spacing = key
    pts, nrm, area = _cover_points(spacing)
    proj = project_to_sensor(pts)
    # electrode sub-points on the sensor surface: the disc in the taxel's tangent plane, projected onto it
    disc = _electrode_points(electrode_area)
    w = np.zeros((N_TAXELS, len(pts)))
    for i in range(N_TAXELS):
        n = TAXEL_NORMALS[i]
        t1 = np.cross(n, [1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.cross(n, [0.0, 1.0, 0.0])
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(n, t1)
        sub = project_to_sensor(TAXEL_POSITIONS_M[i] + disc[:, :1] * t1 + disc[:, 1:] * t2)
        r2 = ((sub[:, None, :] - proj[None, :, :]) ** 2).sum(axis=2)  # (k, n)
        g = libm.exp(-r2 / (2 * spread**2)) / (2 * np.pi * spread**2)
        w[i] = electrode_area * g.mean(axis=0) * np.clip(nrm @ n, 0.0, None)
    keep = w.max(axis=0) > 1e-3 * w.max()
    pts, nrm, area, w = pts[keep], nrm[keep], area[keep], w[:, keep]
    link = pts @ TAXEL_TO_LINK.T
    return _SensorGeometry(pts, link, nrm, area, np.ascontiguousarray(w), np.ascontiguousarray(link.T),
                           np.ascontiguousarray(w.T))


def sensor_geometry(config: TactileConfig) -> _SensorGeometry:
    """The precomputed sample points and blur matrix for these settings (cached)."""
    return _geometry(config.geometry_key())


def cell_intrusion(intrusion_m: np.ndarray, spacing_m: float) -> np.ndarray:
    """Mean intrusion (m) over each sample point's cell, from the intrusion at its centre.

    The point stands for a cell about `spacing_m` across; an object surface crossing the cell with unit slope
    (the signed distance changes by at most 1 m per m) intrudes on average (rho + delta)^2 / (4 rho) into it for
    |delta| < rho = spacing / 2, and delta beyond. Without this an edge whose intrusion is narrower than the
    spacing could fall between the points; for intrusions deeper than rho nothing changes.
    """
    rho = 0.5 * spacing_m
    d = np.asarray(intrusion_m, dtype=float)
    ramp = np.square(np.clip(d + rho, 0.0, 2.0 * rho)) / (4.0 * rho)
    return np.where(d >= rho, d, ramp)


def pressure_loads(intrusion_m: np.ndarray, normal_force_n: float, config: TactileConfig) -> np.ndarray | None:
    """Per-sample-point normal loads (N), shape (n,), whose total is `normal_force_n`; None without intrusion.

    Thin elastic layer: pressure proportional to the (cell-averaged) intrusion, load = pressure x the point's
    area, scaled so that the loads add up to the solver's normal force.
    """
    sparse = _sparse_loads(np.asarray(intrusion_m, dtype=float), normal_force_n, config)
    if sparse is None:
        return None
    idx, loads = sparse
    out = np.zeros(len(intrusion_m))
    out[idx] = loads
    return out


def _sparse_loads(intrusion_m: np.ndarray, normal_force_n: float,
                  config: TactileConfig) -> tuple[np.ndarray, np.ndarray] | None:
    """The loaded points only: (indices, loads N); None without intrusion. Same model as `pressure_loads`."""
    idx = np.flatnonzero(intrusion_m > -0.5 * config.sample_spacing_m)
    if idx.size == 0:
        return None
    weight = cell_intrusion(intrusion_m[idx], config.sample_spacing_m) * sensor_geometry(config).areas_m2[idx]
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
    return np.clip(np.rint(s), 0.0, MAX_COUNTS) + 0.0  # + 0.0: no negative zero (it printed as "-0")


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
    return np.linalg.norm(force_vector_counts(counts), axis=-1) / calibration_counts_per_n(config)


@dataclass(frozen=True)
class ObjectGeometry:
    """What a fingertip needs to feel a body: its SDF and its object frame in its inertial (base) frame.

    Attributes:
        sdf: the shape's signed distance, object frame.
        frame_in_base_rotation: (3, 3), object frame -> the body's base (inertial) frame.
        frame_in_base_m: (3,), the object frame's origin in the base frame (m).
    """

    sdf: object
    frame_in_base_rotation: np.ndarray
    frame_in_base_m: np.ndarray

    @classmethod
    def of_body(cls, client: int, body: int, sdf) -> "ObjectGeometry":
        """Read a loaded body's inertial offset (PyBullet reports the base at the centre of mass)."""
        info = p.getDynamicsInfo(body, -1, physicsClientId=client)
        inv_pos, inv_orn = p.invertTransform(info[3], info[4])
        return cls(sdf, _quat_matrix(inv_orn), np.array(inv_pos))


def _quat_matrix(q) -> np.ndarray:
    """Rotation matrix (3, 3) of a quaternion (x, y, z, w)."""
    return np.array(p.getMatrixFromQuaternion(q)).reshape(3, 3)


class Fingertip:
    """One fingertip's sensor in a PyBullet scene.

    Args:
        client: PyBullet client id.
        hand_body: the hand's body id.
        link_index: the fingertip link.
        config: the taxel model's settings.
        geometry: body id -> ObjectGeometry, for the bodies the fingertip can feel (World fills it as it loads
            objects; a body in contact without an entry is felt through the fallback patch).
        clock: returns the simulated time (s), for the baseline drift; None: time 0.
        contact_source: body id -> {hand link index: [contact points of that link with the body]}, or None
            to query PyBullet: the world's one query per physics state, shared by the fingertips
            (`World.hand_object_contacts`); each link's points in PyBullet's order, as its own query gives them.
    """

    def __init__(self, client: int, hand_body: int, link_index: int, *, config: TactileConfig,
                 geometry: dict | None = None, clock=None, contact_source=None):
        self.client = client
        self.contact_source = contact_source
        self.hand_body = hand_body
        self.link = link_index
        self.config = config
        self.geometry = geometry if geometry is not None else {}
        self.clock = clock
        self._rng: np.random.Generator | None = None
        self._imperfections: Imperfections | None = None
        self._geo = sensor_geometry(config)

    def contacts(self, other_body: int | None = None) -> dict[int, list]:
        """PyBullet contact points of the link that carry force, per body (other_body only, if given)."""
        shared = self.contact_source(other_body) if other_body is not None and self.contact_source else None
        if shared is not None:
            cps = shared.get(self.link, ())
        elif other_body is None:
            cps = p.getContactPoints(bodyA=self.hand_body, linkIndexA=self.link, physicsClientId=self.client)
        else:
            cps = p.getContactPoints(bodyA=self.hand_body, bodyB=other_body, linkIndexA=self.link,
                                     physicsClientId=self.client)
        floor = self.config.contact_force_floor_n
        out: dict[int, list] = {}
        for c in cps:
            if c[9] > floor and c[2] != self.hand_body:
                out.setdefault(c[2], []).append(c)
        return out

    def raw(self, other_body: int | None = None) -> np.ndarray:
        """Noise-free, unsaturated responses (counts, (12,)) to the bodies in contact (or only `other_body`)."""
        contacts = self.contacts(other_body)
        if not contacts:
            return np.zeros(N_TAXELS)
        cfg, geo = self.config, self._geo
        state = p.getLinkState(self.hand_body, self.link, computeForwardKinematics=True, physicsClientId=self.client)
        origin, rot_lw = np.array(state[4]), _quat_matrix(state[5])  # link -> world
        out = np.zeros(N_TAXELS)
        for body, cps in contacts.items():
            force = sum(c[9] for c in cps)
            sparse = None
            g = self.geometry.get(body)
            if g is not None:
                com_pos, com_orn = p.getBasePositionAndOrientation(body, physicsClientId=self.client)
                rot_bw = _quat_matrix(com_orn)
                rot_ow = rot_bw @ g.frame_in_base_rotation  # object -> world
                org_ow = np.array(com_pos) + rot_bw @ g.frame_in_base_m
                # sample points: link frame -> world -> object frame, in one affine map
                a = rot_ow.T @ rot_lw
                b = rot_ow.T @ (origin - org_ow)
                sdf = g.sdf.distance((a @ geo.points_link_t + b[:, None]).T)
                sparse = _sparse_loads(-sdf, force, cfg)
            if sparse is None:
                # the solver's margin (or a body without geometry): a patch at the force-weighted contact point
                pts_w = np.array([c[5] for c in cps])
                forces = np.array([c[9] for c in cps])
                point = ((pts_w - origin) @ (rot_lw @ TAXEL_TO_LINK)).T @ forces / force
                loads = fallback_loads(point, max(-c[8] for c in cps), force, cfg)
                out += responses_from_loads(loads, cfg)
            else:
                idx, loads = sparse
                out += cfg.gain_counts_per_n * (loads @ geo.blur_t[idx])
        return out

    def read(self, other_body: int | None = None, rng: np.random.Generator | None = None) -> np.ndarray:
        """The 12 taxel responses (raw counts, 0..255), shape (12,).

        Args:
            other_body: only feel this body (None: every body in contact with the fingertip).
            rng: this fingertip's Generator for the trial. The first read with a given Generator draws the
                trial's imperfections (gain factor, baseline offsets and drift rates) from it; every read then
                draws the white noise. None: no imperfections (noise-free counts).
        """
        raw = self.raw(other_body)
        if rng is None or not self.config.imperfect:
            return finalize_counts(raw, self.config, None)
        now = float(self.clock()) if self.clock is not None else 0.0
        if rng is not self._rng:
            self._rng = rng
            self._imperfections = Imperfections.draw(rng, self.config, now)
        return finalize_counts(raw, self.config, rng, imperfections=self._imperfections, time_s=now)
