"""Collision hulls within a vertex budget: each convex part cut down to the fewest of its own vertices whose hull
stays within a stated distance of it.

Bullet finds a convex part's contacts by GJK, whose support query walks every vertex of the part, once per
iteration, per hand link near the object. A part generated from a fine surface carries more vertices than its
shape needs: the potted meat can's two slabs had 444 and 278, and its whole trials cost Bullet about 1.5 times the
tennis ball's (a primitive sphere), most of it in the narrow phase (`workbench bench --all-objects`, its per-object
table). `reduce_hull` keeps a part's vertices by farthest-point insertion (start from the six extremes along the
axes, add the vertex farthest outside the hull of those kept) until every vertex of the part lies within
`HULL_TOLERANCE_M` of the kept hull, checked by exact point-to-hull distance. The kept hull lies inside the
part, so the contact surface moves inward by at most the tolerance, never outward.

The tolerance is 0.2 mm: a tenth of the fingertip's 2.1 mm cover (`workbench.sim.taxels`: sensor radius 4.4 mm,
cover radius 6.5 mm), and a quarter of the 0.8 mm the fingertip's contact yields under the 1 N of a nominal grip
(8000 N/m, `workbench.objects.contact`), within the 0.1-0.2 mm the speed issue (27) set as its bound. The
fingertips' taxels feel the object's visual mesh (`workbench.objects.sdf`), not these hulls, so only the solver's
contact moves. The built-in set's generator (`python objects_ycb/generate.py`) and `workbench objects add` both
cut every convex part with it, and the generator prints what each object's parts kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["HULL_TOLERANCE_M", "ReducedHull", "reduce_hull", "distance_outside"]

#: Greatest distance (m) of a part's vertex from its reduced hull (see the module docstring for the reason).
HULL_TOLERANCE_M = 0.2e-3


@dataclass(frozen=True)
class ReducedHull:
    """A convex part cut to a subset of its vertices.

    Attributes:
        vertices: the kept vertices (m), in the order of the input.
        faces: outward-wound triangles indexing `vertices`.
        n_input: vertices of the input part's hull.
        error_m: greatest distance of an input vertex from the kept hull (m), <= the tolerance.
    """

    vertices: np.ndarray
    faces: np.ndarray
    n_input: int
    error_m: float


def _hull(points: np.ndarray):
    from scipy.spatial import ConvexHull

    return ConvexHull(points)


def _faces(hull, points: np.ndarray) -> np.ndarray:
    """The hull's triangles indexed into `points` (the hull's input), wound outward."""
    faces = []
    for tri, eq in zip(hull.simplices, hull.equations):
        a, b, c = points[tri]
        if np.dot(np.cross(b - a, c - a), eq[:3]) < 0:
            tri = tri[[0, 2, 1]]
        faces.append(tri)
    return np.asarray(faces, dtype=np.int64)


def distance_outside(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Euclidean distance (m) of each point from the closed convex surface (vertices, faces); 0 inside."""
    import trimesh

    mesh = trimesh.Trimesh(vertices, faces, process=False)
    closest, distance, _ = trimesh.proximity.closest_point(mesh, points)
    inside = mesh.contains(points) if mesh.is_watertight else np.zeros(len(points), dtype=bool)
    return np.where(inside, 0.0, distance)


def reduce_hull(points: np.ndarray, tolerance_m: float = HULL_TOLERANCE_M) -> ReducedHull:
    """The fewest of a convex part's vertices, by farthest-point insertion, whose hull lies within
    `tolerance_m` of every vertex of the part.

    Deterministic: the same points give the same vertices in the same order.

    Args:
        points: the part's vertices (m), (n, 3); its hull is the part.
        tolerance_m: greatest distance (m) of a part's vertex from the kept hull (> 0).

    Raises:
        ValueError: a tolerance <= 0, or points that do not span a volume.
    """
    if not tolerance_m > 0:
        raise ValueError(f"hull tolerance {tolerance_m!r} m: expected a positive distance")
    pts = np.asarray(points, dtype=float)
    hull = _hull(pts)  # raises on flat or collinear points
    candidates = pts[np.sort(hull.vertices)]
    n = len(candidates)
    keep: list[int] = []
    for axis in range(3):
        for k in (int(candidates[:, axis].argmin()), int(candidates[:, axis].argmax())):
            if k not in keep:
                keep.append(k)
    while True:
        while len(keep) < 4 or np.linalg.matrix_rank(candidates[keep[1:]] - candidates[keep[0]]) < 3:
            # the extremes may be coplanar (a flat part): add the point farthest from them until they span 3-D
            spread = np.min(np.linalg.norm(candidates[:, None, :] - candidates[keep][None, :, :], axis=2), axis=1)
            keep.append(int(spread.argmax()))
        kept = _hull(candidates[keep])
        # distance outside each facet's plane: a lower bound of the distance to the hull, exact over a face
        planes = kept.equations
        outside = (candidates @ planes[:, :3].T + planes[:, 3]).max(axis=1)
        k = int(outside.argmax())
        if outside[k] > tolerance_m:
            keep.append(k)
            continue
        order = sorted(keep)
        vertices = candidates[order]
        final = _hull(vertices)
        used = np.unique(final.simplices)
        vertices = vertices[used]
        faces = _faces(_hull(vertices), vertices)
        exact = distance_outside(candidates, vertices, faces)
        worst = int(exact.argmax())
        if exact[worst] > tolerance_m:  # near an edge or a corner of the kept hull the plane bound is short
            keep.append(worst)
            continue
        return ReducedHull(vertices=vertices, faces=faces, n_input=n, error_m=float(exact.max()))


@dataclass(frozen=True)
class PartBudget:
    """What one object's collision parts kept (a row of the generator's hull table).

    Attributes:
        key: the object.
        vertices_in: vertices of each part as generated, before the cut.
        vertices_kept: vertices of each part after it.
        error_m: greatest distance (m) of a part's vertex from its reduced hull, over the parts.
        visual_error_before_m, visual_error_after_m: greatest distance (m) of a visual-mesh vertex outside the
            contact surface (the parts grown by Bullet's margin), before and after the cut; None where not
            measured.
    """

    key: str
    vertices_in: tuple[int, ...]
    vertices_kept: tuple[int, ...]
    error_m: float
    visual_error_before_m: float | None = None
    visual_error_after_m: float | None = None

    def line(self) -> str:
        vis = ("" if self.visual_error_after_m is None else
               f"; visual mesh outside the contact surface {1000 * self.visual_error_before_m:.3f} -> "
               f"{1000 * self.visual_error_after_m:.3f} mm")
        return (f"{self.key}: {len(self.vertices_in)} part(s), {sum(self.vertices_in)} -> "
                f"{sum(self.vertices_kept)} vertices ({'+'.join(map(str, self.vertices_kept))}), "
                f"cut {1000 * self.error_m:.3f} mm{vis}")


def visual_error_m(visual_vertices: np.ndarray, parts: list[tuple[np.ndarray, np.ndarray]], margin_m: float) -> float:
    """Greatest distance (m) of a visual-mesh vertex outside the contact surface of convex parts grown by
    `margin_m` (Bullet's margin): how far the solver's contact lies inside the surface the object shows."""
    v = np.asarray(visual_vertices, dtype=float)
    gap = np.full(len(v), np.inf)
    for vertices, faces in parts:
        gap = np.minimum(gap, distance_outside(v, vertices, faces))
    return float(np.max(np.clip(gap - margin_m, 0.0, None))) if len(v) else 0.0
