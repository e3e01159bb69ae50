"""`workbench bench`: every section runs at a tiny size and prints lines that parse to finite figures with their
units (the figures themselves are printed, never asserted); the bare-stepping floor replays each trial bit for
bit."""

from __future__ import annotations

import math
import re

import pytest

from conftest import write_dataset
from workbench.benchmarks.trials import bench_trials
from workbench.commands import bench
from workbench.commands.cli import main

N = r"(-?\d[\d,]*(?:\.\d+)?)"  # a finite number: "nan" and "inf" do not match
KEY = r"[a-z_]+"
THROUGHPUT = rf"throughput: {N} trials/s with 1 worker, {N} trials/s with {N} workers"
EFFICIENCY = (rf"parallel efficiency: {N} on {N} workers \(throughput_N / \(N x throughput_1\), the same collection of "
              rf"{N} trials of {N} objects each way\)")
PROJECTION = (rf"default reproduce collection \({N} trials\): {N} min projected, of which at least {N} min is "
              rf"stepSimulation \({N} s per trial on {N} workers\)")
#: one object's row of the cost table: ms per simulated s (stabilized, benchmark, both), s per trial, ratio
COST_ROW = rf"  ({KEY}) +{N} +{N} +{N} +{N} +{N}"
#: The phrasings scripts search the bench's output for (an interface: keep them), each with its number.
INTERFACE = [
    rf"{N} % of a trial's wall time outside stepSimulation",
    rf"full trial / floor = {N}",
    rf"bare-stepping floor: {N} s wall per trial",
    rf"for {N} s simulated",
    rf"at least {N} min is stepSimulation",
    rf"{N} trials/s with 1 worker",
    rf"{N} trials/s with {N} workers",
    rf"parallel efficiency: {N}",
]
#: section -> the lines it prints, as patterns; every number in them must parse.
LINES = {
    "physics": [
        rf"physics: {N} simulated s per wall s \({N} steps/s\), hand \+ [a-z ]+ held in a pinch, one process",
        rf"tactile model: {N} us per fingertip read \({N} us CPU\); {N} us per physics step \(thumb \+ middle read "
        rf"once per 20 ms control period\)"],
    "trial": [
        rf"trial: {N} s wall on average \(max {N} s\) for {N} s simulated, over {N} trials of {N} objects x 2 "
        rf"conditions; {N} % of a trial's wall time outside stepSimulation; {N} % ok; {N} s CPU per trial \(the "
        rf"figure to compare on a shared machine\)",
        rf"bare-stepping floor: {N} s wall per trial for the same stepSimulation calls with the recorded commands "
        rf"replayed \({N} % of it inside stepSimulation, the rest the motor model and the foam update\); full trial "
        rf"/ floor = {N}; {N} of {N} replays did not end bit-identical to their trial"],
    "throughput": [
        THROUGHPUT, EFFICIENCY, PROJECTION,
        rf"  \(projected from the {N} bench objects: the collection at {N} trials/s, stepSimulation from their "
        rf"trials' bare-stepping floor\)"],
    # the throughput section with --all-objects: the cost table, and the projection from it
    "throughput --all-objects": [
        THROUGHPUT, EFFICIENCY, PROJECTION,
        rf"  \(projected from whole trials of {N} of the default reproduce's {N} objects, each weighted by its {N} "
        rf"trials x {N} conditions: the collection at parallel efficiency {N}, stepSimulation inside the trials\)",
        rf"per-object cost: stepSimulation ms per simulated s over whole trials, {N} objects x {N} conditions, {N} "
        rf"trial\(s\) each \(the default reproduce's seeds\)",
        r"  object +stabilized +benchmark +both +s per trial +/ tennis ball",
        COST_ROW],
    "evaluation": [
        rf"evaluation: {N} s for the whole evaluation \(Tables I and II, comparison, curve with {N} repeats\) of {N} "
        rf"rows \(.+\)"],
    "evaluation-jobs": [
        rf"evaluation-jobs: {N} s in process, {N} s on {N} workers, for the whole evaluation \(curve with {N} "
        rf"repeats\) of {N} rows \(.+\); the same report"],
    "breakdown": [
        rf"breakdown: {N} trials, {N} ms wall per trial",
        *(rf"  (?:  of which )?{re.escape(label)} +{N} ms per trial \( *{N} %\), +{N} calls of +{N} us"
          for label, _ in bench.LABELS),
        rf"  the rest \(protocol, controllers, checks\) +{N} ms per trial \( *{N} %\)"],
    "solver": [
        rf"solver, {KEY} \({N} contact points\): 20 iterations \(default\) {N} us; 10 iterations {N} us; 5 "
        rf"iterations {N} us; 1 iteration {N} us; residual threshold 1e-4 {N} us; no contacts \({N} left\) {N} us "
        rf"per step"],
    "motor": [rf"motor model: {N} us per Hand.apply call \(best of 5 x {N}, tennis ball held\)"],
    "presentation": [
        rf"presentation, {KEY}: {N} ms CPU per presentation, {N} closest-point queries, {N} joint resets \({N} per "
        rf"object, seed 0\)",
        rf"presentation, all: {N} ms CPU per presentation, {N} closest-point queries, {N} joint resets \({N} per "
        rf"object, seed 0\)"],
    "tactile": [rf"tactile read, {KEY}: {N} us wall per fingertip read \({N} us CPU\)"],
    "sdf": [rf"sdf query, {KEY}: {N} us CPU per query of a read's {N} cover points"],
    "gridsdf": [
        rf"grid sdf, {KEY}: {N} triangles, {N} nodes, built in {N} s; trimesh's signed distance on the whole grid "
        rf"{N} s \(extrapolated\)"],
}


