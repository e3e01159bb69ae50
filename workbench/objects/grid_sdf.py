"""Signed distance of a closed triangle mesh, sampled once on a regular grid: `GridSDF`, and its per-user cache.

`GridSDF` samples the signed distance on a regular grid (`nearest_triangle_distance`: exact point-triangle
distance within `EXACT_BAND_M` of the surface; sign from ray parity along the grid's z columns) and interpolates
it trilinearly; the error is at most about h^2 kappa / 8 for a grid step h and surface curvature kappa (points
beyond the grid get the distance to the grid box added, so they never read as intruding). `cached_grid_sdf`
keeps built grids in the per-user cache, keyed by the mesh and the grid's settings. The signed distance of a
catalog object, analytic or on a grid, is `workbench.objects.sdf.sdf_for`'s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from workbench.core.errors import ConfigError

__all__ = ["EXACT_BAND_M", "GRID_CACHE_VERSION", "GridSDF", "as_points", "cached_grid_sdf", "grid_cache_key",
           "nearest_triangle_distance"]


def as_points(points_m: np.ndarray) -> np.ndarray:
    """Points as a float array of shape (n, 3) (m); ConfigError for any other shape."""
    pts = np.asarray(points_m, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ConfigError(f"points must have shape (n, 3), got {pts.shape}")
    return pts


class GridSDF:
    """Signed distance of a closed triangle mesh, sampled on a regular grid and trilinearly interpolated.

    Built once from a `trimesh.Trimesh` (exact distance to the nearest triangle, negative inside by ray parity
    along the grid's z columns); `distance` then costs a few array operations per point. Points outside the grid get the
    value at the nearest grid point plus their distance to the grid box, which never under-estimates how far
    they are from the object (the grid reaches `padding_m` beyond the mesh's bounds).

    Attributes:
        lipschitz_bound: a proven bound on the interpolated distance's slope (the largest node differences along
            each axis over the step, with the box's distance added beyond it; about 2 for the catalog's meshes):
            |distance(p) - distance(q)| <= lipschitz_bound |p - q| (`workbench.objects.sdf.SDF`).

    Args:
        mesh: a closed (watertight) trimesh.Trimesh in the object's frame (m).
        spacing_m: grid step (m); None picks the step that puts about `max_points` nodes on the grid.
        padding_m: how far the grid reaches beyond the mesh's bounding box (m).
        max_points: node budget when `spacing_m` is None.

    Raises:
        ConfigError: a mesh that is not watertight (its inside is undefined), or a non-positive step/padding.
    """

    def __init__(self, mesh, *, spacing_m: float | None = None, padding_m: float = 0.005,
                 max_points: int = 60_000):
        import trimesh

        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            raise ConfigError(f"GridSDF needs a non-empty trimesh.Trimesh, got {type(mesh).__name__}")
        if not mesh.is_watertight:
            raise ConfigError("GridSDF needs a watertight mesh (its inside is undefined otherwise)")
        if not padding_m > 0:
            raise ConfigError.out_of_range("padding_m", padding_m, "> 0 m")
        lo = np.asarray(mesh.bounds[0], dtype=float) - padding_m
        hi = np.asarray(mesh.bounds[1], dtype=float) + padding_m
        if spacing_m is None:
            spacing_m = float((np.prod(hi - lo) / max_points) ** (1.0 / 3.0))
        if not spacing_m > 0:
            raise ConfigError.out_of_range("spacing_m", spacing_m, "> 0 m")
        shape = np.maximum(np.ceil((hi - lo) / spacing_m).astype(int) + 1, 2)
        axes = [lo[k] + spacing_m * np.arange(shape[k]) for k in range(3)]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        dist = nearest_triangle_distance(mesh, grid)
        inside = _column_parity_inside(mesh, lo, spacing_m, tuple(int(s) for s in shape))
        self._set_grid(np.where(inside, -dist, dist).reshape(tuple(int(s) for s in shape)), lo, float(spacing_m))

    @classmethod
    def from_grid(cls, values: np.ndarray, origin_m: np.ndarray, spacing_m: float) -> "GridSDF":
        """A GridSDF of node values already computed (shape (nx, ny, nz), each >= 2; the node (0, 0, 0) at
        `origin_m`): what `cached_grid_sdf` reads back; it reads the same distances as the grid it was built as."""
        values = np.asarray(values, dtype=float)
        if values.ndim != 3 or min(values.shape) < 2 or not np.all(np.isfinite(values)):
            raise ConfigError(f"grid values of shape {values.shape}: expected finite (nx, ny, nz), each >= 2")
        if not spacing_m > 0:
            raise ConfigError.out_of_range("spacing_m", spacing_m, "> 0 m")
        sdf = cls.__new__(cls)
        sdf._set_grid(values, np.asarray(origin_m, dtype=float), float(spacing_m))
        return sdf

    def _set_grid(self, values: np.ndarray, lo: np.ndarray, spacing_m: float) -> None:
        shape = np.asarray(values.shape)
        self.origin_m = lo
        self.spacing_m = spacing_m
        self.shape = tuple(int(s) for s in shape)
        self.values = values
        self._upper = lo + spacing_m * (shape - 1)
        # the 8 corner values of every cell, one row per corner (x fastest), so that a read gathers one column
        # per point; reads work on coordinate rows (3, n): the taxel model hands its points over as the transpose
        # of a (3, n) array, so every step runs along contiguous rows (about 3 times faster than (n, 3) with the
        # same arithmetic, bit for bit; `workbench bench --only sdf`)
        v = self.values
        self._corners_t = np.ascontiguousarray(np.stack(
            [v[:-1, :-1, :-1], v[1:, :-1, :-1], v[:-1, 1:, :-1], v[1:, 1:, :-1],
             v[:-1, :-1, 1:], v[1:, :-1, 1:], v[:-1, 1:, 1:], v[1:, 1:, 1:]], axis=0).reshape(8, -1))
        self._cell_strides = ((shape[1] - 1) * (shape[2] - 1), shape[2] - 1)
        self._cell_strides_row = np.array([*self._cell_strides, 1], dtype=np.intp)
        self._last_cell = (np.asarray(self.shape) - 2)[:, None]
        self._lower_col = lo[:, None]
        self._upper_col = self._upper[:, None]
        # The trilinear interpolant's slope along x within a cell is a weighted mean (weights >= 0, summing to 1)
        # of the cell's 4 node differences along x over the step, so |df/dx| <= max |v[i+1] - v[i]| / h over the
        # grid, and likewise along y and z: |grad f| <= g. Beyond the grid box the distance is f(P q) + |q - P q|
        # (P the projection onto the box, firmly non-expansive: |P q - P r|^2 + |(q - P q) - (r - P r)|^2 <=
        # |q - r|^2), so by Cauchy-Schwarz the whole function is sqrt(g^2 + 1)-Lipschitz.
        slopes = [float(np.abs(np.diff(v, axis=k)).max()) / spacing_m for k in range(3)]
        self.lipschitz_bound = float(np.sqrt(slopes[0] ** 2 + slopes[1] ** 2 + slopes[2] ** 2 + 1.0))

    def distance(self, points_m: np.ndarray) -> np.ndarray:
        q = as_points(points_m).T  # (3, n) coordinate rows
        clamped = np.minimum(np.maximum(q, self._lower_col), self._upper_col)
        out = q - clamped
        u = (clamped - self._lower_col) * (1.0 / self.spacing_m)
        i0 = np.minimum(u.astype(np.intp), self._last_cell)  # u >= 0: truncation is the floor
        f = u - i0
        cell = self._cell_strides_row @ i0  # integer arithmetic: exact, one call for the three axes
        c = np.take(self._corners_t, cell, axis=1)  # (8, n): corners in x-fastest order
        lo_x = c[0::2]
        cx = lo_x + (c[1::2] - lo_x) * f[0]  # (4, n): along x
        lo_y = cx[0::2]
        cy = lo_y + (cx[1::2] - lo_y) * f[1]  # (2, n): along y
        inside = cy[0] + (cy[1] - cy[0]) * f[2]
        if not out.any():
            # every point within the grid box (a fingertip's cover points, nearly always): the distance to the box
            # is +0.0 for each, and adding it is adding +0.0, done in one step
            return inside + 0.0
        return inside + np.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2])


#: Within this distance of the surface (m), `nearest_triangle_distance` is exact; beyond it the value may exceed
#: the true distance by at most the largest centroid-to-vertex distance of the mesh's triangles.
EXACT_BAND_M = 0.005
_CANDIDATES = (1, 16, 64, 256)
_CHUNK_PAIRS = 200_000


def _triangle_distances(triangles: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Exact distance of each point to its paired triangle, (n, 3, 3) and (n, 3) -> (n,).

    Ericson's closest point on a triangle (Real-Time Collision Detection, 5.1.5), vectorised: the Voronoi
    region of the point (a vertex, an edge or the face) decides the closest point, in chunks.
    """
    out = np.empty(len(points))
    for lo in range(0, len(points), _CHUNK_PAIRS):
        hi = lo + _CHUNK_PAIRS
        p, t = points[lo:hi], triangles[lo:hi]
        a, b, c = t[:, 0], t[:, 1], t[:, 2]
        ab, ac, ap = b - a, c - a, p - a
        d1, d2 = np.einsum("ij,ij->i", ab, ap), np.einsum("ij,ij->i", ac, ap)
        bp = p - b
        d3, d4 = np.einsum("ij,ij->i", ab, bp), np.einsum("ij,ij->i", ac, bp)
        cp = p - c
        d5, d6 = np.einsum("ij,ij->i", ab, cp), np.einsum("ij,ij->i", ac, cp)
        va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
        with np.errstate(divide="ignore", invalid="ignore"):
            denom = 1.0 / (va + vb + vc)
            v, w = vb * denom, vc * denom
            q = a + ab * v[:, None] + ac * w[:, None]  # the face region
            # edge regions (bc, ac, ab), then vertex regions, each overriding where it applies
            w_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
            on = (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0)
            q = np.where(on[:, None], b + (c - b) * w_bc[:, None], q)
            w_ac = d2 / (d2 - d6)
            on = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
            q = np.where(on[:, None], a + ac * w_ac[:, None], q)
            v_ab = d1 / (d1 - d3)
            on = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
            q = np.where(on[:, None], a + ab * v_ab[:, None], q)
        q = np.where(((d6 >= 0) & (d5 <= d6))[:, None], c, q)
        q = np.where(((d3 >= 0) & (d4 <= d3))[:, None], b, q)
        q = np.where(((d1 <= 0) & (d2 <= 0))[:, None], a, q)
        out[lo:hi] = np.linalg.norm(p - q, axis=1)
    return out


def nearest_triangle_distance(mesh, points_m: np.ndarray) -> np.ndarray:
    """Unsigned distance (m) from points (n, 3) to a triangle mesh: exact within `EXACT_BAND_M` of it.

    Candidates are the triangles with the k nearest centroids (a KD-tree), k growing through 1, 16, 64, 256
    for the points within the band where they do not yet prove the answer: the nearest triangle's centroid lies within
    d + r_max of the point (d the best distance found, r_max the largest centroid-to-vertex distance), so once
    the k-th centroid is farther than that, no other triangle can be nearer. Points still unproven and nearer
    than `EXACT_BAND_M` get trimesh's exact closest point; the rest (deep inside or far outside) keep the best
    candidate, at most r_max above the true distance (the nearest centroid's triangle is within d + r_max).
    Much faster than trimesh's `signed_distance` on fine grids (objects_ycb/README.md gives figures).
    """
    import trimesh
    from scipy.spatial import cKDTree

    pts = as_points(points_m)
    tris = np.asarray(mesh.triangles, dtype=float)
    centroids = tris.mean(axis=1)
    r_max = float(np.linalg.norm(tris - centroids[:, None, :], axis=2).max())
    tree = cKDTree(centroids)
    best = np.full(len(pts), np.inf)
    todo = np.arange(len(pts))
    for k in _CANDIDATES:
        k = min(k, len(tris))
        dc, idx = tree.query(pts[todo], k=k)
        dc, idx = np.reshape(dc, (len(todo), k)), np.reshape(idx, (len(todo), k))
        d = _triangle_distances(tris[idx.ravel()], np.repeat(pts[todo], k, axis=0)).reshape(len(todo), k)
        best[todo] = np.minimum(best[todo], d.min(axis=1))
        proven = (k == len(tris)) | (dc[:, -1] >= best[todo] + r_max)
        # the true distance is at least the nearest centroid's minus r_max: beyond the band, the bound suffices
        outside_band = dc[:, 0] - r_max >= EXACT_BAND_M
        todo = todo[~(proven | outside_band)]
        if len(todo) == 0 or k == len(tris):
            break
    near = todo[best[todo] < EXACT_BAND_M]
    if len(near):
        _, exact, _ = trimesh.proximity.closest_point(mesh, pts[near])
        best[near] = exact
    return best


def _column_parity_inside(mesh, origin_m: np.ndarray, spacing_m: float, shape: tuple[int, int, int]) -> np.ndarray:
    """Inside test of every node of a regular grid (flattened, ij order) by ray parity along z.

    Each grid column (x_i, y_j) is a ray along z, nudged by a fraction of a micrometre so that it never meets
    an edge or a vertex exactly; a node is inside when an odd number of the mesh's triangles cross its column
    below it (exact for a closed mesh, whatever its orientation).
    """
    tris = np.asarray(mesh.triangles, dtype=float)
    nx, ny, nz = shape
    nudge = spacing_m * np.array([1.3e-4 * np.sqrt(2.0), 1.1e-4 * np.sqrt(3.0)])
    xy = tris[:, :, :2] - origin_m[:2] - nudge  # column (i, j) sits at (i h, j h) in these coordinates
    lo = np.clip(np.ceil(xy.min(axis=1) / spacing_m), 0, [nx - 1, ny - 1]).astype(int)
    hi = np.clip(np.floor(xy.max(axis=1) / spacing_m), -1, [nx - 1, ny - 1]).astype(int)
    span = np.maximum(hi - lo + 1, 0)
    counts = span[:, 0] * span[:, 1]
    tri_of = np.repeat(np.arange(len(tris)), counts)
    start = np.cumsum(counts) - counts
    local = np.arange(int(counts.sum())) - np.repeat(start, counts)
    width = np.maximum(span[tri_of, 1], 1)
    ci = lo[tri_of, 0] + local // width
    cj = lo[tri_of, 1] + local % width
    q = np.stack([ci, cj], axis=1) * spacing_m
    a, b, c = xy[tri_of, 0], xy[tri_of, 1], xy[tri_of, 2]
    det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    ok = np.abs(det) > 0.0  # triangles seen edge-on along z are never crossed
    safe = np.where(ok, det, 1.0)
    u = ((q[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (q[:, 1] - a[:, 1])) / safe
    v = ((b[:, 0] - a[:, 0]) * (q[:, 1] - a[:, 1]) - (q[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])) / safe
    hit = ok & (u > 0) & (v > 0) & (u + v < 1)
    z = tris[tri_of, 0, 2] + u * (tris[tri_of, 1, 2] - tris[tri_of, 0, 2]) + v * (tris[tri_of, 2, 2] - tris[tri_of, 0, 2])
    col = (ci * ny + cj)[hit]
    zlo, zspan = origin_m[2], spacing_m * (nz - 1)
    span_z = max(zspan, float(np.ptp(tris[:, :, 2])), 1e-9) * 2.0
    # one sortable key per crossing and per node: column first, then height scaled into [0, 2)
    crossings = np.sort(col * 4.0 + 2.0 * (z[hit] - zlo + span_z / 2) / (2.0 * span_z))
    first = np.searchsorted(crossings, np.arange(nx * ny) * 4.0)
    node_col = np.repeat(np.arange(nx * ny), nz)
    node_z = np.tile(spacing_m * np.arange(nz), nx * ny)
    below = np.searchsorted(crossings, node_col * 4.0 + 2.0 * (node_z + span_z / 2) / (2.0 * span_z))
    return (below - first[node_col]) % 2 == 1


#: Part of every cached grid's key: bump it when GridSDF's construction changes, so that grids built the old
#: way are never read back.
GRID_CACHE_VERSION = 1


def grid_cache_key(mesh, *, spacing_m: float, padding_m: float) -> str:
    """The cache key of a mesh's grid: SHA-256 of the construction version, the step, the padding and the mesh's
    vertices and faces (float64 and int64 bytes), so that any change of the geometry is a new key."""
    import hashlib

    h = hashlib.sha256()
    h.update(f"GridSDF v{GRID_CACHE_VERSION} spacing {spacing_m!r} padding {padding_m!r}".encode())
    h.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    return h.hexdigest()


def cached_grid_sdf(mesh, *, spacing_m: float, padding_m: float = 0.005, cache_dir: Path | None = None) -> GridSDF:
    """The mesh's GridSDF, read from the per-user cache when it was built before, else built and cached.

    Building a grid costs 2.5-27 s per meshed object (`workbench bench --only gridsdf`), paid by every worker
    process of every collection before this cache; reading it back costs milliseconds. The cached file holds
    the node values, origin and step exactly (float64), so a read-back grid gives the same distances bit for
    bit. Files are written atomically (`atomic.write_atomic`), so parallel workers building the same grid
    leave one whole file; a file that does not read back (truncated, foreign) is rebuilt and replaced.

    Args:
        mesh: a closed trimesh.Trimesh in the object's frame (m).
        spacing_m, padding_m: as GridSDF's.
        cache_dir: where the grids live; None: `paths.user_cache_dir()/sdf`.
    """
    from workbench.core import paths
    from workbench.core.atomic import write_atomic

    folder = Path(cache_dir) if cache_dir is not None else paths.user_cache_dir() / "sdf"
    path = folder / f"{grid_cache_key(mesh, spacing_m=spacing_m, padding_m=padding_m)}.npz"
    try:
        with np.load(path, allow_pickle=False) as f:
            return GridSDF.from_grid(f["values"], f["origin_m"], float(f["spacing_m"]))
    except FileNotFoundError:
        pass
    except (OSError, ValueError, KeyError, ConfigError):
        pass  # unreadable: rebuilt and replaced below
    sdf = GridSDF(mesh, spacing_m=spacing_m, padding_m=padding_m)

    def save(tmp: Path) -> None:
        with open(tmp, "wb") as out:
            np.savez(out, values=sdf.values, origin_m=sdf.origin_m, spacing_m=np.float64(sdf.spacing_m))

    try:
        folder.mkdir(parents=True, exist_ok=True)
        write_atomic(path, save, sync_dir=False)
    except OSError:
        pass  # a read-only cache: the grid is still returned, built
    return sdf
