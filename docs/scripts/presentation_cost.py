"""CPU time of the operator's presentation (`HandEnv.reset`: the placement draw and the kinematic search of
`HandEnv.clear_of_hand`), per object, over the first trials of a collection seed, with the PyBullet calls it
makes (closest-point queries, joint resets) per presentation.

    python docs/scripts/presentation_cost.py [--objects tennis_ball,sponge,...] [--seed 0] [--trials 10]

Run it with another checkout first on PYTHONPATH to compare two versions of the search (docs/env.md).
"""

from __future__ import annotations

import argparse
import collections
import functools
import time

from workbench.core.bullet import pybullet as p
from workbench.data.dataset import trial_seed
from workbench.sim.env import HandEnv

COUNTED = ("getClosestPoints", "resetJointState")


def count_calls() -> collections.Counter:
    """Wrap the counted PyBullet functions (every module calls them through the one pybullet module)."""
    counts: collections.Counter = collections.Counter()
    for name in COUNTED:
        original = getattr(p, name)

        @functools.wraps(original)
        def wrapper(*a, _original=original, _name=name, **k):
            counts[_name] += 1
            return _original(*a, **k)
        setattr(p, name, wrapper)
    return counts

DEFAULT = "tennis_ball,tomato_soup_can,sponge,golf_ball,plush_toy,rubiks_cube,gelatin_box,stress_ball"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", default=DEFAULT)
    ap.add_argument("--seed", type=int, default=0, help="collection seed")
    ap.add_argument("--trials", type=int, default=10, help="trials per object")
    args = ap.parse_args(argv)
    counts = count_calls()
    print("| object | presentation (ms CPU, mean) | closest-point queries | joint resets |")
    print("|---|---|---|---|")
    total: collections.Counter = collections.Counter()
    with HandEnv() as env:
        for key in args.objects.split(","):
            counts.clear()
            start = time.process_time()
            for k in range(args.trials):
                env.reset(object_key=key, seed=trial_seed(args.seed, key, k), observe=False)
            cpu = time.process_time() - start
            total.update(counts)
            total["cpu"] += cpu
            print(f"| {key} | {1e3 * cpu / args.trials:.1f} | {counts['getClosestPoints'] / args.trials:.0f} | "
                  f"{counts['resetJointState'] / args.trials:.0f} |")
    n = args.trials * len(args.objects.split(","))
    print(f"| all | {1e3 * total['cpu'] / n:.1f} | {total['getClosestPoints'] / n:.0f} | "
          f"{total['resetJointState'] / n:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
