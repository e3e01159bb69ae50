"""How far the ring+little motor leads the finger it no longer moves, over the wrap, per trial.

    workbench collect --objects gelatin_box --conditions benchmark --trials 20 --seed 0 --series --out X.parquet
    python docs/scripts/wrap_lead.py X_series.parquet [--object gelatin_box]

One motor drives the ring and the little finger through elastic tendons (urdf/README.md). When one of them is
blocked by the object and the other still closes, the motor goes on and its lead over the blocked finger's
reading (motor angle minus the most closed joint's encoder over its 1/3 ratio) loads that finger's tendons
with k * lead / 3 per joint (k = 3 N m/rad). Printed per trial: the largest lead over the wrap (rad, motor
angle), the tendon torque per joint it implies (N m), and the trial's status from the dataset beside the series.
Used for docs/holding.md ("What still fails").
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

TENDON_K_N_M_PER_RAD = 3.0  # workbench.sim.hand.TendonConfig's default
RATIO = 1.0 / 3.0  # ring_1..3 and little_1..3 per motor radian


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("series")
    ap.add_argument("--object", default="gelatin_box")
    args = ap.parse_args(argv)
    s = pd.read_parquet(args.series)
    s = s[(s["object"] == args.object) & (s["phase"] == "wrap")]
    rows = pd.read_parquet(Path(args.series.replace("_series", "")))
    status = {(r.condition, r.trial): r.status for r in rows.itertuples()}
    print("| condition | trial | status | largest lead (rad) | tendon torque per joint (N m) |")
    print("|---|---|---|---|---|")
    for (condition, trial), x in s.groupby(["condition", "trial"]):
        reading = {f: np.radians(x[[f"enc_{f}_{j}_deg" for j in (1, 2, 3)]].to_numpy()).max(axis=1) / RATIO
                   for f in ("ring", "little")}
        lead = float((x["motor_ring_little_rad"].to_numpy() - np.minimum(reading["ring"], reading["little"])).max())
        print(f"| {condition} | {trial} | {status.get((condition, trial), '?')} | {lead:.3f} | "
              f"{TENDON_K_N_M_PER_RAD * lead * RATIO:.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
