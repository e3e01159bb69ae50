"""The star-shaped YCB-style surfaces: the fruit and the baseball, each r = R(theta, phi) about its centre.

Each shape is a closed star-shaped surface r = R(theta, phi) about the object's centre (theta the polar angle
from +z, phi the azimuth from +x), sampled on a latitude-longitude grid with one vertex at each pole, so the
mesh is watertight by construction; the grid is dense enough (about 1.8 mm between vertices on a 75 mm fruit)
to carry the features a fingertip resolves. Sizes come from objects_reference.csv (the catalog's dims); every
feature size is stated with its source in `SHAPES` and in objects_ycb/README.md ("YCB-style meshes").

Collision: convex hulls of the same surface sampled coarsely (24 x 12, as the ellipsoid hulls), one per z slab
(the pear's neck is concave in profile, so it takes several slabs; the other fruits are one hull: their
concavities are the stem cavity, the calyx, the peach's and plum's suture crease, which the pinch does not reach
or the pad bridges), each vertex moved 1 mm inward along its normal (PyBullet's convex margin) so that the
contact surface is the true size. The taxels feel the full mesh through `workbench.objects.sdf.GridSDF`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import trimesh

#: Visual/tactile grid: vertices per ring and polar segments (~1.8 mm spacing on a 75 mm sphere).
N_AZIMUTH = 128
N_POLAR = 64
#: Collision grid (coarse; the hull is all Bullet needs).
N_AZIMUTH_COLLISION = 24
N_POLAR_COLLISION = 12


def _smoothstep_bump(x: np.ndarray, half_width: float) -> np.ndarray:
    """1 at x = 0 falling smoothly (cosine) to 0 at |x| = half_width."""
    t = np.clip(np.abs(x) / half_width, 0.0, 1.0)
    return 0.5 * (1.0 + np.cos(math.pi * t))


def apple(theta: np.ndarray, phi: np.ndarray, p: dict) -> np.ndarray:
    """Oblate spheroid with a stem cavity at the top and a calyx basin at the bottom."""
    a, c = p["width_mm"] / 2.0, p["height_mm"] / 2.0
    r = 1.0 / np.sqrt((np.sin(theta) / a) ** 2 + (np.cos(theta) / c) ** 2)
    # cavities: depth d over an arc of half-width w (mm, measured along the surface from the pole)
    top = p["stem_cavity_depth_mm"] * _smoothstep_bump(theta * c, p["stem_cavity_radius_mm"])
    bottom = p["calyx_depth_mm"] * _smoothstep_bump((math.pi - theta) * c, p["calyx_radius_mm"])
    return r - top - bottom


def oblate_fruit(theta: np.ndarray, phi: np.ndarray, p: dict) -> np.ndarray:
    """Oblate spheroid (orange), optionally with a shallow stem-end dimple."""
    a, c = p["width_mm"] / 2.0, p["height_mm"] / 2.0
    r = 1.0 / np.sqrt((np.sin(theta) / a) ** 2 + (np.cos(theta) / c) ** 2)
    return r - p.get("stem_dimple_depth_mm", 0.0) * _smoothstep_bump(theta * c, p.get("stem_dimple_radius_mm", 1.0))


def lemon(theta: np.ndarray, phi: np.ndarray, p: dict) -> np.ndarray:
    """Prolate spheroid with a pointed nipple at each end (apex and stem end)."""
    a = p["width_mm"] / 2.0
    c = p["length_mm"] / 2.0 - p["nipple_length_mm"]
    r = 1.0 / np.sqrt((np.sin(theta) / a) ** 2 + (np.cos(theta) / c) ** 2)
    # a nipple adds up to its length along the axis, over a base of radius nipple_radius_mm
    base = np.arcsin(np.clip(p["nipple_radius_mm"] / c, 0.0, 1.0))
    for t in (theta, math.pi - theta):
        r = r + p["nipple_length_mm"] * _smoothstep_bump(t, base) ** 2
    return r


def strawberry(theta: np.ndarray, phi: np.ndarray, p: dict) -> np.ndarray:
    """A cone with a rounded shoulder at the calyx (top, +z) and a rounded tip (bottom): its (rho, z) outline."""
    return _ray_profile(theta, p["profile"])


def _ray_profile(theta: np.ndarray, profile: np.ndarray) -> np.ndarray:
    """R(theta) of a star-shaped body of revolution given its (rho, z) outline, ordered from top to bottom."""
    ang = np.arctan2(profile[:, 0], profile[:, 1])  # polar angle of each outline point, increasing top->bottom
    rad = np.hypot(profile[:, 0], profile[:, 1])
    return np.interp(theta, ang, rad)


def pear(theta: np.ndarray, phi: np.ndarray, p: dict) -> np.ndarray:
    """A pyriform body of revolution: its (rho, z) outline."""
    return _ray_profile(theta, p["profile"])


def stone_fruit(theta: np.ndarray, phi: np.ndarray, p: dict) -> np.ndarray:
    """Near-sphere with a suture crease round the x-z meridian (the suture runs from the stem round the fruit;
    the pinch meets it on both sides) and a stem cavity."""
    a, c = p["width_mm"] / 2.0, p["height_mm"] / 2.0
    r = 1.0 / np.sqrt((np.sin(theta) / a) ** 2 + (np.cos(theta) / c) ** 2)
    # arc length from the crease (the x-z meridian), scaled by the local radius
    dphi = np.angle(np.exp(2j * phi)) / 2.0  # to the nearer of the +x and -x half-meridians
    arc = np.abs(dphi) * a * np.sin(theta)
    r = r - p["crease_depth_mm"] * _smoothstep_bump(arc, p["crease_half_width_mm"]) * np.sin(theta) ** 2
    return r - p["stem_cavity_depth_mm"] * _smoothstep_bump(theta * c, p["stem_cavity_radius_mm"])


def baseball(theta: np.ndarray, phi: np.ndarray, p: dict) -> np.ndarray:
    """Sphere with a raised seam along the classic two-lobed baseball curve."""
    rr = p["diameter_mm"] / 2.0
    u = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], axis=-1)
    s = np.linspace(0.0, 2.0 * math.pi, 720, endpoint=False)
    # Thompson's seam curve (a curve on the unit sphere), b = 0.4 for the baseball's lobes
    b = p["seam_curve_b"]
    x = (1 - b) * np.cos(s) + b * np.cos(3 * s)
    y = (1 - b) * np.sin(s) - b * np.sin(3 * s)
    z = 2 * math.sqrt(b * (1 - b)) * np.sin(2 * s)
    curve = np.stack([x, y, z], axis=1)
    curve /= np.linalg.norm(curve, axis=1, keepdims=True)
    flat = u.reshape(-1, 3)
    ang = np.empty(len(flat))
    for a0 in range(0, len(flat), 4096):
        dots = np.clip(flat[a0:a0 + 4096] @ curve.T, -1.0, 1.0)
        ang[a0:a0 + 4096] = np.arccos(dots.max(axis=1))
    dist_mm = (ang * rr).reshape(theta.shape)
    return rr + p["seam_height_mm"] * _smoothstep_bump(dist_mm, p["seam_half_width_mm"])


@dataclass(frozen=True)
class ShapeSpec:
    """One YCB-style shape: its surface function, parameters (mm) and the source of each feature size."""

    function: Callable[[np.ndarray, np.ndarray, dict], np.ndarray]
    params: dict
    slabs: int
    features: str


def _profile(points_mm: list[tuple[float, float]], *, width_mm: float, length_mm: float, n: int = 400) -> np.ndarray:
    """A smooth (rho, z) outline through control points (top to bottom), by cubic interpolation in arc length,
    scaled so that its width and length are exactly the catalog's (the spline overshoots its points a little)."""
    from scipy.interpolate import CubicSpline

    pts = np.array(points_mm, dtype=float)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    out = CubicSpline(s, pts, bc_type="natural")(np.linspace(0.0, s[-1], n))
    out[:, 0] = np.abs(out[:, 0]) * (width_mm / 2.0) / np.abs(out[:, 0]).max()
    zmid = (out[:, 1].max() + out[:, 1].min()) / 2.0
    out[:, 1] = (out[:, 1] - zmid) * length_mm / np.ptp(out[:, 1])
    return out


