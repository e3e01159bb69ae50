"""`workbench bench`: speed figures, printed (never asserted in tests). The measurements are
`workbench.benchmarks`'; this module picks the sections (`--only`) and prints one line per figure.

Sections run by default:

- physics: simulated seconds per wall second of the hand holding an object (one process), and the tactile model:
  wall time of one fingertip read (contacts, object pose, the SDF at the cover's sample points, blur -> 12 taxel
  counts with imperfections);
- trial: wall time of one default trial, its CPU time (less sensitive to other load on the machine), and the share
  of it spent outside `stepSimulation`; the bare-stepping floor: the same episode's stepSimulation calls with its
  recorded commands replayed (`HandEnv.replay`), beside the full trial, and their ratio;
- throughput: trials per second of the same collection with one worker (in process) and with `--workers` worker
  processes, the parallel efficiency (throughput_N / (N x throughput_1)), and the projected collection time of the
  default `workbench reproduce` (30 objects x 20 trials x 2 conditions) and the part of it that is stepSimulation
  alone (what no code outside the solver can take away at this physics step): from the bench objects' floor, or,
  with `--all-objects`, from whole trials of every object of the reproduce, weighted as the reproduce weighs them;
- evaluation: wall time of the whole evaluation of a paper-sized dataset (the given `--dataset`, else
  `./reproduce/dataset.parquet` of the current directory if it exists, else a paper-sized synthetic table).

Sections run when named in `--only`:

- breakdown: where a trial's wall time goes (stepSimulation, the motor model, the senses and the taxels, the
  presentation and its search, the foam update, the rest), one trial per object and condition, seed 1;
- solver: one physics step of a held pinch under the solver's settings (iterations, residual threshold), and
  without contacts;
- motor: the motor model (`Hand.apply`, before every physics step) per call;
- presentation: the operator's presentation (`HandEnv.reset`) per object, CPU time and the PyBullet queries it
  makes;
- tactile: one fingertip read per object (the meshed objects' GridSDF against the tennis ball's sphere);
- sdf: the signed-distance query of one read's cover points per object;
- gridsdf: the meshed objects' GridSDF build beside trimesh's signed distance on the same grid;
- evaluation-jobs: the evaluation in process and on `--workers` processes, and whether the reports are equal.

`--all-objects` adds the per-object cost table: stepSimulation ms per simulated second over whole trials of every
object of the default reproduce (each object and condition `--scale` x 1 trial, the reproduce's seeds), and each
object's ratio to the tennis ball's; the throughput's projection then comes from it.

`--objects` replaces every per-object section's objects (the cost table's too, the tennis ball kept); `--scale` multiplies every section's counts (trials,
steps, reads, calls, curve repeats; at least 1 each), so that `--scale 0.01` checks that every section runs.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from workbench.benchmarks.breakdown import LABELS, bench_breakdown
from workbench.benchmarks.calls import (PRESENTATION_OBJECTS, SOLVER_OBJECTS, bench_motor_model, bench_presentation,
                                        bench_solver)
from workbench.benchmarks.evaluation import bench_evaluation, evaluation_table
from workbench.benchmarks.meshes import MESH_OBJECTS, bench_grid_build, bench_sdf_query
from workbench.benchmarks.object_costs import REFERENCE_OBJECT, bench_object_costs, default_reproduce
from workbench.benchmarks.trials import BENCH_OBJECTS, bench_physics, bench_scaling, bench_trials

__all__ = ["BENCH_OBJECTS", "DEFAULT_SECTIONS", "SECTIONS", "bench_object_costs", "bench_physics", "bench_scaling",
           "bench_trials", "configure", "run"]

DEFAULT_SECTIONS = ("physics", "trial", "throughput", "evaluation")
SECTIONS = DEFAULT_SECTIONS + ("breakdown", "solver", "motor", "presentation", "tactile", "sdf", "gridsdf",
                               "evaluation-jobs")


def _sections(text: str) -> list[str]:
    names = [s.strip() for s in text.split(",") if s.strip()]
    unknown = [s for s in names if s not in SECTIONS]
    if unknown or not names:
        raise argparse.ArgumentTypeError(f"unknown section {', '.join(map(repr, unknown)) or '(none)'}; "
                                         f"known: {', '.join(SECTIONS)}")
    return names


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--only", type=_sections, default=list(DEFAULT_SECTIONS), metavar="SECTIONS",
                        help=f"comma-separated sections (default {','.join(DEFAULT_SECTIONS)}; also: "
                             f"{', '.join(s for s in SECTIONS if s not in DEFAULT_SECTIONS)})")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--objects", default=None, help="comma-separated objects of every per-object section "
                                                        "(default: each section's own)")
    parser.add_argument("--scale", type=float, default=1.0,
                        help="multiplies every section's counts (trials, steps, reads, repeats; at least 1 each)")
    parser.add_argument("--dataset", type=Path, default=None, help="dataset to time the evaluation on")
    parser.add_argument("--skip-evaluation", action="store_true", help="leave the evaluation sections out")
    parser.add_argument("--all-objects", action="store_true",
                        help="add the per-object stepSimulation cost of every object of the default reproduce, and "
                             "project the reproduce's stepSimulation from it")


class _Bench:
    """One run's arguments and the figures that later sections reuse (the trials' for the throughput)."""

    def __init__(self, args: argparse.Namespace):
        self.args = args
        self._trials: dict | None = None
        self._costs: dict | None = None
        self.reproduce = default_reproduce()

    def count(self, base: float) -> int:
        return max(1, round(base * self.args.scale))

    def objects(self, default) -> list[str]:
        return self.args.objects.split(",") if self.args.objects else list(default)

    def trials(self) -> dict:
        if self._trials is None:
            self._trials, _ = bench_trials(self.count(2), objects=self.objects(BENCH_OBJECTS))
        return self._trials

    def physics(self) -> None:
        key = self.objects(["tennis_ball"])[0]
        ph = bench_physics(4.0 * self.args.scale, object_key=key, reads=self.count(2000))
        print(f"physics: {ph['sim_per_wall']:.1f} simulated s per wall s ({ph['steps_per_s']:.0f} steps/s), "
              f"hand + {key.replace('_', ' ')} held in a pinch, one process")
        print(f"tactile model: {ph['tactile_read_us']:.0f} us per fingertip read ({ph['tactile_read_cpu_us']:.0f} us "
              f"CPU); {ph['tactile_per_physics_step_us']:.1f} us per physics step (thumb + middle read once per 20 ms "
              f"control period)")

    def trial(self) -> None:
        tr = self.trials()
        print(f"trial: {tr['trial_wall_mean_s']:.2f} s wall on average (max {tr['trial_wall_max_s']:.2f} s) for "
              f"{tr['trial_sim_mean_s']:.1f} s simulated, over {tr['n']} trials of {tr['n_objects']} objects x 2 "
              f"conditions; {100 * tr['outside_step_share']:.0f} % of a trial's wall time outside stepSimulation; "
              f"{100 * tr['ok_share']:.0f} % ok; {tr['trial_cpu_mean_s']:.2f} s CPU per trial (the figure to compare "
              f"on a shared machine)")
        print(f"bare-stepping floor: {tr['floor_mean_s']:.2f} s wall per trial for the same stepSimulation calls with "
              f"the recorded commands replayed ({100 * tr['floor_step_share']:.0f} % of it inside stepSimulation, the "
              f"rest the motor model and the foam update); full trial / floor = {tr['trial_over_floor']:.2f}; "
              f"{tr['replay_mismatches']} of {tr['n']} replays did not end bit-identical to their trial")

    def costs(self) -> dict:
        """The per-object cost table (`--all-objects`), measured once and printed when first asked for."""
        if self._costs is None:
            self._costs = c = bench_object_costs(self.objects(self.reproduce.objects),
                                                 trials_per_object=self.count(1), collection=self.reproduce)
            conditions, rows = c["conditions"], c["objects"]
            print(f"per-object cost: stepSimulation ms per simulated s over whole trials, {len(rows)} objects x "
                  f"{len(conditions)} conditions, {c['trials_per_object']} trial(s) each (the default reproduce's "
                  f"seeds)")
            print(f"  {'object':20s}" + "".join(f" {name:>11s}" for name in (*conditions, "both"))
                  + f" {'s per trial':>12s} {'/ ' + REFERENCE_OBJECT.replace('_', ' '):>14s}")
            for key, row in rows.items():
                print(f"  {key:20s}" + "".join(f" {row[name]['step_ms_per_sim_s']:11.1f}" for name in
                                               (*conditions, "both"))
                      + f" {row['both']['step_s_per_trial']:12.3f} {row['ratio']:14.2f}")
        return self._costs

    def throughput(self) -> None:
        workers, objects, reproduce = self.args.workers, self.objects(BENCH_OBJECTS), self.reproduce
        costs = self.costs() if self.args.all_objects else None
        sc = bench_scaling(workers, self.count(workers), objects=objects)
        rate1, rate_n, efficiency = sc["trials_per_s_1"], sc["trials_per_s_n"], sc["efficiency"]
        # three significant digits: a loaded machine's rates can be a few hundredths of a trial per second
        print(f"throughput: {rate1:.3g} trials/s with 1 worker, {rate_n:.3g} trials/s with {workers} workers")
        print(f"parallel efficiency: {efficiency:.2f} on {workers} workers (throughput_N / (N x throughput_1), the "
              f"same collection of {sc['n_trials']} trials of {len(objects)} objects each way)")
        n = reproduce.n_trials
        if costs is None:
            # what no code outside the solver can take away: the floor's stepSimulation time, on every worker at once
            tr = self.trials()
            stepping_s, projected_s = tr["floor_mean_s"] * tr["floor_step_share"], n / rate_n
            source = (f"the {len(objects)} bench objects: the collection at {rate_n:.3g} trials/s, stepSimulation from "
                      f"their trials' bare-stepping floor")
        else:
            # every object of the reproduce at its own cost; the collection at the parallel efficiency just measured
            stepping_s = costs["step_s_per_trial"]
            projected_s = n * costs["wall_s_per_trial"] / (workers * efficiency)
            source = (f"whole trials of {costs['measured_objects']} of the default reproduce's "
                      f"{len(reproduce.objects)} objects, each weighted by its {reproduce.trials_per_object} trials x "
                      f"{len(reproduce.conditions)} conditions: the collection at parallel efficiency "
                      f"{efficiency:.2f}, stepSimulation inside the trials")
        print(f"default reproduce collection ({n} trials): {projected_s / 60:.1f} min "
              f"projected, of which at least {n * stepping_s / workers / 60:.1f} min is stepSimulation "
              f"({stepping_s:.2f} s per trial on {workers} workers)")
        print(f"  (projected from {source})")

    def evaluation(self) -> None:
        table, what = evaluation_table(self.args.dataset)
        repeats = self.count(10)
        wall, _ = bench_evaluation(table, n_jobs=self.args.workers, curve_repeats=repeats)
        print(f"evaluation: {wall:.1f} s for the whole evaluation (Tables I and II, comparison, curve with {repeats} "
              f"repeats) of {len(table)} rows ({what})")

    def evaluation_jobs(self) -> None:
        table, what = evaluation_table(self.args.dataset)
        repeats, workers = self.count(10), self.args.workers
        serial, a = bench_evaluation(table, n_jobs=1, curve_repeats=repeats)
        parallel, b = bench_evaluation(table, n_jobs=workers, curve_repeats=repeats)
        print(f"evaluation-jobs: {serial:.1f} s in process, {parallel:.1f} s on {workers} workers, for the whole "
              f"evaluation (curve with {repeats} repeats) of {len(table)} rows ({what}); "
              + ("the same report" if a == b else "THE REPORTS DIFFER"))

    def breakdown(self) -> None:
        b = bench_breakdown(objects=self.objects(BENCH_OBJECTS))
        n, wall = b["n"], b["wall_s"]
        print(f"breakdown: {n} trials, {1e3 * wall / n:.0f} ms wall per trial")
        for label, nested in LABELS:
            seconds, calls = b["spent_s"][label], b["calls"][label]
            name = f"  of which {label}" if nested else label
            print(f"  {name:44s} {1e3 * seconds / n:7.1f} ms per trial ({100 * seconds / wall:4.1f} %), "
                  f"{calls / n:6.0f} calls of {1e6 * seconds / max(calls, 1):7.1f} us")
        print(f"  {'the rest (protocol, controllers, checks)':44s} {1e3 * b['rest_s'] / n:7.1f} ms per trial "
              f"({100 * b['rest_s'] / wall:4.1f} %)")

    def solver(self) -> None:
        for key in self.objects(SOLVER_OBJECTS):
            s = bench_solver(key, steps=self.count(500))
            print(f"solver, {key} ({s['contacts']} contact points): "
                  + "; ".join(f"{name} {us:.0f} us" for name, us in s["step_us"].items())
                  + f"; no contacts ({s['contacts_left']} left) {s['no_contact_step_us']:.0f} us per step")

    def motor(self) -> None:
        calls = self.count(5000)
        m = bench_motor_model(calls=calls)
        print(f"motor model: {m['apply_us']:.2f} us per Hand.apply call (best of 5 x {calls:,}, tennis ball held)")

    def presentation(self) -> None:
        trials = self.count(10)
        rows = bench_presentation(objects=self.objects(PRESENTATION_OBJECTS), trials=trials)
        for key, r in rows.items():
            print(f"presentation, {key}: {r['cpu_ms']:.1f} ms CPU per presentation, {r['getClosestPoints']:.0f} "
                  f"closest-point queries, {r['resetJointState']:.0f} joint resets ({trials} per object, seed 0)")

    def tactile(self) -> None:
        for key in self.objects(("tennis_ball",) + MESH_OBJECTS):
            r = bench_physics(seconds=0.5 * self.args.scale, object_key=key, reads=self.count(2000))
            print(f"tactile read, {key}: {r['tactile_read_us']:.0f} us wall per fingertip read "
                  f"({r['tactile_read_cpu_us']:.0f} us CPU)")

    def sdf(self) -> None:
        for key in self.objects(("tennis_ball",) + MESH_OBJECTS):
            r = bench_sdf_query(key, calls=self.count(20000))
            print(f"sdf query, {key}: {r['query_cpu_us']:.1f} us CPU per query of a read's {r['points']} cover points")

    def gridsdf(self) -> None:
        for key in self.objects(MESH_OBJECTS):
            r = bench_grid_build(key, trimesh_points=self.count(5000))
            print(f"grid sdf, {key}: {r['triangles']} triangles, {r['nodes']} nodes, built in {r['build_s']:.1f} s; "
                  f"trimesh's signed distance on the whole grid {r['trimesh_s']:.0f} s (extrapolated)")


def run(args: argparse.Namespace) -> int:
    sections = [s for s in args.only if not (args.skip_evaluation and s.startswith("evaluation"))]
    bench = _Bench(args)
    print("tactile workbench bench (wall times on this machine)")
    for name in sections:
        getattr(bench, name.replace("-", "_"))()
    if args.all_objects:
        bench.costs()  # printed by the throughput section when it ran, here otherwise
    return 0