def _number(text: str) -> float:
    return float(text.replace(",", ""))


def _printed(text: str) -> tuple[float, float]:
    """A printed number and half a unit of its last digit (the bounds of its rounding)."""
    decimals = len(text.partition(".")[2])
    return _number(text), 0.5 * 10.0 ** -decimals


def _figures(out: str, sections, rows: dict[str, list] | None = None) -> dict[str, list[float]]:
    """Each expected line's numbers (a pattern's last line; every line in `rows[pattern]` when given); fails on a
    line no pattern matches and on an expected line not printed."""
    lines = out.splitlines()
    assert lines[0] == "tactile workbench bench (wall times on this machine)"
    patterns = {p: re.compile(p + "$") for s in sections for p in LINES[s]}
    found: dict[str, list] = {}
    for line in lines[1:]:
        matches = [m for m in (rx.match(line) for rx in patterns.values()) if m]
        assert matches, f"a line no section prints: {line!r}"
        for match in matches:
            numbers = [g if re.fullmatch(KEY, g) else _number(g) for g in match.groups()]
            assert all(math.isfinite(x) for x in numbers if not isinstance(x, str)), line
            found[match.re.pattern[:-1]] = numbers
            if rows is not None:
                rows.setdefault(match.re.pattern[:-1], []).append(numbers)
    missing = [p for p in patterns if p not in found]
    assert not missing, f"not printed: {missing}"
    return found


def test_an_unknown_section_is_refused_naming_the_known_ones(capsys):
    with pytest.raises(SystemExit):
        main(["bench", "--only", "physics,speed"])
    err = capsys.readouterr().err
    assert "unknown section 'speed'; known: physics, trial, throughput, evaluation, breakdown" in err


@pytest.mark.slow
def test_every_section_runs_at_a_tiny_size_and_prints_finite_figures(tmp_path, capsys):
    write_dataset(tmp_path / "d.parquet")
    sections = [s for s in bench.SECTIONS if s != "gridsdf"]
    assert main(["bench", "--only", ",".join(sections), "--scale", "0.01", "--objects", "golf_ball",
                 "--workers", "2", "--dataset", str(tmp_path / "d.parquet")]) == 0
    figures = _figures(capsys.readouterr().out, sections)
    floor = figures[LINES["trial"][1]]
    assert floor[-2] == 0 and floor[-1] == 2  # 0 of 2 replays differ
    for pattern in LINES["breakdown"][1:-1]:  # every timed call is still where the breakdown wraps it
        assert figures[pattern][2] > 0, pattern
    assert main(["bench", "--only", "gridsdf", "--scale", "0.01", "--objects", "strawberry"]) == 0
    _figures(capsys.readouterr().out, ["gridsdf"])