def sample(shape: ShapeSpec, n_azimuth: int, n_polar: int) -> trimesh.Trimesh:
    """The closed latitude-longitude mesh of a shape (mm), poles at +-z."""
    thetas = math.pi * np.arange(1, n_polar) / n_polar
    phis = 2.0 * math.pi * np.arange(n_azimuth) / n_azimuth
    th, ph = np.meshgrid(thetas, phis, indexing="ij")
    r = shape.function(th, ph, shape.params)
    ring = np.stack([r * np.sin(th) * np.cos(ph), r * np.sin(th) * np.sin(ph), r * np.cos(th)], axis=-1).reshape(-1, 3)
    top = shape.function(np.array([0.0]), np.array([0.0]), shape.params)[0]
    bottom = shape.function(np.array([math.pi]), np.array([0.0]), shape.params)[0]
    verts = np.vstack([[0.0, 0.0, top], ring, [0.0, 0.0, -bottom]])
    return trimesh.Trimesh(verts, latlong_faces(n_azimuth, n_polar), process=False)


def latlong_faces(n_azimuth: int, n_polar: int) -> np.ndarray:
    """Outward-wound triangles of a latitude-longitude grid whose vertices are the north pole, the n_polar - 1
    rings of n_azimuth vertices each (north to south, azimuth fastest), then the south pole."""
    idx = lambda i, j: 1 + (i - 1) * n_azimuth + (j % n_azimuth)  # noqa: E731  ring i in 1..n_polar-1
    last = 1 + (n_polar - 1) * n_azimuth
    faces = []
    for j in range(n_azimuth):
        faces.append((0, idx(1, j), idx(1, j + 1)))
        for i in range(1, n_polar - 1):
            faces.append((idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)))
            faces.append((idx(i, j), idx(i + 1, j + 1), idx(i, j + 1)))
        faces.append((last, idx(n_polar - 1, j + 1), idx(n_polar - 1, j)))
    return np.array(faces)


