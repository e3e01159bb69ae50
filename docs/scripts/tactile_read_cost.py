"""Wall and CPU time of one fingertip read per object: `workbench bench`'s tactile figure, for chosen objects.

    python docs/scripts/tactile_read_cost.py [--objects apple,orange,...]

`workbench bench` times the read on the tennis ball (an analytic sphere SDF); this runs the same measurement
(`workbench.commands.bench.bench_physics`: a benchmark trial held through its stabilize phase, then 2000 reads of the
thumb with the trial's noise Generator) on the objects given, so that the cost of the YCB-style meshes' GridSDF
can be compared with it (objects_ycb/README.md, "YCB-style meshes"). `--sdf-only` times the signed-distance query
alone: the 647 cover points of a read, in the taxel model's layout (the transpose of a (3, n) array), CPU time
per call over 20000 calls; run it with another checkout first on PYTHONPATH to compare two implementations.
"""

from __future__ import annotations

import argparse

from workbench.commands.bench import bench_physics

DEFAULT = "tennis_ball,apple,orange,lemon,strawberry,pear,peach,plum,baseball"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", default=DEFAULT)
    ap.add_argument("--sdf-only", action="store_true", help="time only the SDF query of one read's cover points")
    args = ap.parse_args(argv)
    if args.sdf_only:
        return _sdf_only(args.objects.split(","))
    print("| object | read (us, wall) | read (us, CPU) |")
    print("|---|---|---|")
    for key in args.objects.split(","):
        r = bench_physics(seconds=0.5, object_key=key)
        print(f"| {key} | {r['tactile_read_us']:.0f} | {r['tactile_read_cpu_us']:.0f} |")
    return 0


def _sdf_only(keys: list[str], calls: int = 20000) -> int:
    import time

    import numpy as np

    from workbench.sim import tactile
    from workbench.objects.catalog import load_catalog
    from workbench.objects.sdf import sdf_for

    geo = tactile.sensor_geometry(tactile.TactileConfig())
    catalog = load_catalog()
    print("| object | SDF query of a read's cover points (us, CPU) |")
    print("|---|---|")
    for key in keys:
        spec = catalog[key]
        sdf = sdf_for(spec)
        # the cover points placed against the object's +x side, as in a pinch (link frame = object frame here)
        pts = geo.points_link_t + np.array([[spec.grasp_width_m / 2.0], [0.0], [0.0]])
        sdf.distance(pts.T)
        t0 = time.process_time()
        for _ in range(calls):
            sdf.distance(pts.T)
        print(f"| {key} | {(time.process_time() - t0) / calls * 1e6:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
