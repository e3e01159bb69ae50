"""CPU time of the operator's presentation (`HandEnv.reset`: the placement draw and the kinematic search of
`HandEnv.clear_of_hand`), per object, over the first trials of a collection seed.

    python docs/scripts/presentation_cost.py [--objects tennis_ball,sponge,...] [--seed 0] [--trials 10]

Run it with another checkout first on PYTHONPATH to compare two versions of the search (docs/env.md).
"""

from __future__ import annotations

import argparse
import time

from workbench.dataset import trial_seed
from workbench.env import HandEnv

DEFAULT = "tennis_ball,tomato_soup_can,sponge,golf_ball,plush_toy,rubiks_cube,gelatin_box,stress_ball"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", default=DEFAULT)
    ap.add_argument("--seed", type=int, default=0, help="collection seed")
    ap.add_argument("--trials", type=int, default=10, help="trials per object")
    args = ap.parse_args(argv)
    print("| object | presentation (ms CPU, mean) |")
    print("|---|---|")
    with HandEnv() as env:
        for key in args.objects.split(","):
            start = time.process_time()
            for k in range(args.trials):
                env.reset(object_key=key, seed=trial_seed(args.seed, key, k), observe=False)
            print(f"| {key} | {1e3 * (time.process_time() - start) / args.trials:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
