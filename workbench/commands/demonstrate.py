"""`workbench demonstrate`: collect stable-grasp demonstrations and fit the GMM (`workbench.protocol.demonstrate`),
then print what was judged and what the model predicts."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

__all__ = ["configure", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of `workbench demonstrate`."""
    from workbench.commands.arguments import add_catalog_argument
    from workbench.protocol.demonstrate import DEMO_OBJECTS
    from workbench.protocol.settings import add_config_argument

    parser.add_argument("--objects", default=",".join(DEMO_OBJECTS), help="comma-separated catalog keys")
    parser.add_argument("--placements", type=int, default=3, help="operator placements per object")
    parser.add_argument("--candidates", type=int, default=16, help="candidate targets per placement")
    parser.add_argument("--keep", type=int, default=2, help="stable demonstrations kept per placement")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=None,
                        help="demonstrations CSV (default ./stable_grasp/demonstrations.csv of the current directory)")
    parser.add_argument("--model", type=Path, default=None,
                        help="fitted GMM, JSON, with a README.md beside it (default ./stable_grasp/gmm.json)")
    add_catalog_argument(parser)
    add_config_argument(parser)


def run(args: argparse.Namespace) -> int:
    """Run `workbench demonstrate`; prints the candidates judged, the files written and the model's predictions."""
    from workbench.core import paths
    from workbench.objects.catalog import open_catalog
    from workbench.protocol.demonstrate import demonstrate
    from workbench.protocol.settings import trial_config

    config = trial_config(args)
    catalog = open_catalog(config.catalog)
    keys = [k.strip() for k in args.objects.split(",") if k.strip()]
    for k in keys:
        catalog[k]  # raises UnknownObjectError naming it
    out_csv = args.out or paths.default_demonstrations_dir() / "demonstrations.csv"
    out_model = args.model or paths.default_demonstrations_dir() / "gmm.json"
    t0 = time.perf_counter()
    judged, model = demonstrate(objects=keys, placements=args.placements, candidates=args.candidates,
                                keep=args.keep, seed=args.seed, workers=args.workers, out_csv=out_csv,
                                out_model=out_model, config=config)
    n_stable = int(judged["stable"].sum())
    print(f"judged {len(judged)} candidate grasps in {time.perf_counter() - t0:.1f} s: {n_stable} stable, "
          f"{int(judged['held'].sum())} held")
    print(f"wrote {out_csv} and {out_model}")
    for d in (0.03, 0.045, 0.06, 0.075):
        pred = model.predict(d)
        theta = ", ".join(f"{m} {v:.2f}" for m, v in pred.theta_np_rad.items())
        print(f"  d = {d * 1000:.0f} mm -> alpha_r {pred.alpha_ref_rad:.3f} rad, {theta}")
    return 0
