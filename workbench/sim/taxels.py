"""The fingertip's 12 taxels and the cover over them: their layout, the taxel model's settings, and the cover's
sample points with the blur matrix that maps loads on them to taxel responses (computed once per setting).

Taxel centres and outward normals come from `urdf/fingertip_taxels.csv`; the frames and the response model are
described in `workbench.sim.tactile`, which re-exports every public name here.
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
#: A point on the fingertip pad (taxel frame, m): between taxels 1 and 6, on the cover's surface.
PAD_POINT_TAXEL_M = np.array([-0.0122, 0.0065, 0.0])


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
