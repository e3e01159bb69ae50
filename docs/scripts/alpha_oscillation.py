"""How much the object position alpha_o swings while the grip is squeezed: one stabilized trial per object.

    python docs/scripts/alpha_oscillation.py [--seed 0] [--condition stabilized] [--objects K,K] [--config FILE.toml]

Prints, per object, the trial's status and the peak-to-peak swing of alpha_o (deg) over the squeeze phase (the
recorded series, one row per 20 ms control tick), largest first, then the median over the objects. A steady
object-position loop holds alpha_o within a few degrees; a swing of tens of degrees is the loop oscillating
(docs/method.md, "Known problem: the object-position loop oscillates").
"""

from __future__ import annotations

import argparse

import numpy as np

from workbench.protocol import settings
from workbench.objects.catalog import load_catalog
from workbench.protocol.trial import TrialConfig, run_trial


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--condition", default="stabilized")
    parser.add_argument("--objects", default=None, help="comma-separated keys (default: every object)")
    parser.add_argument("--config", default=None, help="trial settings (any subset of `workbench config`)")
    args = parser.parse_args(argv)
    config = settings.load(args.config, TrialConfig) if args.config else TrialConfig()
    specs = load_catalog().select(args.objects) if args.objects else list(load_catalog())
    rows = []
    for spec in specs:
        r = run_trial(spec.key, args.condition, args.seed, record_series=True, config=config)
        squeeze = r.series[r.series["phase"] == "squeeze"]["alpha_rad"].to_numpy()
        swing = float(np.degrees(np.ptp(squeeze))) if len(squeeze) else float("nan")
        rows.append((swing, spec.key, spec.softness, r.status))
    rows.sort(key=lambda row: -row[0] if np.isfinite(row[0]) else 0.0)
    for swing, key, softness, status in rows:
        print(f"{key:18s} {softness:9s} {status:9s} alpha_o swing in squeeze {swing:5.1f} deg")
    swings = [row[0] for row in rows if np.isfinite(row[0])]
    if swings:
        print(f"median over {len(swings)} objects with a squeeze phase: {np.median(swings):.1f} deg")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
