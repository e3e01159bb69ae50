"""The operator's presentations of every catalog object, and which of them changed between two code versions.

    python docs/scripts/presentations.py record --seed 0 --trials 20 --out PATH.json
    python docs/scripts/presentations.py compare BEFORE.json AFTER.json

`record` resets a HandEnv for trials 0..N-1 of a collection seed (the evaluation trials' seeds, as `workbench
collect` derives them) and writes each presented pose (position m, orientation xyzw), the move the operator
needed (m, NaN: no presentation fitted) and whether the pinch is antipodal. No trial is run: only the hand's
kinematic preview. `compare` prints, per object, the trials whose presentation differs and the mean move.
Used for docs/holding.md ("The antipodal presentation").
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def record(seed: int, trials: int, out: str) -> None:
    from workbench.data.dataset import trial_seed
    from workbench.sim.env import HandEnv
    from workbench.objects.catalog import open_catalog

    res: dict[str, list] = {}
    with HandEnv() as env:
        for spec in open_catalog(None):
            rows = []
            for k in range(trials):
                _, info = env.reset(object_key=spec.key, seed=trial_seed(seed, spec.key, k), observe=False)
                pos, orn = info["presented_pose"]
                rows.append({"pose": [float(x) for x in pos] + [float(x) for x in orn],
                             "move_m": float(info["presentation_move_m"]),
                             **({"antipodal": bool(info["presentation_antipodal"])}
                                if "presentation_antipodal" in info else {})})
            res[spec.key] = rows
    with open(out, "w") as f:
        json.dump(res, f)
    print(f"wrote {out}")


def compare(before: str, after: str) -> None:
    a, b = (json.load(open(p)) for p in (before, after))
    total = n = 0
    print("| object | changed | trials | antipodal before -> after | mean move before -> after (mm) |")
    print("|---|---|---|---|---|")
    for key in b:
        ra, rb = a[key], b[key]
        n += len(rb)
        pa = np.nan_to_num(np.array([r["pose"] for r in ra]), nan=9.0)
        pb = np.nan_to_num(np.array([r["pose"] for r in rb]), nan=9.0)
        changed = np.flatnonzero(np.abs(pa - pb).max(axis=1) > 1e-12).tolist()
        total += len(changed)
        if changed:
            ma, mb = (np.nanmean([r["move_m"] for r in rs]) * 1000 for rs in (ra, rb))
            aa, ab = (str(sum(r["antipodal"] for r in rs)) if all("antipodal" in r for r in rs) else "n/a"
                      for rs in (ra, rb))
            print(f"| {key} | {len(changed)} | {', '.join(map(str, changed))} | {aa} -> {ab} | {ma:.1f} -> {mb:.1f} |")
    print(f"{total} of {n} presentations changed")
    short = {k: sum(not r.get("antipodal", False) for r in rs) for k, rs in b.items()}
    print("not antipodal after (no fitting antipodal presentation; the smallest fitting move instead): "
          + (", ".join(f"{k} {v}" for k, v in short.items() if v) or "none"))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--trials", type=int, default=20)
    r.add_argument("--out", required=True)
    c = sub.add_parser("compare")
    c.add_argument("before")
    c.add_argument("after")
    args = ap.parse_args(argv)
    if args.cmd == "record":
        record(args.seed, args.trials, args.out)
    else:
        compare(args.before, args.after)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
