"""The `workbench` command itself: its version and its help."""

import importlib.metadata
import subprocess
import sys

import pytest

import workbench
from workbench.commands.cli import COMMANDS, main


def test_version_is_the_package_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"workbench {workbench.__version__}"
    assert workbench.__version__.count(".") >= 2 and workbench.__version__[0].isdigit()


def test_version_matches_the_installed_distribution():
    try:
        installed = importlib.metadata.version("tactile-workbench")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("tactile-workbench is not installed (run from PYTHONPATH)")
    assert installed == workbench.__version__


def test_the_console_entry_point_prints_the_version_and_the_commands():
    done = subprocess.run([sys.executable, "-m", "workbench.commands.cli", "--help"], capture_output=True, text=True,
                          check=True)
    assert "--version" in done.stdout and all(name in done.stdout for name in COMMANDS)


def test_help_lists_every_command_on_one_line_with_its_summary(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    listed = {line.split()[0]: line.split(None, 1)[1] for line in out.split("commands:\n", 1)[1].splitlines()
              if line.strip()}
    assert list(listed) == list(COMMANDS)
    assert all(listed[name] == help_text for name, (_, help_text) in COMMANDS.items())


def _result(path):
    import json

    data = json.loads(path.read_text())
    assert data["format"] == "workbench-command-result/1" and data["command"]
    return data


def test_result_file_of_a_command_that_succeeds(tmp_path, capsys):
    path = tmp_path / "out" / "result.json"
    assert main(["--result", str(path), "objects", "--select", "tennis_ball"]) == 0
    data = _result(path)
    assert (data["command"], data["status"], data["exit_code"], data["message"]) == ("objects", "ok", 0, "")
    assert "tennis_ball" in capsys.readouterr().out  # the command still prints what it prints


def test_result_file_carries_the_error_line_the_command_printed(tmp_path, capsys):
    path = tmp_path / "result.json"
    assert main([f"--result={path}", "evaluate", str(tmp_path / "missing.parquet")]) == 2
    printed = capsys.readouterr().err.strip().splitlines()[-1]
    data = _result(path)
    assert (data["status"], data["exit_code"], data["summary"]) == ("error", 2, {})
    assert data["message"] == printed and printed.startswith("workbench evaluate: error: ")
    assert "missing.parquet" in data["message"]


def test_result_file_of_a_usage_error(tmp_path, capsys):
    path = tmp_path / "result.json"
    with pytest.raises(SystemExit) as exc:
        main(["--result", str(path), "collect", "--trials", "x"])
    assert exc.value.code == 2
    data = _result(path)
    assert data["status"] == "error" and data["exit_code"] == 2
    assert data["message"] == capsys.readouterr().err.strip().splitlines()[-1]


def test_result_file_of_a_runner_that_returns_a_summary(tmp_path, monkeypatch):
    from workbench.commands import collect

    def run(args):
        return {"text": "3 trials", "files": [tmp_path / "d.parquet"], "rate": float("nan")}

    monkeypatch.setattr(collect, "run", run)
    path = tmp_path / "result.json"
    assert main(["--result", str(path), "collect", "--objects", "apple", "--trials", "1", "--out", "d.parquet"]) == 0
    data = _result(path)
    assert data["status"] == "ok"
    assert data["summary"] == {"text": "3 trials", "files": [str(tmp_path / "d.parquet")], "rate": None}


def test_result_file_of_a_bug_names_it_and_the_traceback_still_propagates(tmp_path, monkeypatch):
    from workbench.commands import collect

    def run(args):
        raise ValueError("boom")

    monkeypatch.setattr(collect, "run", run)
    path = tmp_path / "result.json"
    with pytest.raises(ValueError, match="boom"):
        main(["--result", str(path), "collect", "--objects", "apple", "--trials", "1", "--out", "d.parquet"])
    data = _result(path)
    assert (data["status"], data["exit_code"], data["message"]) == ("error", 1, "ValueError: boom")


def test_result_without_a_path_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--result"])
    assert exc.value.code == 2 and "--result expects a PATH" in capsys.readouterr().err


# --------------------------------------------------------------------------------------------- workbench trial --from


@pytest.fixture(scope="module")
def stand_in_dataset(tmp_path_factory):
    """A dataset of the stand-in trial function with series (tests/test_reopen.py's `series_trial`)."""
    from test_reopen import series_trial
    from workbench.data.dataset import collect

    out = tmp_path_factory.mktemp("trial_from") / "d.parquet"
    collect(objects="apple,tennis_ball", trials=2, out=out, workers=1, seed=4, trial_fn=series_trial, series=True,
            progress=False)
    return out


def _json_only(out):
    import json

    return json.loads(out)  # raises unless standard output holds the JSON document and nothing else


def test_trial_from_reruns_a_row_and_prints_only_json(stand_in_dataset, capsys, monkeypatch):
    import test_reopen

    argv = ["trial", "--from", str(stand_in_dataset), "--object", "tennis_ball", "--condition", "benchmark",
            "--trial", "1", "--json"]
    assert main(argv) == 0
    printed = capsys.readouterr()
    data = _json_only(printed.out)
    assert (data["trial_id"], data["matches_dataset"], data["largest_difference"]) == \
        ("tennis_ball/benchmark/1", True, None)
    assert data["replayed"] is False and printed.err == ""
    # a notice (here: the trial function's module now has a protocol version) goes to stderr; the trial still runs
    monkeypatch.setattr(test_reopen, "PROTOCOL_VERSION", 99, raising=False)
    assert main(argv) == 0
    printed = capsys.readouterr()
    notice = "the dataset was collected with protocol version None, this code runs version 99"
    assert f"workbench trial: notice: {notice}" in printed.err
    data = _json_only(printed.out)
    assert data["matches_dataset"] is True and data["notices"][0].startswith(notice)


def test_trial_from_names_the_largest_difference_of_a_row_that_does_not_match(stand_in_dataset, tmp_path, capsys):
    import pyarrow as pa
    import pyarrow.parquet as pq

    from workbench.protocol.features import FEATURE_COLUMNS

    table = pq.read_table(stand_in_dataset)
    name = FEATURE_COLUMNS[30]
    values = table.column(name).to_numpy().copy()
    values += 0.25
    changed = tmp_path / "d.parquet"
    pq.write_table(table.set_column(table.schema.get_field_index(name), name, pa.array(values)), changed)
    assert main(["trial", "--from", str(changed), "--object", "apple", "--condition", "stabilized", "--trial", "0",
                 "--json"]) == 1
    data = _json_only(capsys.readouterr().out)
    assert data["matches_dataset"] is False
    assert data["largest_difference"] == {"feature": name, "value": pytest.approx(0.25), "one_is_nan": False}
    assert main(["trial", "--from", str(changed), "--object", "apple", "--condition", "stabilized", "--trial",
                 "0"]) == 1
    assert f"matches the dataset row (d.parquet, trial apple/stabilized/0): no; largest difference: {name} by 0.25" \
        in capsys.readouterr().out


def test_trial_replay_prints_the_stored_trial_and_saves_its_series(stand_in_dataset, tmp_path, capsys):
    import pandas as pd

    from workbench.data.reopen import replay
    from workbench.data.trial_id import TrialId

    save = tmp_path / "out" / "s.parquet"
    assert main(["trial", "--from", str(stand_in_dataset), "--object", "apple", "--condition", "benchmark",
                 "--trial", "1", "--replay", "--save", str(save)]) == 0
    out = capsys.readouterr().out
    assert "apple (benchmark, seed" in out and "phases end at: open 0.00 s, place 0.10 s, approach 0.50 s" in out
    assert "replayed from d.parquet's stored series (10 ticks, no physics stepped)" in out
    stored = replay(TrialId(stand_in_dataset, "apple", "benchmark", 1)).result.series
    pd.testing.assert_frame_equal(pd.read_parquet(save), stored, check_exact=True)
    assert main(["trial", "--from", str(stand_in_dataset), "--object", "apple", "--condition", "benchmark",
                 "--trial", "1", "--replay", "--json"]) == 0
    data = _json_only(capsys.readouterr().out)
    assert data["replayed"] is True and data["status"] == "ok" and len(data["features"]) == 45


@pytest.mark.parametrize("extra, says", [
    (["--seed", "3"], "--seed cannot be given with --from"),
    (["--config", "x.toml"], "--config cannot be given with --from"),
    (["--trial", "5"], r"trial 5 of 'apple' \(stabilized\) is not in dataset .*its trials are 0-1"),
    (["--trial", "-1"], "invalid setting trial=-1; expected a trial index"),
    (["--trial", "0", "--object", "plum"], "object 'plum' is not in dataset .*it holds: apple, tennis_ball"),
    (["--trial", "0", "--condition", "benchmarks"], "unknown condition 'benchmarks'; known: stabilized, benchmark"),
    ([], "--from needs --trial N"),
    (["--trial", "0", "--replay", "--catalog", "somewhere"], "--catalog cannot be given with --replay"),
])
def test_trial_from_refusals(stand_in_dataset, tmp_path, capsys, extra, says):
    import re

    save = tmp_path / "s.csv"
    argv = ["trial", "--from", str(stand_in_dataset), "--object", "apple", "--save", str(save), *extra]
    if "--object" in extra:
        argv[argv.index("--object") + 1:argv.index("--object") + 2] = []
        argv.remove("--object")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert re.search(says, err), err
    assert not save.exists()


def test_trial_from_refuses_what_needs_it_and_datasets_it_cannot_reopen(stand_in_dataset, tmp_path, capsys):
    import shutil

    from workbench.data.schema import read_dataset

    for extra, says in ((["--trial", "0"], "--trial N needs --from DATASET"),
                        (["--replay"], "--replay needs --from DATASET")):
        assert main(["trial", "--object", "apple", *extra]) == 2
        assert says in capsys.readouterr().err
    csv = tmp_path / "d.csv"
    read_dataset(stand_in_dataset).to_csv(csv, index=False)
    assert main(["trial", "--from", str(csv), "--object", "apple", "--trial", "0"]) == 2
    assert "carries no collection manifest" in capsys.readouterr().err
    bare = tmp_path / "bare" / "d.parquet"
    bare.parent.mkdir()
    shutil.copy(stand_in_dataset, bare)
    before = sorted(p.name for p in bare.parent.iterdir())
    assert main(["trial", "--from", str(bare), "--object", "apple", "--trial", "0", "--replay", "--save",
                 str(bare.parent / "s.csv")]) == 2
    assert "has no series table" in capsys.readouterr().err
    assert sorted(p.name for p in bare.parent.iterdir()) == before


def test_trial_from_refuses_a_user_catalog_that_is_missing_or_changed(tmp_path, capsys):
    import json

    from conftest import stand_in_trial
    from test_user_catalog import user_catalog
    from workbench.data.dataset import collect
    from workbench.protocol.trial import TrialConfig

    folder = user_catalog(tmp_path / "cat")
    out = tmp_path / "d.parquet"
    collect(objects="my_plum,plum", trials=1, conditions="benchmark", out=out, workers=1, progress=False,
            catalog=folder, trial_fn=stand_in_trial, config=TrialConfig())
    argv = ["trial", "--from", str(out), "--object", "my_plum", "--condition", "benchmark", "--trial", "0", "--json"]
    assert main(argv) == 0 and _json_only(capsys.readouterr().out)["matches_dataset"] is True
    moved = folder.rename(tmp_path / "moved")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"comes from the user catalog {folder / 'catalog.json'} (its manifest), which cannot be opened" in err
    assert "pass the folder it moved to with --catalog" in err
    assert main([*argv, "--catalog", str(moved)]) == 0
    assert _json_only(capsys.readouterr().out)["matches_dataset"] is True
    assert main(["trial", "--from", str(out), "--object", "plum", "--condition", "benchmark", "--trial", "0",
                 "--catalog", str(moved)]) == 0  # a built-in object of the same collection
    capsys.readouterr()
    file = moved / "catalog.json"
    data = json.loads(file.read_text())
    data["objects"][0]["mass_kg"] *= 2
    file.write_text(json.dumps(data))
    assert main([*argv, "--catalog", str(moved)]) == 2
    err = capsys.readouterr().err
    assert "the catalog entry of object 'my_plum' in" in err and "differs from the one its trials were collected" in err


@pytest.mark.slow
def test_trial_from_reproduces_a_collected_meshed_object_in_both_conditions(tmp_path, capsys):
    """The protocol itself (not a stand-in): a collected row of a meshed object, re-simulated bit for bit."""
    from workbench.data.dataset import collect

    out = tmp_path / "d.parquet"
    collect(objects="apple", trials=1, out=out, workers=1, seed=7, progress=False)
    for condition in ("stabilized", "benchmark"):
        assert main(["trial", "--from", str(out), "--object", "apple", "--condition", condition, "--trial", "0",
                     "--json"]) == 0
        printed = capsys.readouterr()
        data = _json_only(printed.out)
        assert data["matches_dataset"] is True and data["largest_difference"] is None and data["notices"] == []
        assert data["trial_id"] == f"apple/{condition}/0" and len(data["features"]) == 45
