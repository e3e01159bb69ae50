"""Trial-level speed: the physics and a fingertip read in a held pinch, whole trials beside their bare-stepping
floor, and a collection's throughput with one worker and on worker processes."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Sequence

import numpy as np

#: The bench's objects: spheres, a can, foam, a plush toy and a box.
BENCH_OBJECTS = ("tennis_ball", "tomato_soup_can", "sponge", "golf_ball", "plush_toy", "rubiks_cube")
CONDITIONS = ("stabilized", "benchmark")


def bench_physics(seconds: float = 4.0, *, object_key: str = "tennis_ball", reads: int = 2000) -> dict:
    """Hold an object through a benchmark trial's stabilize phase, then time free physics steps and fingertip
    reads.

    Args:
        seconds: simulated time of free physics steps (s).
        object_key: the object held.
        reads: reads of the thumb's fingertip, with the trial's noise Generator (imperfections and noise included).

    Returns:
        sim_per_wall (simulated s per wall s), steps_per_s, tactile_read_us and tactile_read_cpu_us (one read,
        wall and CPU time), tactile_per_physics_step_us (thumb and middle read once per control period, per
        physics step).
    """
    from workbench.protocol.trial import ScriptedProtocol
    from workbench.sim.env import HandEnv

    with HandEnv() as env:
        ScriptedProtocol(env, "benchmark", stop_after="stabilize").run(object_key, 0)
        w = env.world
        n = max(1, int(seconds / w.config.physics.time_step_s))
        t0 = time.perf_counter()
        w.step(n)
        wall = time.perf_counter() - t0
        ft = w.fingertips["thumb"]
        rng = env.noise_rng["thumb"]
        t1, c1 = time.perf_counter(), time.process_time()
        for _ in range(reads):
            ft.read(w.object_body, rng)
        tactile_s = (time.perf_counter() - t1) / reads
        tactile_cpu_s = (time.process_time() - c1) / reads  # CPU time: less sensitive to a shared machine's load
        control_period = env.dt_ctrl_s
        return {"sim_per_wall": n * w.config.physics.time_step_s / wall, "steps_per_s": n / wall,
                "tactile_read_us": tactile_s * 1e6, "tactile_read_cpu_us": tactile_cpu_s * 1e6,
                "tactile_per_physics_step_us": 2 * tactile_s * 1e6 * w.config.physics.time_step_s / control_period}


def bench_trials(n_per_object: int = 2, *, objects: Sequence[str] = BENCH_OBJECTS) -> tuple[dict, list]:
    """Default trials in one reused environment, each followed by its bare-stepping floor: the same episode
    reset again and its recorded commands replayed (`HandEnv.replay`: the same stepSimulation calls, the motor
    model before each, the foam's stiffness update per tick; no sensing, no control). A replay that does not end
    where the trial did (the object's position, bit for bit) is counted in `replay_mismatches`.

    Returns:
        (figures, results): the figures (wall, CPU and simulated seconds per trial, shares, the floor) and the
        `TrialResult`s, seeds 0..n_per_object-1 of every object in both conditions.
    """
    from workbench.protocol.trial import run_trial
    from workbench.sim.env import HandEnv

    results, cpu, floors, floor_steps, mismatches = [], [], [], [], 0
    t0 = time.perf_counter()
    trial_wall = 0.0
    with HandEnv() as env:
        for key in objects:
            for cond in CONDITIONS:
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
    return {"n": len(results), "n_objects": len(objects), "trial_wall_mean_s": float(walls.mean()),
            "trial_wall_max_s": float(walls.max()), "trial_cpu_mean_s": float(np.mean(cpu)),
            "trial_sim_mean_s": float(sims.mean()), "outside_step_share": float(outside.mean()),
            "floor_mean_s": float(np.mean(floors)), "floor_step_share": float(np.sum(floor_steps) / np.sum(floors)),
            "trial_over_floor": float(walls.sum() / np.sum(floors)), "replay_mismatches": mismatches,
            "trials_per_s_1": len(results) / trial_wall, "bench_wall_s": wall,
            "ok_share": float(np.mean([r.ok for r in results]))}, results


def bench_scaling(workers: int, trials_per_object: int, *, objects: Sequence[str] = BENCH_OBJECTS) -> dict:
    """The same `collect` (seed 123, both conditions) with one worker (in process) and with `workers` processes,
    each timed from the call to the written dataset: the spawned workers' start-up and the results' travel are in
    the N-worker figure, as they are in a real collection.

    Args:
        workers: worker processes of the parallel collection (>= 1; 1 gives efficiency 1 by definition, measured
            once).
        trials_per_object: trials per object and condition of each collection (>= 1).
        objects: the objects collected.

    Returns:
        n_trials (per collection), trials_per_s_1, trials_per_s_n, workers, and efficiency:
        trials_per_s_n / (workers * trials_per_s_1).
    """
    rate1 = _collect_rate(1, trials_per_object, objects)
    rate_n = _collect_rate(workers, trials_per_object, objects) if workers > 1 else rate1
    return {"n_trials": len(CONDITIONS) * len(objects) * trials_per_object, "trials_per_s_1": rate1,
            "trials_per_s_n": rate_n, "workers": workers, "efficiency": rate_n / (workers * rate1)}


def _collect_rate(workers: int, trials_per_object: int, objects: Sequence[str]) -> float:
    from workbench.data.dataset import collect

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        collect(objects=",".join(objects), trials=trials_per_object, conditions=list(CONDITIONS),
                out=Path(tmp) / "b.parquet", workers=workers, progress=False, seed=123)
        wall = time.perf_counter() - t0
    return len(CONDITIONS) * len(objects) * trials_per_object / wall
