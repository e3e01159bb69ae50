"""`workbench bench`: speed figures, printed (never asserted in tests).

- physics: simulated seconds per wall second of the hand holding an object (one process);
- tactile model: wall time of one fingertip read (contacts, object pose, the SDF at the cover's sample points,
  blur -> 12 taxel counts with imperfections);
- trial: wall time of one default trial, its CPU time (less sensitive to other load on the machine), and the share
  of it spent outside `stepSimulation`;
- bare-stepping floor: the same episode's stepSimulation calls with its recorded commands replayed
  (`HandEnv.replay`), beside the full trial, and their ratio;
- throughput: trials per second with one worker and with all workers, and the projected collection time of the
  default `workbench reproduce` (30 objects x 20 trials x 2 conditions), and the part of it that is the floor's
  stepSimulation alone (what no code outside the solver can take away at this physics step);
- evaluation: wall time of the whole evaluation of a paper-sized dataset (the given `--dataset`, else
  `./reproduce/dataset.parquet` of the current directory if it exists, else a paper-sized table resampled from
  the bench's own trials).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from workbench.core import paths

BENCH_OBJECTS = ("tennis_ball", "tomato_soup_can", "sponge", "golf_ball", "plush_toy", "rubiks_cube")


def bench_physics(seconds: float = 4.0, *, object_key: str = "tennis_ball") -> dict:
    """Hold an object (the tennis ball) through a benchmark trial's stabilize phase, then time free physics steps
    and fingertip reads."""
    from workbench.sim.env import HandEnv
    from workbench.protocol.trial import ScriptedProtocol

    with HandEnv() as env:
        ScriptedProtocol(env, "benchmark", stop_after="stabilize").run(object_key, 0)
        w = env.world
        n = int(seconds / w.config.physics.time_step_s)
        t0 = time.perf_counter()
        w.step(n)
        wall = time.perf_counter() - t0
        ft = w.fingertips["thumb"]
        rng = env.noise_rng["thumb"]  # with the trial's Generator: imperfections and noise included
        reps = 2000
        t1, c1 = time.perf_counter(), time.process_time()
        for _ in range(reps):
            ft.read(w.object_body, rng)
        tactile_s = (time.perf_counter() - t1) / reps
        tactile_cpu_s = (time.process_time() - c1) / reps  # CPU time: less sensitive to a shared machine's load
        control_period = env.dt_ctrl_s
        return {"sim_per_wall": seconds / wall, "steps_per_s": n / wall, "tactile_read_us": tactile_s * 1e6,
                "tactile_read_cpu_us": tactile_cpu_s * 1e6,
                "tactile_per_physics_step_us": 2 * tactile_s * 1e6 * w.config.physics.time_step_s / control_period}


def bench_trials(n_per_object: int = 2) -> tuple[dict, list]:
    """Default trials in one reused environment, each followed by its bare-stepping floor: the same episode
    reset again and its recorded commands replayed (`HandEnv.replay`: the same stepSimulation calls, the motor
    model before each, the foam's stiffness update per tick; no sensing, no control). A replay that does not end
    where the trial did (the object's position, bit for bit) is counted in `replay_mismatches`."""
    from workbench.sim.env import HandEnv
    from workbench.protocol.trial import run_trial

    results, cpu, floors, floor_steps, mismatches = [], [], [], [], 0
    t0 = time.perf_counter()
    trial_wall = 0.0
    with HandEnv() as env:
        for key in BENCH_OBJECTS:
            for cond in ("stabilized", "benchmark"):
                for seed in range(n_per_object):
                    env.command_log = []
                    c0, w0 = time.process_time(), time.perf_counter()
                    results.append(run_trial(key, cond, seed, env=env))
                    cpu.append(time.process_time() - c0)
                    trial_wall += time.perf_counter() - w0
                    log, env.command_log = env.command_log, None
                    end = env.object_position_m()
                    env.reset(object_key=key, seed=seed, observe=False)
                    step0, f0 = env.world.step_wall_s, time.perf_counter()
                    env.replay(log)
                    floors.append(time.perf_counter() - f0)
                    floor_steps.append(env.world.step_wall_s - step0)
                    mismatches += int(not np.array_equal(end, env.object_position_m()))
    wall = time.perf_counter() - t0
    walls = np.array([r.wall_time_s for r in results])
    outside = np.array([1 - r.step_time_s / r.wall_time_s for r in results])
    sims = np.array([r.sim_time_s for r in results])
    return {"n": len(results), "trial_wall_mean_s": float(walls.mean()), "trial_wall_max_s": float(walls.max()),
            "trial_cpu_mean_s": float(np.mean(cpu)),
            "trial_sim_mean_s": float(sims.mean()), "outside_step_share": float(outside.mean()),
            "floor_mean_s": float(np.mean(floors)), "floor_step_share": float(np.sum(floor_steps) / np.sum(floors)),
            "trial_over_floor": float(walls.sum() / np.sum(floors)), "replay_mismatches": mismatches,
            "trials_per_s_1": len(results) / trial_wall, "bench_wall_s": wall,
            "ok_share": float(np.mean([r.ok for r in results]))}, results


def bench_parallel(workers: int, n_trials: int) -> float:
    from workbench.data.dataset import collect

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        collect(objects=",".join(BENCH_OBJECTS), trials=max(1, n_trials // (2 * len(BENCH_OBJECTS))),
                conditions=["stabilized", "benchmark"], out=Path(tmp) / "b.parquet", workers=workers,
                progress=False, seed=123)
        wall = time.perf_counter() - t0
    return 2 * len(BENCH_OBJECTS) * max(1, n_trials // (2 * len(BENCH_OBJECTS))) / wall


def _evaluation_table(dataset: Path | None, results: list) -> tuple[pd.DataFrame, str]:
    from workbench.data.dataset import read_dataset
    from workbench.objects.catalog import load_catalog

    if dataset is None and (paths.default_reproduce_dir() / "dataset.parquet").exists():
        dataset = paths.default_reproduce_dir() / "dataset.parquet"
    if dataset is not None:
        return read_dataset(dataset), str(dataset)
    # A paper-sized table (30 objects x 20 trials x 2 conditions) resampled from the bench's own ok trials,
    # with per-object offsets so classes differ: the evaluation's cost depends on the table's size only.
    rng = np.random.default_rng(0)
    ok = [r for r in results if r.ok]
    base = np.array([r.feature_vector() for r in ok])
    catalog = load_catalog()
    rows = []
    from workbench.protocol.features import FEATURE_COLUMNS
    for k, spec in enumerate(catalog):
        offset = rng.normal(0, base.std(axis=0) + 1e-3)
        for cond in ("stabilized", "benchmark"):
            for t in range(20):
                x = base[rng.integers(len(base))] + offset + rng.normal(0, 0.3 * (base.std(axis=0) + 1e-3))
                rows.append({"object": spec.key, "source": spec.source, "condition": cond, "trial": t, "seed": t,
                             "status": "ok", **dict(zip(FEATURE_COLUMNS, x))})
    return pd.DataFrame(rows), "a paper-sized table resampled from the bench's trials"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--dataset", type=Path, default=None, help="dataset to time the evaluation on")
    parser.add_argument("--skip-evaluation", action="store_true")


def run(args: argparse.Namespace) -> int:
    from workbench.learning.experiments import evaluate

    print("tactile workbench bench (wall times on this machine)")
    ph = bench_physics()
    print(f"physics: {ph['sim_per_wall']:.1f} simulated s per wall s ({ph['steps_per_s']:.0f} steps/s), "
          f"hand + tennis ball held in a pinch, one process")
    print(f"tactile model: {ph['tactile_read_us']:.0f} us per fingertip read ({ph['tactile_read_cpu_us']:.0f} us CPU); "
          f"{ph['tactile_per_physics_step_us']:.1f} us per physics step (thumb + middle read once per 20 ms control "
          f"period)")
    tr, results = bench_trials()
    print(f"trial: {tr['trial_wall_mean_s']:.2f} s wall on average (max {tr['trial_wall_max_s']:.2f} s) for "
          f"{tr['trial_sim_mean_s']:.1f} s simulated, over {tr['n']} trials of {len(BENCH_OBJECTS)} objects x 2 "
          f"conditions; {100 * tr['outside_step_share']:.0f} % of a trial's wall time outside stepSimulation; "
          f"{100 * tr['ok_share']:.0f} % ok; {tr['trial_cpu_mean_s']:.2f} s CPU per trial (the figure to compare on a "
          f"shared machine)")
    print(f"bare-stepping floor: {tr['floor_mean_s']:.2f} s wall per trial for the same stepSimulation calls with "
          f"the recorded commands replayed ({100 * tr['floor_step_share']:.0f} % of it inside stepSimulation, the "
          f"rest the motor model and the foam update); full trial / floor = {tr['trial_over_floor']:.2f}; "
          f"{tr['replay_mismatches']} of {tr['n']} replays did not end bit-identical to their trial")
    rate1 = tr["trials_per_s_1"]
    rate_n = bench_parallel(args.workers, 4 * args.workers * len(BENCH_OBJECTS)) if args.workers > 1 else rate1
    print(f"throughput: {rate1:.2f} trials/s with 1 worker, {rate_n:.2f} trials/s with {args.workers} workers")
    # what no code outside the solver can take away: the floor's stepSimulation time, on every worker at once
    stepping_s = tr["floor_mean_s"] * tr["floor_step_share"]
    print(f"default reproduce collection (1200 trials): {1200 / rate_n / 60:.1f} min projected, of which at least "
          f"{1200 * stepping_s / args.workers / 60:.1f} min is stepSimulation ({stepping_s:.2f} s per trial on "
          f"{args.workers} workers)")
    if not args.skip_evaluation:
        df, what = _evaluation_table(args.dataset, results)
        t0 = time.perf_counter()
        evaluate(df, seed=0, curve_repeats=10, n_jobs=args.workers)
        print(f"evaluation: {time.perf_counter() - t0:.1f} s for the whole evaluation (Tables I and II, comparison,"
              f" curve with 10 repeats) of {len(df)} rows ({what})")
    return 0
