"""The objects' signed distance: a meshed object's grid (`workbench.objects.grid_sdf.GridSDF`) built, beside
trimesh's signed distance on the same nodes, and any object's SDF queried at one fingertip read's cover points (a
whole read per object is `workbench.benchmarks.trials.bench_physics` on that object)."""

from __future__ import annotations

import time

import numpy as np

#: The meshed fruit and the baseball, and the tennis ball's analytic sphere to compare with.
MESH_OBJECTS = ("apple", "orange", "lemon", "strawberry", "pear", "peach", "plum", "baseball")


def bench_grid_build(object_key: str, *, trimesh_points: int = 5000) -> dict:
    """Build the object's grid (KD-tree distance and column ray parity, no cache) and time trimesh's
    `proximity.signed_distance` on `trimesh_points` random nodes of it, extrapolated to the whole grid.

    Returns:
        triangles, nodes, build_s (the grid's wall time), trimesh_s (extrapolated wall time).
    """
    import trimesh

    from workbench.objects.catalog import load_catalog
    from workbench.objects.grid_sdf import GridSDF
    from workbench.objects.sdf import MESH_GRID_SPACING_M, object_mesh

    mesh = object_mesh(load_catalog()[object_key])
    t0 = time.perf_counter()
    grid = GridSDF(mesh, spacing_m=MESH_GRID_SPACING_M)
    build = time.perf_counter() - t0
    n = int(np.prod(grid.shape))
    axes = [grid.origin_m[k] + grid.spacing_m * np.arange(grid.shape[k]) for k in range(3)]
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    pick = nodes[np.random.default_rng(0).choice(n, min(trimesh_points, n), replace=False)]
    t0 = time.perf_counter()
    trimesh.proximity.signed_distance(mesh, pick)
    return {"triangles": len(mesh.faces), "nodes": n, "build_s": build,
            "trimesh_s": (time.perf_counter() - t0) * n / len(pick)}


def bench_sdf_query(object_key: str, *, calls: int = 20000) -> dict:
    """The signed-distance query alone: the cover points of one read, placed against the object's +x side as in
    a pinch, in the taxel model's layout (the transpose of a (3, n) array).

    Returns:
        points (per query), query_cpu_us (CPU time per query).
    """
    from workbench.objects.catalog import load_catalog
    from workbench.objects.sdf import sdf_for
    from workbench.sim import tactile

    geo = tactile.sensor_geometry(tactile.TactileConfig())
    spec = load_catalog()[object_key]
    sdf = sdf_for(spec)
    pts = geo.points_link_t + np.array([[spec.grasp_width_m / 2.0], [0.0], [0.0]])
    sdf.distance(pts.T)
    t0 = time.process_time()
    for _ in range(calls):
        sdf.distance(pts.T)
    return {"points": pts.shape[1], "query_cpu_us": (time.process_time() - t0) / calls * 1e6}
