"""Every example runs (briefly), so that none rots; and each imports only the current module paths."""

import runpy
import warnings

import pytest

from workbench.core import paths

EXAMPLES = sorted((paths.ROOT / "examples").glob("[0-9][0-9]_*.py"))


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_imports_no_deprecated_name_and_has_a_main(path):
    if "gym" in path.name:
        pytest.importorskip("gymnasium")
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)  # an old flat module name (workbench._compat) would warn
        module = runpy.run_path(str(path))  # not as __main__: only the imports and definitions run
    assert callable(module.get("main")), f"{path.name} has no main()"
    assert (module.get("__doc__") or "").strip(), f"{path.name} has no docstring saying what it shows"


def test_examples_are_numbered_once():
    numbers = [p.name[:2] for p in EXAMPLES]
    assert len(numbers) == len(set(numbers)), f"two examples share a number: {numbers}"


def _run(name, argv):
    module = runpy.run_path(str(paths.ROOT / "examples" / name))
    return module["main"](argv)


@pytest.mark.slow  # real trials and collections
def test_single_trial_example(capsys):
    assert _run("01_single_trial.py", ["plum", "benchmark", "2"]) == 0
    assert "theta_grasp_init" in capsys.readouterr().out


@pytest.mark.slow  # real trials and collections
def test_collect_and_evaluate_example(tmp_path, capsys):
    assert _run("02_collect_and_evaluate.py", [str(tmp_path), "4"]) == 0
    out = capsys.readouterr().out
    assert "Table I" in out
    assert _run("04_mechanism.py", [str(tmp_path / "dataset.parquet")]) == 0
    assert "alpha_o spread smaller with the model for" in capsys.readouterr().out

    # the wrap-rank example on the dataset just collected
    assert _run("07_wrap_rank.py", [str(tmp_path / "dataset.parquet")]) == 0
    assert "effective rank" in capsys.readouterr().out


@pytest.mark.slow  # real trials and collections
def test_own_object_and_settings_example(tmp_path, capsys):
    assert _run("03_own_object_and_settings.py", [str(tmp_path), "1"]) == 0
    out = capsys.readouterr().out
    assert "grasp width 45.0 mm" in out and "1/1 ok with grip_squeeze_n = 4.5 N" in out


@pytest.mark.slow  # real trials and collections
def test_gym_examples(capsys):
    pytest.importorskip("gymnasium")
    assert _run("05_gym_scripted_pinch.py", ["tennis_ball", "0"]) == 0
    out = capsys.readouterr().out
    assert "pinched at alpha_o^r" in out and "squeezed taxels, thumb" in out
    assert _run("06_gym_random_policy.py", ["2", "20"]) == 0
    assert "episode 1 (sponge)" in capsys.readouterr().out