PEAR_PROFILE = _profile([(0.0, 50.0), (4.0, 49.6), (14.0, 45.0), (20.5, 34.0), (21.5, 22.0), (25.0, 10.0),
                         (31.0, -4.0), (33.1, -17.0), (31.0, -31.0), (23.0, -44.0), (10.0, -49.6), (0.0, -50.0)],
                        width_mm=66.2, length_mm=100.0)
STRAWBERRY_PROFILE = _profile([(0.0, 25.5), (8.0, 26.3), (17.0, 23.5), (21.9, 15.0), (21.0, 4.0), (16.5, -10.0),
                               (10.0, -22.0), (4.0, -28.5), (0.0, -29.5)],
                              width_mm=43.8, length_mm=55.0)

#: The meshed objects (catalog key -> shape). Sizes (mm) are the catalog's; feature sizes name their source.
SHAPES: dict[str, ShapeSpec] = {
    "apple": ShapeSpec(apple, {"width_mm": 75.0, "height_mm": 67.5, "stem_cavity_depth_mm": 8.0,
                               "stem_cavity_radius_mm": 15.0, "calyx_depth_mm": 4.0, "calyx_radius_mm": 10.0},
                       1, "oblate 75 mm wide x 67.5 mm tall (shape index height/width 0.9, the middle of the 0.8-1.0 "
                          "of dessert apples); stem cavity 8 mm deep, 30 mm across; calyx basin 4 mm deep, 20 mm "
                          "across (estimates of a typical dessert apple; no YCB-scan figures published)"),
    "orange": ShapeSpec(oblate_fruit, {"width_mm": 73.0, "height_mm": 68.0, "stem_dimple_depth_mm": 1.5,
                                       "stem_dimple_radius_mm": 6.0},
                        1, "oblate 73 mm wide x 68 mm tall (height/width 0.93, estimate for a navel/Valencia orange); "
                           "stem-end dimple 1.5 mm deep, 12 mm across (estimate); the peel's oil-gland dimples "
                           "(about 1 mm) are below the mesh's 1.8 mm and the taxels' 4 mm spacing, so their effect "
                           "is the peel's compliance (the material), not geometry"),
    "lemon": ShapeSpec(lemon, {"width_mm": 54.0, "length_mm": 68.0, "nipple_length_mm": 4.0,
                               "nipple_radius_mm": 9.0},
                       1, "54 x 68 mm prolate body with a pointed end (nipple) 4 mm long on a 18 mm base at each end "
                          "(estimate from the Eureka lemon's apical mammilla)"),
    "strawberry": ShapeSpec(strawberry, {"width_mm": 43.8, "length_mm": 55.0, "profile": STRAWBERRY_PROFILE},
                            1, "43.8 mm wide, 55 mm long cone: shoulder at the calyx (top), 28 degree taper to a "
                               "rounded 4 mm tip (estimate of the conic shape class of strawberry shape guides)"),
    "pear": ShapeSpec(pear, {"profile": PEAR_PROFILE}, 4,
                      "pyriform profile: 66.2 mm body at z = -17 mm, waist 42 mm at z = +25 mm, 100 mm long "
                      "(YCB 016_pear's 66.2 x 100 mm; waist from the previous neck sphere's 44 mm, estimate)"),
    "peach": ShapeSpec(stone_fruit, {"width_mm": 59.0, "height_mm": 57.0, "crease_depth_mm": 2.0,
                                     "crease_half_width_mm": 4.0, "stem_cavity_depth_mm": 3.0,
                                     "stem_cavity_radius_mm": 8.0},
                       1, "59 mm wide, 57 mm tall; suture crease 2 mm deep, 8 mm wide round the x-z meridian (stem to tip and on round), where the pinch meets it; stem cavity "
                          "3 mm deep, 16 mm across (estimates of a peach/apricot)"),
    "plum": ShapeSpec(stone_fruit, {"width_mm": 52.0, "height_mm": 52.0, "crease_depth_mm": 1.0,
                                    "crease_half_width_mm": 3.0, "stem_cavity_depth_mm": 2.0,
                                    "stem_cavity_radius_mm": 5.0},
                      1, "52 mm; suture crease 1 mm deep, 6 mm wide round the x-z meridian; stem cavity 2 mm deep (estimates)"),
    "baseball": ShapeSpec(baseball, {"diameter_mm": 72.4, "seam_height_mm": 0.8, "seam_half_width_mm": 3.5,
                                     "seam_curve_b": 0.4},
                          1, "72.4 mm ball (74 mm over the seams, the catalog's diameter) with the two-lobed seam curve "
                             "raised 0.8 mm over a 7 mm wide band (MLB seam heights are about 0.03 in; the double row "
                             "of 108 stitches covers about 7 mm; MLB Rule 3.01 / 1.09 for the ball)"),
}


