"""Signed distance of an object's shape: the geometry the fingertip taxels feel.

One concept: `SDF.distance(points)` is the signed distance (m) from points given in the object's own frame
(`workbench.objects.catalog`: origin at the geometric centre, x the pinch axis, z up) to the object's surface,
negative inside, vectorised over points of shape (n, 3) -> (n,). `sdf_for(spec)` returns the SDF of a catalog
object (cached per spec):

- analytic for every primitive catalog shape: sphere, box and cylinder are exact; the ellipsoid uses the
  first-order distance estimate |k0 (k0 - 1) / k1| (k0 = ||p / r||, k1 = ||p / r^2||), exact on the surface and
  along the axes, whose error within 5 mm of the surface is below 0.05 mm for the catalog's ellipsoids
  (tests/test_sdf.py, against trimesh on the generated meshes); the cup is the exact distance to its revolved
  (r, z) profile (a wall ring plus a bottom disc); a compound is the union (minimum) of its elements, read from
  its URDF's collision elements (spheres, and ellipsoid hulls whose true semi-axes are the hull's half extents
  plus PyBullet's 1 mm convex margin), exact outside and within the elements' own error inside;
- `GridSDF` (`workbench.objects.grid_sdf`) for any closed `trimesh.Trimesh`: the signed distance sampled once on
  a regular grid and trilinearly interpolated, for the YCB-style meshes and the user's mesh objects (shape
  `mesh`), read from the per-user cache when it was built before (`cached_grid_sdf`).

Differences from PyBullet's collision shapes, which the solver uses, are stated where they are (objects_ycb/
README.md): the ellipsoids' collision hulls are 222-vertex polytopes (up to 0.3 mm from the true surface), the
cup's wall is 24 flat boxes tangent to the rim circle (up to 0.3 mm outside it between tangent lines). The taxel
model (`workbench.sim.tactile`) only takes the shape of the intrusion from the SDF; the force comes from the solver.
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from workbench.core.errors import ConfigError
from workbench.objects.grid_sdf import (  # re-exported: the mesh SDF was defined here
    EXACT_BAND_M,
    GRID_CACHE_VERSION,  # noqa: F401
    GridSDF,
    as_points,
    cached_grid_sdf,
    grid_cache_key,
    nearest_triangle_distance,
)

#: PyBullet's collision margin around convex meshes (m): a hull's contact surface sits this far outside it.
BULLET_MESH_MARGIN_M = 0.001
#: Grid step of a mesh object's GridSDF (m): fine enough for the millimetre features of the YCB-style meshes
#: (a seam 0.8 mm high over 7 mm, a crease 2 mm deep over 8 mm); trilinear error h^2 kappa / 8 = 8 um on a
#: 37 mm radius.
MESH_GRID_SPACING_M = 0.0015


class SDF(Protocol):
    """Signed distance of a shape in its own frame (m, negative inside).

    An SDF may also have `lipschitz_bound`: a proven bound L on how fast its computed distance changes,
    |distance(p) - distance(q)| <= L |p - q| (1 for an exact distance), or None where none is proven; a fingertip
    read uses it to skip the cover points that provably cannot touch (`workbench.sim.tactile.Fingertip`).
    """

    def distance(self, points_m: np.ndarray) -> np.ndarray:
        """Signed distance (m), shape (n,), of points (n, 3) in the object's frame (m)."""
        ...


#: The Lipschitz bound of an exact signed distance: it changes by at most 1 m per m.
EXACT_LIPSCHITZ = 1.0


@dataclass(frozen=True)
class SphereSDF:
    """A sphere of `radius_m` centred at `centre_m` (exact)."""

    radius_m: float
    centre_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    #: an exact distance: 1-Lipschitz
    lipschitz_bound = EXACT_LIPSCHITZ

    def distance(self, points_m: np.ndarray) -> np.ndarray:
        d = as_points(points_m) - np.asarray(self.centre_m)
        return np.sqrt(np.einsum("ij,ij->i", d, d)) - self.radius_m


@dataclass(frozen=True)
class BoxSDF:
    """A box of half extents `half_m` centred at the origin, axes along the frame's (exact)."""

    half_m: tuple[float, float, float]

    #: an exact distance: 1-Lipschitz
    lipschitz_bound = EXACT_LIPSCHITZ

    def distance(self, points_m: np.ndarray) -> np.ndarray:
        q = np.abs(as_points(points_m)) - np.asarray(self.half_m)
        outside = np.maximum(q, 0.0)
        return np.sqrt(np.einsum("ij,ij->i", outside, outside)) + np.minimum(q.max(axis=1), 0.0)


