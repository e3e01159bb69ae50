"""`workbench trial`: run one exploratory trial (`workbench.protocol.trial.run_trial`) and print its summary."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from workbench.core.errors import ConfigError

__all__ = ["configure", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of `workbench trial`."""
    from workbench.commands.arguments import add_catalog_argument
    from workbench.protocol.settings import add_config_argument

    parser.add_argument("--object", required=True, help="catalog key (see `workbench objects`)")
    parser.add_argument("--condition", default="stabilized", help="stabilized or benchmark")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print the result (status, features, timings) as JSON")
    parser.add_argument("--save", default=None, help="write the time series to this .parquet or .csv file")
    parser.add_argument("--gui", action="store_true", help="open PyBullet's own window (needs a display)")
    add_catalog_argument(parser)
    add_config_argument(parser)


def format_summary(r: Any) -> str:
    """A `TrialResult` in a few lines: status, timings, phase ends, the object position, the features."""
    lines = [f"{r.object_key} ({r.condition}, seed {r.seed}): {r.status}" + (f" - {r.message}" if r.message else ""),
             f"  {r.sim_time_s:.2f} s simulated in {r.wall_time_s:.2f} s wall "
             f"({100 * (1 - r.step_time_s / max(r.wall_time_s, 1e-9)):.0f} % outside stepSimulation)",
             "  phases end at: " + ", ".join(f"{k} {v:.2f} s" for k, v in r.phase_end_s.items())]
    x = r.extras
    if "alpha_contact_rad" in x:
        lines.append(f"  alpha_o: {x['alpha_contact_rad']:.3f} rad at contact -> target "
                     f"{x.get('alpha_target_rad', math.nan):.3f} -> {x.get('alpha_stabilized_rad', math.nan):.3f} "
                     f"stabilized; d = {1000 * x['d_contact_m']:.1f} mm")
    if r.ok:
        f = r.feature_vector()
        lines.append("  Theta_grasp_init (deg): " + " ".join(f"{v:.1f}" for v in f[0:6]))
        lines.append("  Theta_grasp_fin  (deg): " + " ".join(f"{v:.1f}" for v in f[6:12]))
        lines.append("  Theta_wrap       (deg): " + " ".join(f"{v:.1f}" for v in f[12:21]))
        lines.append("  tau thumb   (counts): " + " ".join(f"{v:.0f}" for v in f[21:33]))
        lines.append("  tau middle  (counts): " + " ".join(f"{v:.0f}" for v in f[33:45]))
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Run `workbench trial`; prints the summary (or `--json`), writes `--save`; exit status 0 if the trial is ok."""
    from workbench.core.atomic import write_atomic, write_text_atomic
    from workbench.protocol.settings import trial_config
    from workbench.protocol.trial import run_trial

    save = Path(args.save) if args.save else None
    if save is not None and save.suffix not in (".parquet", ".csv"):
        raise ConfigError(f"--save {save}: expected a .parquet or .csv path")
    result = run_trial(args.object, args.condition, args.seed, config=trial_config(args),
                       record_series=save is not None, gui=args.gui)
    if save is not None:
        save.parent.mkdir(parents=True, exist_ok=True)
        if save.suffix == ".csv":
            write_text_atomic(save, result.series.to_csv(index=False))
        else:
            write_atomic(save, lambda tmp: result.series.to_parquet(tmp, index=False))
    if args.json:
        print(json.dumps(result.summary(), indent=1))
    else:
        print(format_summary(result))
        if save is not None:
            print(f"  time series ({len(result.series)} rows) written to {save}")
    return 0 if result.ok else 1
