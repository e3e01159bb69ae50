"""Save the results of a fixed set of trials, or compare them with a saved set, bit for bit.

A refactor or speed-up that must not change results is checked by running this before and after it:

    python docs/scripts/same_results.py save /tmp/before.pkl     # on the old code
    python docs/scripts/same_results.py compare /tmp/before.pkl  # on the new code: "identical", or what differs

28 trials: 7 objects (spheres, cans, foam, a box, a plush toy) x 2 conditions x seeds 0 and 1, with the time series
of every seed-0 trial (every recorded channel at every control tick). `--reuse` runs them all in one HandEnv.
"""

from __future__ import annotations

import argparse
import pickle
import sys

KEYS = ("tennis_ball", "tomato_soup_can", "sponge", "golf_ball", "plush_toy", "rubiks_cube", "potted_meat_can")
FIELDS = ("status", "message", "features", "extras", "phase_end_s", "placement", "sim_time_s")


def results(reuse: bool) -> dict:
    from workbench.protocol.trial import run_trial

    kwargs = {}
    if reuse:
        from workbench.sim.env import HandEnv

        kwargs["env"] = HandEnv()
    out = {}
    for key in KEYS:
        for condition in ("stabilized", "benchmark"):
            for seed in (0, 1):
                r = run_trial(key, condition, seed, record_series=seed == 0, **kwargs)
                out[key, condition, seed] = {**{f: getattr(r, f) for f in FIELDS}, "series": r.series}
    return out


def differences(a: dict, b: dict) -> list[str]:
    out = []
    for trial, x in a.items():
        y = b.get(trial)
        if y is None:
            out.append(f"{trial}: missing")
            continue
        out += [f"{trial}: {f}" for f in FIELDS if x[f] != y[f]]
        if x["series"] is not None and not x["series"].equals(y["series"]):
            out.append(f"{trial}: series")
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("save", "compare"))
    parser.add_argument("path")
    parser.add_argument("--reuse", action="store_true", help="run every trial in one HandEnv")
    args = parser.parse_args()
    now = results(args.reuse)
    if args.action == "save":
        with open(args.path, "wb") as fh:
            pickle.dump(now, fh)
        print(f"{len(now)} trials saved to {args.path}")
        return 0
    with open(args.path, "rb") as fh:
        diff = differences(pickle.load(fh), now)
    print("identical" if not diff else "\n".join(diff))
    return 0 if not diff else 1


if __name__ == "__main__":
    sys.exit(main())
