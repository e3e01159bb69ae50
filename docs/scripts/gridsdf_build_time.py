"""Build time of the meshed objects' GridSDF, and trimesh's signed distance on a sample of the same grid.

    python docs/scripts/gridsdf_build_time.py [--objects apple,pear] [--trimesh-points 5000]

For each object: nodes of its grid (`workbench.objects.sdf.MESH_GRID_SPACING_M`), the wall time of `GridSDF` (KD-tree
distance and column ray parity), and trimesh's `proximity.signed_distance` on `--trimesh-points` random nodes,
extrapolated to the whole grid; the figures quoted in objects_ycb/README.md ("YCB-style meshes").
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import trimesh

from workbench.objects.catalog import load_catalog
from workbench.objects.sdf import object_mesh
from workbench.objects.sdf import MESH_GRID_SPACING_M, GridSDF


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", default="apple,orange,lemon,strawberry,pear,peach,plum,baseball")
    ap.add_argument("--trimesh-points", type=int, default=5000)
    args = ap.parse_args(argv)
    catalog = load_catalog()
    print("| object | triangles | grid nodes | GridSDF build (s) | trimesh, whole grid (s, extrapolated) |")
    print("|---|---|---|---|---|")
    for key in args.objects.split(","):
        mesh = object_mesh(catalog[key])
        t0 = time.perf_counter()
        grid = GridSDF(mesh, spacing_m=MESH_GRID_SPACING_M)
        build = time.perf_counter() - t0
        n = int(np.prod(grid.shape))
        axes = [grid.origin_m[k] + grid.spacing_m * np.arange(grid.shape[k]) for k in range(3)]
        nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        pick = nodes[np.random.default_rng(0).choice(n, min(args.trimesh_points, n), replace=False)]
        t0 = time.perf_counter()
        trimesh.proximity.signed_distance(mesh, pick)
        tm = (time.perf_counter() - t0) * n / len(pick)
        print(f"| {key} | {len(mesh.faces)} | {n} | {build:.1f} | {tm:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
