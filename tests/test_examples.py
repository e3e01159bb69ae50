"""Every example runs (briefly), so that none rots."""

import runpy

import pytest


from workbench.core import paths

#: The examples run real trials and collections.
pytestmark = pytest.mark.slow


def _run(name, argv):
    module = runpy.run_path(str(paths.ROOT / "examples" / name))
    return module["main"](argv)


def test_single_trial_example(capsys):
    assert _run("01_single_trial.py", ["plum", "benchmark", "2"]) == 0
    assert "theta_grasp_init" in capsys.readouterr().out


def test_collect_and_evaluate_example(tmp_path, capsys):
    assert _run("02_collect_and_evaluate.py", [str(tmp_path), "4"]) == 0
    out = capsys.readouterr().out
    assert "Table I" in out
    assert _run("04_mechanism.py", [str(tmp_path / "dataset.parquet")]) == 0
    assert "alpha_o spread smaller with the model for" in capsys.readouterr().out

    # the wrap-rank example on the dataset just collected
    assert _run("03_wrap_rank.py", [str(tmp_path / "dataset.parquet")]) == 0
    assert "effective rank" in capsys.readouterr().out


def test_own_object_and_settings_example(tmp_path, capsys):
    assert _run("03_own_object_and_settings.py", [str(tmp_path), "1"]) == 0
    out = capsys.readouterr().out
    assert "grasp width 45.0 mm" in out and "1/1 ok with grip_squeeze_n = 4.5 N" in out


def test_gym_examples(capsys):
    import pytest

    pytest.importorskip("gymnasium")
    assert _run("05_gym_scripted_pinch.py", ["tennis_ball", "0"]) == 0
    out = capsys.readouterr().out
    assert "pinched at alpha_o^r" in out and "squeezed taxels, thumb" in out
    assert _run("06_gym_random_policy.py", ["2", "20"]) == 0
    assert "episode 1 (sponge)" in capsys.readouterr().out
