"""`workbench bench`'s trial figures: the bare-stepping floor replays each trial bit for bit (its figures are
printed, never asserted)."""

import pytest

from workbench.commands import bench


@pytest.mark.slow
def test_the_floor_replays_each_bench_trial_exactly(monkeypatch):
    monkeypatch.setattr(bench, "BENCH_OBJECTS", ("golf_ball",))
    figures, results = bench.bench_trials(n_per_object=1)
    assert figures["n"] == len(results) == 2  # both conditions
    assert figures["replay_mismatches"] == 0
    assert 0.0 < figures["floor_step_share"] <= 1.0 and figures["floor_mean_s"] > 0
    assert figures["trial_over_floor"] > 0 and 0.0 <= figures["outside_step_share"] < 1.0