def visual_mesh_m(shape: ShapeSpec) -> trimesh.Trimesh:
    """The shape's surface in metres, origin at its bounding-box centre (the catalog frame)."""
    return centred_m(sample(shape, N_AZIMUTH, N_POLAR))


def centred_m(mesh: trimesh.Trimesh, centre_mm: np.ndarray | None = None) -> trimesh.Trimesh:
    """The mesh (mm) moved so that its bounding-box centre (or `centre_mm`) is the origin, in metres."""
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    c = (lo + hi) / 2.0 if centre_mm is None else centre_mm
    return trimesh.Trimesh((mesh.vertices - c) / 1000.0, mesh.faces, process=False)


def collision_parts_m(shape: ShapeSpec, margin_m: float) -> list[trimesh.Trimesh]:
    """Convex collision parts (m, catalog frame): hulls of z slabs of the coarse surface, moved inward by the margin."""
    from scipy.spatial import ConvexHull

    fine = sample(shape, N_AZIMUTH, N_POLAR)
    centre = (fine.vertices.min(axis=0) + fine.vertices.max(axis=0)) / 2.0
    coarse = sample(shape, N_AZIMUTH_COLLISION, N_POLAR_COLLISION)
    normals = np.asarray(coarse.vertex_normals, dtype=float)
    v = (coarse.vertices - centre) / 1000.0 - margin_m * normals
    # slabs of whole rings (top to bottom); neighbouring slabs share their boundary ring, so they leave no gap
    rings = np.array_split(np.arange(1, N_POLAR_COLLISION), shape.slabs)
    parts = []
    for k, sel in enumerate(rings):
        lo_ring = int(sel[0]) - (1 if k > 0 else 0)
        idx = [1 + (i - 1) * N_AZIMUTH_COLLISION + j for i in range(lo_ring if k > 0 else 1, int(sel[-1]) + 1)
               for j in range(N_AZIMUTH_COLLISION)]
        if k == 0:
            idx = [0] + idx  # the top pole
        if k == shape.slabs - 1:
            idx = idx + [len(v) - 1]  # the bottom pole
        pts = v[idx]
        hull = ConvexHull(pts)
        parts.append(trimesh.Trimesh(pts[hull.vertices], hull_faces(hull), process=False))
    return parts


def hull_faces(hull) -> np.ndarray:
    """The hull's triangles indexed into its own vertex list (hull.vertices order), wound outward."""
    remap = {int(g): n for n, g in enumerate(hull.vertices)}
    faces = []
    for tri, eq in zip(hull.simplices, hull.equations):
        a, b, c = hull.points[tri]
        if np.dot(np.cross(b - a, c - a), eq[:3]) < 0:  # qhull's facet normal points outward
            tri = tri[[0, 2, 1]]
        faces.append([remap[int(i)] for i in tri])
    return np.array(faces)
