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