@dataclass(frozen=True)
class CylinderSDF:
    """A solid cylinder of `radius_m` and `height_m`, axis along z, centred at the origin (exact)."""

    radius_m: float
    height_m: float

    #: an exact distance: 1-Lipschitz
    lipschitz_bound = EXACT_LIPSCHITZ

    def distance(self, points_m: np.ndarray) -> np.ndarray:
        p = as_points(points_m)
        dr = np.hypot(p[:, 0], p[:, 1]) - self.radius_m
        dz = np.abs(p[:, 2]) - self.height_m / 2.0
        return np.hypot(np.maximum(dr, 0.0), np.maximum(dz, 0.0)) + np.minimum(np.maximum(dr, dz), 0.0)


@dataclass(frozen=True)
class EllipsoidSDF:
    """An ellipsoid of semi-axes `semi_m` centred at `centre_m`, axes along the frame's.

    The estimate k0 (k0 - 1) / k1 with k0 = ||p / r||, k1 = ||p / r^2|| (the first-order Taylor distance
    f / ||grad f|| of f = k0 - 1, scaled): zero exactly on the surface, exact along the axes, and within 0.05 mm
    of the true distance within 5 mm of the catalog ellipsoids' surfaces (tests/test_sdf.py).
    """

    semi_m: tuple[float, float, float]
    centre_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    #: None: the first-order estimate is not an exact distance, and no bound on its slope is proven
    lipschitz_bound = None

    def distance(self, points_m: np.ndarray) -> np.ndarray:
        p = as_points(points_m) - np.asarray(self.centre_m)
        r = np.asarray(self.semi_m)
        a = p / r
        b = a / r
        k0 = np.sqrt(np.einsum("ij,ij->i", a, a))
        k1 = np.sqrt(np.einsum("ij,ij->i", b, b))
        safe = k1 > 1e-12
        out = np.full(len(p), -float(r.min()))  # the centre: the nearest surface is the shortest semi-axis away
        out[safe] = k0[safe] * (k0[safe] - 1.0) / k1[safe]
        return out


@dataclass(frozen=True)
class CupSDF:
    """An open cup: outer radius, height, wall and bottom thickness, axis z, open at +z, centred on its box.

    The exact distance to the (r, z) profile revolved about z: the union of the wall ring
    [r_o - wall, r_o] x [-h/2, h/2] and the bottom disc [0, r_o - wall/2] x [-h/2, -h/2 + bottom] (overlapping the
    wall by half its thickness so that the union has no seam); a union of two rectangles is exact outside and
    inside within the rectangles' own distance (thin walls: at most half the wall thickness).
    """

    outer_radius_m: float
    height_m: float
    wall_m: float
    bottom_m: float

    @staticmethod
    def _rect(r: np.ndarray, z: np.ndarray, rc: float, zc: float, hr: float, hz: float) -> np.ndarray:
        qr, qz = np.abs(r - rc) - hr, np.abs(z - zc) - hz
        return np.hypot(np.maximum(qr, 0.0), np.maximum(qz, 0.0)) + np.minimum(np.maximum(qr, qz), 0.0)

    #: the minimum of two exact (1-Lipschitz) distances in (r, z), and (x, y, z) -> (r, z) is 1-Lipschitz
    lipschitz_bound = EXACT_LIPSCHITZ

    def distance(self, points_m: np.ndarray) -> np.ndarray:
        p = as_points(points_m)
        r, z = np.hypot(p[:, 0], p[:, 1]), p[:, 2]
        ro, h, t, tb = self.outer_radius_m, self.height_m, self.wall_m, self.bottom_m
        wall = self._rect(r, z, ro - t / 2.0, 0.0, t / 2.0, h / 2.0)
        # the disc's (r, z) rectangle spans r in [-(ro - t/2), ro - t/2]: symmetric about the axis
        bottom = self._rect(r, z, 0.0, -h / 2.0 + tb / 2.0, ro - t / 2.0, tb / 2.0)
        return np.minimum(wall, bottom)


@dataclass(frozen=True)
class UnionSDF:
    """The union of shapes: the minimum of their distances (exact outside; inside, within the parts' error)."""

    parts: tuple

    @property
    def lipschitz_bound(self) -> float | None:
        """The largest of the parts' bounds (a minimum of L-Lipschitz functions is L-Lipschitz); None if a part
        has none."""
        bounds = [getattr(part, "lipschitz_bound", None) for part in self.parts]
        return None if any(b is None for b in bounds) else max(bounds)

    def distance(self, points_m: np.ndarray) -> np.ndarray:
        p = as_points(points_m)
        out = self.parts[0].distance(p)
        for part in self.parts[1:]:
            out = np.minimum(out, part.distance(p))
        return out


