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
        rf"throughput: {N} trials/s with 1 worker, {N} trials/s with {N} workers",
        rf"default reproduce collection \({N} trials\): {N} min projected, of which at least {N} min is "
        rf"stepSimulation \({N} s per trial on {N} workers\)"],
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


def _figures(out: str, sections) -> dict[str, list[float]]:
    """Each expected line's numbers; fails on a line no pattern matches and on an expected line not printed."""
    lines = out.splitlines()
    assert lines[0] == "tactile workbench bench (wall times on this machine)"
    patterns = {p: re.compile(p + "$") for s in sections for p in LINES[s]}
    found: dict[str, list[float]] = {}
    for line in lines[1:]:
        matches = [m for m in (rx.match(line) for rx in patterns.values()) if m]
        assert matches, f"a line no section prints: {line!r}"
        for match in matches:
            numbers = [float(g.replace(",", "")) for g in match.groups()]
            assert all(math.isfinite(x) for x in numbers), line
            found[match.re.pattern[:-1]] = numbers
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
