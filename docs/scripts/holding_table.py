"""Per-object ok counts and the stabilizer's repeatability, from datasets written by `workbench collect`.

    python docs/scripts/holding_table.py AFTER.parquet [--before BEFORE.parquet ...]

For each object and condition: trials ok / trials run (before -> after when --before is given, on the trials that
both hold: same object, condition and trial index), and the spread
ratio benchmark / stabilized over the ok trials of the final alpha_o (`x_alpha_stabilized_rad`, std) and of
Theta_grasp_init (the root of the summed variances of its 6 channels). Used for the figures in docs/holding.md.
"""

from __future__ import annotations

import argparse

import numpy as np
import pandas as pd

from workbench.protocol.features import THETA_GRASP_INIT


def _read(paths: list[str]) -> pd.DataFrame:
    return pd.concat([pd.read_parquet(p) for p in paths], ignore_index=True)


def _counts(frame: pd.DataFrame) -> pd.DataFrame:
    ok = frame.assign(ok=frame.status == "ok").groupby(["object", "condition"]).ok.agg(["sum", "count"])
    return ok.unstack("condition")


def _spread(frame: pd.DataFrame) -> pd.DataFrame:
    ok = frame[frame.status == "ok"]
    rows = {}
    for obj, g in ok.groupby("object"):
        s, b = g[g.condition == "stabilized"], g[g.condition == "benchmark"]
        if len(s) < 2 or len(b) < 2:
            rows[obj] = (np.nan, np.nan)
            continue
        alpha = b.x_alpha_stabilized_rad.std() / s.x_alpha_stabilized_rad.std()
        theta = np.sqrt(b[list(THETA_GRASP_INIT)].var().sum()) / np.sqrt(s[list(THETA_GRASP_INIT)].var().sum())
        rows[obj] = (alpha, theta)
    return pd.DataFrame.from_dict(rows, orient="index", columns=["alpha_ratio", "theta_init_ratio"])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("after", nargs="+")
    ap.add_argument("--before", nargs="+", default=None)
    args = ap.parse_args(argv)
    after = _read(args.after)
    ca, sp = _counts(after), _spread(after)
    cb = None
    if args.before:  # the same trials only: (object, condition, trial index) present in both
        before = _read(args.before)
        keys = ["object", "condition", "trial"]
        before = before.merge(after[keys].drop_duplicates(), on=keys)
        after = after.merge(before[keys].drop_duplicates(), on=keys)
        ca, sp, cb = _counts(after), _spread(after), _counts(before)
    print("| object | stabilized ok | benchmark ok | alpha_o spread bench/stab | Theta_grasp_init spread bench/stab |")
    print("|---|---|---|---|---|")
    for obj in ca.index:
        cells = []
        for cond in ("stabilized", "benchmark"):
            a = f"{int(ca.loc[obj, ('sum', cond)])}/{int(ca.loc[obj, ('count', cond)])}"
            if cb is not None and obj in cb.index:
                a = f"{int(cb.loc[obj, ('sum', cond)])}/{int(cb.loc[obj, ('count', cond)])} -> {a}"
            cells.append(a)
        print(f"| {obj} | {cells[0]} | {cells[1]} | {sp.loc[obj, 'alpha_ratio']:.2f} | "
              f"{sp.loc[obj, 'theta_init_ratio']:.2f} |")
    for cond in ("stabilized", "benchmark"):
        n_ok, n = ca[("sum", cond)].sum(), ca[("count", cond)].sum()
        was = ""
        if cb is not None:
            b_ok, b_n = cb[("sum", cond)].sum(), cb[("count", cond)].sum()
            was = f" (before: {b_ok}/{b_n}, {100 * b_ok / b_n:.1f} %)"
        print(f"{cond}: {n_ok}/{n} ok ({100 * n_ok / n:.1f} %){was}")
    if args.before:  # the final alpha_o's spread itself, on objects with >= 4 ok trials before and after
        for cond in ("stabilized", "benchmark"):
            std = {}
            for tag, frame in (("before", before), ("after", after)):
                ok = frame[(frame.status == "ok") & (frame.condition == cond)]
                g = ok.groupby("object").x_alpha_stabilized_rad
                std[tag] = g.std()[g.count() >= 4]
            both = std["before"].index.intersection(std["after"].index)
            print(f"{cond}: median std of the final alpha_o over {len(both)} objects with >= 4 ok trials: "
                  f"{std['before'][both].median():.3f} -> {std['after'][both].median():.3f} rad")
    print(f"spread ratio > 1: alpha_o {int((sp.alpha_ratio > 1).sum())}/{len(sp)}, "
          f"Theta_grasp_init {int((sp.theta_init_ratio > 1).sum())}/{len(sp)} objects")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
