"""Relay autotuning of the object-position loop (Astrom and Hagglund 1984): Ku and Tu per object, and the gains.

    python docs/scripts/relay_autotune.py [--relay-n 1.5] [--seed 0] [--objects K,K] [--config FILE.toml]

The object-position controller is replaced by a relay, u = +h when alpha_o is below its reference and -h above
(h = --relay-n, newtons of force split), in one stabilized trial per object. In the squeeze, after the grip ramp
(0.8 s), the loop settles into a limit cycle of amplitude a (half the peak-to-peak alpha_o) and period Tu (median
interval between upward zero crossings of the error); the describing function of the relay gives the ultimate
gain Ku = 4 h / (pi a). Prints both per object, their spread over the objects, and the Tyreus-Luyben PID gains
(Kp = Ku / 2.2, Ti = 2.2 Tu, Td = Tu / 6.3) on the 10th percentile of Ku and the median Tu, the design of
`workbench.protocol.controllers.GripControllerConfig`. The relay must exceed the force-estimate mismatch between the two
fingertips, or the object drifts to a joint limit instead of cycling (h = 0.4 N does, on the tennis ball).
"""

from __future__ import annotations

import argparse

import numpy as np

import workbench.protocol.trial
from workbench.protocol import settings
from workbench.protocol.controllers import GripController, split_setpoints
from workbench.objects.catalog import load_catalog
from workbench.protocol.trial import TrialConfig, run_trial


def relay_controller(h_n: float) -> type:
    class RelayGripController(GripController):
        """u = +-h by the sign of the alpha_o error: the relay experiment's controller."""

        def step(self, alpha_ref_rad, alpha_rad, grip_n, dt_s):
            u = h_n if alpha_ref_rad > alpha_rad else -h_n
            return split_setpoints(grip_n, u, self.config.min_force_n)

    return RelayGripController


def limit_cycle(series, h_n: float, settle_s: float = 0.8) -> tuple[float, float] | None:
    """(Ku in N/rad, Tu in s) from a trial's recorded squeeze, or None without a limit cycle."""
    sq = series[series["phase"] == "squeeze"]
    t = sq["t_s"].to_numpy()
    if len(t) == 0:
        return None
    keep = t > t[0] + settle_s
    alpha = sq["alpha_rad"].to_numpy()[keep]
    error = sq["alpha_ref_rad"].to_numpy()[keep] - alpha
    up = t[keep][1:][np.diff(np.sign(error)) > 0]
    if len(up) < 3 or np.ptp(alpha) <= 0:
        return None
    return 4.0 * h_n / (np.pi * np.ptp(alpha) / 2.0), float(np.median(np.diff(up)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--relay-n", type=float, default=1.5, help="relay amplitude h (N of force split)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--objects", default=None, help="comma-separated keys (default: every object)")
    parser.add_argument("--config", default=None, help="trial settings (any subset of `workbench config`)")
    args = parser.parse_args(argv)
    config = settings.load(args.config, TrialConfig) if args.config else TrialConfig()
    specs = load_catalog().select(args.objects) if args.objects else list(load_catalog())
    workbench.protocol.trial.GripController = relay_controller(args.relay_n)
    ku, tu = [], []
    for spec in specs:
        r = run_trial(spec.key, "stabilized", args.seed, record_series=True, config=config)
        cycle = limit_cycle(r.series, args.relay_n)
        if cycle is None:
            print(f"{spec.key:18s} {r.status:9s} no limit cycle in the squeeze")
            continue
        ku.append(cycle[0])
        tu.append(cycle[1])
        print(f"{spec.key:18s} {r.status:9s} Ku {cycle[0]:6.1f} N/rad  Tu {cycle[1]:5.3f} s")
    if not ku:
        print("no object gave a limit cycle")
        return 1
    k10, t50 = float(np.percentile(ku, 10)), float(np.median(tu))
    print(f"Ku over {len(ku)} objects: min {min(ku):.1f}, 10th percentile {k10:.1f}, median {np.median(ku):.1f}, "
          f"max {max(ku):.1f} N/rad; Tu: min {min(tu):.3f}, median {t50:.3f}, max {max(tu):.3f} s")
    kp, ti, td = k10 / 2.2, 2.2 * t50, t50 / 6.3
    print(f"Tyreus-Luyben on the 10th percentile Ku and the median Tu: kp {kp:.1f} N/rad, "
          f"ki {kp / ti:.1f} N/(rad s), kd {kp * td:.2f} N s/rad")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
