"""`workbench trial`: run one exploratory trial (`workbench.protocol.trial.run_trial`) and print its summary.

With `--from DATASET --object KEY --condition C --trial N` it reopens trial N of a collected dataset
(`workbench.data.reopen`): re-simulated from the dataset's own settings and compared with its row (`matches_dataset`),
or, with `--replay`, played back from the dataset's stored series without stepping physics.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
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
    parser.add_argument("--seed", type=int, default=None, help="the trial's seed (default 0; not with --from)")
    parser.add_argument("--json", action="store_true",
                        help="print the result (status, features, timings) as JSON, and nothing else on stdout")
    parser.add_argument("--save", default=None, metavar="SERIES",
                        help="write the time series to this .parquet or .csv file")
    parser.add_argument("--gui", action="store_true", help="open PyBullet's own window (needs a display)")
    parser.add_argument("--from", dest="from_dataset", default=None, metavar="DATASET",
                        help="reopen a trial of this dataset (`workbench collect`'s .parquet): re-simulate it from "
                             "the dataset's own config, seed and catalog and say whether it matches its row "
                             "(`matches_dataset`: status and all 45 features exactly equal); exit status 0 if it does")
    parser.add_argument("--trial", type=int, default=None, metavar="N",
                        help="with --from: the trial, the value in the dataset's `trial` column")
    parser.add_argument("--replay", action="store_true",
                        help="with --from: play the trial back from the dataset's stored series (collected with "
                             "--series) without stepping physics")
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


def _save_series(save: Path | None, series: Any) -> None:
    from workbench.core.atomic import write_atomic, write_text_atomic

    if save is None:
        return
    save.parent.mkdir(parents=True, exist_ok=True)
    if save.suffix == ".csv":
        write_text_atomic(save, series.to_csv(index=False))
    else:
        write_atomic(save, lambda tmp: series.to_parquet(tmp, index=False))


def _check_from(args: argparse.Namespace) -> None:
    """Refuse the options that do not go with --from, or that need it."""
    if args.from_dataset is None:
        for given, name in ((args.trial is not None, "--trial N"), (args.replay, "--replay")):
            if given:
                raise ConfigError(f"{name} needs --from DATASET (the dataset whose trial to reopen)")
        return
    clashes = [name for given, name in ((args.seed is not None, "--seed"), (args.config is not None, "--config"),
                                        (args.gui, "--gui")) if given]
    if clashes:
        raise ConfigError(f"{' and '.join(clashes)} cannot be given with --from: a reopened trial takes its seed and "
                          "config from the dataset (its row and its manifest); leave them out")
    if args.trial is None:
        raise ConfigError("--from needs --trial N: the trial to reopen (the value in the dataset's `trial` column)")
    if args.replay and args.catalog is not None:
        raise ConfigError("--catalog cannot be given with --replay: a replay reads the stored series and simulates "
                          "nothing; leave it out")


def format_comparison(reopened: Any) -> list[str]:
    """What a reopened trial says about its dataset row, in a line or two."""
    tid = reopened.trial_id
    if reopened.replayed:
        return [f"  replayed from {tid.dataset.name}'s stored series ({len(reopened.result.series)} ticks, no physics "
                f"stepped): trial {tid.key}; the series {'agrees' if reopened.matches_dataset else 'disagrees'} "
                "with the row"]
    line = (f"  matches the dataset row ({tid.dataset.name}, trial {tid.key}): "
            f"{'yes' if reopened.matches_dataset else 'no'}")
    if reopened.row["status"] != reopened.result.status:
        line += f"; the row's status is {reopened.row['status']}"
    if reopened.largest_difference is not None:
        name, value = reopened.largest_difference
        line += f"; largest difference: {name} by {value:.6g}" if math.isfinite(value) else \
            f"; largest difference: {name} (NaN on one side)"
    return [line]


def run(args: argparse.Namespace) -> int:
    """Run `workbench trial`; prints the summary (or `--json`), writes `--save`.

    Returns:
        The exit status: without --from, 0 if the trial is ok; with --from, 0 if the reopened trial matches its row
        (a replay: its series agrees with its row), else 1.
    """
    save = Path(args.save) if args.save else None
    if save is not None and save.suffix not in (".parquet", ".csv"):
        raise ConfigError(f"--save {save}: expected a .parquet or .csv path")
    _check_from(args)
    if args.from_dataset is not None:
        return _run_from(args, save)
    from workbench.protocol.settings import trial_config
    from workbench.protocol.trial import run_trial

    result = run_trial(args.object, args.condition, 0 if args.seed is None else args.seed, config=trial_config(args),
                       record_series=save is not None, gui=args.gui)
    _save_series(save, result.series)
    if args.json:
        print(json.dumps(result.summary(), indent=1))
    else:
        print(format_summary(result))
        if save is not None:
            print(f"  time series ({len(result.series)} rows) written to {save}")
    return 0 if result.ok else 1


def _run_from(args: argparse.Namespace, save: Path | None) -> int:
    from workbench.data.reopen import replay, rerun
    from workbench.data.trial_id import TrialId

    tid = TrialId(Path(args.from_dataset), args.object, args.condition, args.trial)
    if args.replay:
        reopened = replay(tid)
    else:
        reopened = rerun(tid, catalog=args.catalog, record_series=save is not None)
    for notice in reopened.notices:
        print(f"workbench trial: notice: {notice}", file=sys.stderr)
    _save_series(save, reopened.result.series)
    if args.json:
        print(json.dumps(reopened.summary(), indent=1, allow_nan=False))
    else:
        print("\n".join([format_summary(reopened.result), *format_comparison(reopened)]))
        if save is not None:
            print(f"  time series ({len(reopened.result.series)} rows) written to {save}")
    return 0 if reopened.matches_dataset else 1
