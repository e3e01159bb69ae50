"""One exploratory trial: grasp, stabilize, squeeze and wrap a tennis ball, then print what the hand felt.

Shows `run_trial`, the trial's status and features, and its time series (one row per 20 ms control tick).
Run: python examples/01_single_trial.py [OBJECT] [CONDITION] [SEED]
"""

import sys

from workbench.protocol.features import FEATURE_SETS
from workbench.protocol.trial import run_trial


def main(argv: list[str]) -> int:
    key = argv[0] if argv else "tennis_ball"
    condition = argv[1] if len(argv) > 1 else "stabilized"
    seed = int(argv[2]) if len(argv) > 2 else 0
    result = run_trial(key, condition, seed, record_series=True)
    print(f"{key} ({condition}, seed {seed}): {result.status} {result.message}")
    print(f"simulated {result.sim_time_s:.1f} s in {result.wall_time_s:.2f} s wall")
    if result.ok:
        for name in ("theta_grasp_init", "tau"):
            values = " ".join(f"{result.features[c]:.0f}" for c in FEATURE_SETS[name])
            print(f"{name}: {values}")
    s = result.series
    squeeze = s[s.phase == "squeeze"]
    print(f"grip during the squeeze: {squeeze.grip_n.mean():.2f} N (set-point {squeeze.grip_ref_n.iloc[-1]:.1f} N)")
    return 0 if result.ok else 1


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