@pytest.mark.slow
def test_the_floor_replays_each_bench_trial_exactly():
    figures, results = bench_trials(n_per_object=1, objects=("golf_ball",))
    assert figures["n"] == len(results) == 2  # both conditions
    assert figures["replay_mismatches"] == 0
    assert 0.0 < figures["floor_step_share"] <= 1.0 and figures["floor_mean_s"] > 0
    assert figures["trial_over_floor"] > 0 and 0.0 <= figures["outside_step_share"] < 1.0


@pytest.mark.slow
def test_the_bench_lines_scripts_parse_are_printed_and_consistent(capsys):
    """A small `--all-objects` run (the cost table over two objects): every interface phrasing is printed once
    with a positive figure, and the derived figures agree with the printed parts (to their printed rounding)."""
    workers = 2
    assert main(["bench", "--only", "trial,throughput", "--all-objects", "--scale", "0.01", "--objects",
                 "golf_ball", "--workers", str(workers)]) == 0
    out = capsys.readouterr().out
    for phrase in INTERFACE:
        hits = re.findall(phrase, out)
        assert len(hits) == 1, f"{phrase!r} printed {len(hits)} times"
        values = [_number(x) for x in (hits[0] if isinstance(hits[0], tuple) else (hits[0],))]
        assert all(v > 0 for v in values), (phrase, values)
    rows: dict[str, list] = {}
    figures = _figures(out, ["trial", "throughput --all-objects"], rows)
    tput, efficiency, projection = (figures[p] for p in (THROUGHPUT, EFFICIENCY, PROJECTION))
    rate1, rate_n, n_workers = tput
    assert n_workers == workers and efficiency[1] == workers and rate1 > 0 and rate_n > 0
    # efficiency = throughput_N / (N x throughput_1), within the bounds of the rates' printed rounding
    (r1, r1_half), (rn, rn_half) = (_printed(x) for x in re.search(THROUGHPUT, out).groups()[:2])
    low, high = (rn - rn_half) / (workers * (r1 + r1_half)), (rn + rn_half) / (workers * (r1 - r1_half))
    assert low - 0.005 <= efficiency[0] <= high + 0.005, (efficiency[0], low, high)
    assert efficiency[2] == 2 * 1 * 1 and efficiency[3] == 1  # 1 object x 2 conditions x 1 trial, each way

    source = figures[LINES["throughput --all-objects"][3]]
    measured, n_objects, per_object, conditions, source_efficiency = source
    assert (n_objects, per_object, conditions) == (30, 20, 2) and measured == 2  # golf ball and the tennis ball
    assert source_efficiency == efficiency[0]
    table = {row[0]: row[1:] for row in rows[COST_ROW]}
    assert set(table) == {"golf_ball", "tennis_ball"}
    for key, (stabilized, benchmark, both, step_s, ratio) in table.items():
        assert min(stabilized, benchmark) > 0 and step_s > 0 and ratio > 0, key
        # both conditions' cost is their pooled mean: between the two (to the printed 0.1 ms)
        assert min(stabilized, benchmark) - 0.1 <= both <= max(stabilized, benchmark) + 0.1, key
        assert ratio == pytest.approx(both / table["tennis_ball"][2], rel=0.01, abs=0.01), key
    assert table["tennis_ball"][4] == 1.0

    n_trials, projected_min, stepping_min, stepping_s, on_workers = projection
    assert n_trials == 30 * 20 * 2 and on_workers == workers and projected_min > 0 and stepping_min > 0
    # the reproduce's stepSimulation per trial: its objects weighted equally (20 trials x 2 conditions each), here
    # the two measured ones; each printed to 0.001 s, the mean to 0.01 s
    assert stepping_s == pytest.approx(sum(t[3] for t in table.values()) / len(table), abs=0.006)
    assert stepping_min == pytest.approx(n_trials * stepping_s / workers / 60, abs=n_trials * 0.005 / workers / 60
                                         + 0.05)