def compound_parts_from_urdf(urdf_path: Path) -> tuple:
    """The elements of a compound object from its URDF's collision elements (object frame).

    Spheres come with their radius and origin; convex mesh elements are the ellipsoid hulls written by
    `workbench.objects.ycb.geometry` (translated into place, axes along the frame's, vertices at the six axis extremes,
    shrunk by PyBullet's margin), so the true ellipsoid is centred on the hull's bounding box with semi-axes its
    half extents plus the margin.
    """
    root = ET.parse(urdf_path).getroot()
    parts = []
    for col in root.iter("collision"):
        origin = col.find("origin")
        xyz = np.zeros(3) if origin is None else np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])
        rpy = [0.0, 0.0, 0.0] if origin is None else [float(v) for v in origin.get("rpy", "0 0 0").split()]
        geom = col.find("geometry")
        sphere, mesh = geom.find("sphere"), geom.find("mesh")
        if sphere is not None:
            parts.append(SphereSDF(float(sphere.get("radius")), tuple(float(v) for v in xyz)))
        elif mesh is not None:
            if any(abs(a) > 1e-12 for a in rpy):
                raise ConfigError(f"{urdf_path.name}: rotated mesh elements are not supported in a compound")
            verts = _obj_vertices((urdf_path.parent / mesh.get("filename")).resolve()) + xyz
            lo, hi = verts.min(axis=0), verts.max(axis=0)
            parts.append(EllipsoidSDF(tuple(float(v) for v in (hi - lo) / 2.0 + BULLET_MESH_MARGIN_M),
                                      tuple(float(v) for v in (hi + lo) / 2.0)))
        else:
            raise ConfigError(f"{urdf_path.name}: a compound's elements must be spheres or ellipsoid hulls")
    if not parts:
        raise ConfigError(f"{urdf_path.name}: no collision elements")
    return tuple(parts)


def _obj_vertices(path: Path) -> np.ndarray:
    rows = [line.split()[1:4] for line in path.read_text().splitlines() if line.startswith("v ")]
    return np.array(rows, dtype=float)


def object_mesh(spec):
    """The object's surface in its own frame (m; x = pinch axis, origin at the geometric centre).

    For a `mesh` object this is the user's mesh, scaled and moved into the object frame; for the built-in
    shapes, their generated visual mesh, which is the same surface as their collision shape.

    Args:
        spec: a catalog object (`workbench.objects.catalog.ObjectSpec`; its `mesh_path` is read).

    Returns:
        A trimesh.Trimesh.
    """
    import trimesh

    return trimesh.load(str(spec.mesh_path), force="mesh", process=False)


@functools.lru_cache(maxsize=64)
def sdf_for(spec) -> SDF:
    """The signed distance function of a catalog object's shape, in its own frame (cached per spec).

    Args:
        spec: a `workbench.objects.catalog.ObjectSpec`.

    Returns:
        An SDF: analytic for sphere, ellipsoid, cylinder, box, cup and compound; a GridSDF of the object's mesh
        for shape "mesh".

    Raises:
        ConfigError: a shape this module does not know.
    """
    d = spec.dims_m
    if spec.shape == "sphere":
        return SphereSDF(d[0] / 2.0)
    if spec.shape == "ellipsoid":
        return EllipsoidSDF((d[0] / 2.0, d[1] / 2.0, d[2] / 2.0))
    if spec.shape == "cylinder":
        return CylinderSDF(d[0] / 2.0, d[1])
    if spec.shape == "box":
        return BoxSDF((d[0] / 2.0, d[1] / 2.0, d[2] / 2.0))
    if spec.shape == "cup":
        return CupSDF(d[0] / 2.0, d[1], d[2], d[3])
    if spec.shape == "compound":
        return UnionSDF(compound_parts_from_urdf(Path(spec.urdf_path)))
    if spec.shape == "mesh":
        mesh = object_mesh(spec)
        if not mesh.is_watertight:  # small holes filled, as `workbench.objects.mesh` does for the solid
            repaired = mesh.copy()
            repaired.fill_holes()
            mesh = repaired
        # A mesh that is still not closed collides as its convex hull (`workbench.objects.mesh`'s documented
        # fallback), so the fingertips feel the hull too.
        return cached_grid_sdf(mesh if mesh.is_watertight else mesh.convex_hull, spacing_m=MESH_GRID_SPACING_M)
    raise ConfigError(f"no signed distance for shape {spec.shape!r}; known: sphere, ellipsoid, cylinder, box, "
                      f"cup, compound, mesh")


__all__ = ["SDF", "SphereSDF", "BoxSDF", "CylinderSDF", "EllipsoidSDF", "CupSDF", "UnionSDF", "GridSDF",
           "compound_parts_from_urdf", "nearest_triangle_distance", "cached_grid_sdf", "grid_cache_key",
           "object_mesh", "sdf_for", "BULLET_MESH_MARGIN_M", "EXACT_BAND_M", "EXACT_LIPSCHITZ"]

