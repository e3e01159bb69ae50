"""Where models are read from and outputs written to: the checkout or the wheel's copy; the cwd or per-user dirs.

The wheel itself is built, installed into a fresh virtual environment and run from an empty directory by
`.ci/wheel_smoke.sh`; these tests check the rules that make that work, and that no command writes under the
package.
"""

from __future__ import annotations

import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path
from types import SimpleNamespace

import pandas as pd
import pytest

import workbench.web as web
import workbench
from workbench.core import paths
from workbench.objects.catalog import load_catalog

REPO = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]


def test_the_checkout_is_the_model_root_here():
    if os.environ.get("TACTILE_WORKBENCH_ROOT"):
        pytest.skip("TACTILE_WORKBENCH_ROOT overrides the model root")
    assert paths.ROOT == REPO and paths.is_model_root(REPO)
    assert paths.HAND_URDF.is_file() and paths.CATALOG.is_file() and (paths.STABLE_GRASP_DIR / "gmm.json").is_file()


def test_find_root_prefers_the_override_then_the_checkout_then_the_package(monkeypatch, tmp_path):
    monkeypatch.setenv("TACTILE_WORKBENCH_ROOT", str(tmp_path))
    assert paths.find_root() == tmp_path
    monkeypatch.delenv("TACTILE_WORKBENCH_ROOT")
    assert paths.find_root() == REPO
    # As installed from a wheel: no models around the package, so its own copy.
    monkeypatch.setattr(paths, "is_model_root", lambda path: False)
    assert paths.find_root() == paths.bundled_root() == Path(workbench.__file__).resolve().parent / "assets"


def test_a_folder_without_every_model_is_no_model_root(tmp_path):
    for marker in paths._MARKERS[:-1]:
        (tmp_path / marker).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / marker).write_text("")
    assert not paths.is_model_root(tmp_path)
    (tmp_path / paths._MARKERS[-1]).parent.mkdir(parents=True)
    (tmp_path / paths._MARKERS[-1]).write_text("")
    assert paths.is_model_root(tmp_path)


def _wheel_files() -> dict[str, set[Path]]:
    """The repository files the wheel carries, by the folder they come from (what setuptools' globs select)."""
    carried: dict[str, set[Path]] = {}
    for package, patterns in PYPROJECT["package-data"].items():
        folder = PYPROJECT["package-dir"][package]
        carried[folder] = {f for pattern in patterns for f in (REPO / folder).glob(pattern) if f.is_file()}
    return carried


def test_the_wheel_keeps_the_repository_layout_under_workbench_assets():
    """paths.py reads the wheel's copy with the repository's relative paths: the mapping must preserve them."""
    mapping = dict(PYPROJECT["package-dir"])
    assert mapping.pop("workbench.web") == "web"  # the UI's code, shipped inside the one top-level package
    assert set(mapping) == set(PYPROJECT["package-data"]) and set(mapping) <= set(PYPROJECT["packages"])
    for package, folder in mapping.items():
        assert package == "workbench.assets." + folder.replace("/", "."), (package, folder)
    assert {folder.split("/")[0] for folder in mapping.values()} == {"urdf", "objects_ycb", "data"}


def test_the_wheel_carries_every_file_a_run_reads():
    carried = set().union(*_wheel_files().values())
    needed = {paths.HAND_URDF, paths.URDF_DIR / "fingertip_taxels.csv", paths.CATALOG,
              paths.STABLE_GRASP_DIR / "gmm.json", paths.STABLE_GRASP_DIR / "demonstrations.csv"}
    for mesh in ET.parse(paths.HAND_URDF).getroot().iter("mesh"):  # the hand's visual meshes (the web UI)
        needed.add((paths.HAND_URDF.parent / mesh.get("filename")).resolve())
    for spec in load_catalog():
        needed |= {spec.mesh_path, spec.urdf_path}
        for mesh in ET.parse(spec.urdf_path).getroot().iter("mesh"):
            needed.add((spec.urdf_path.parent / mesh.get("filename")).resolve())
    needed = {Path(f).resolve() for f in needed}
    assert all(f.is_relative_to(REPO) for f in needed)
    missing = sorted(str(f.relative_to(REPO)) for f in needed - carried)
    assert not missing, f"pyproject.toml's package-data leaves out {missing}"


def test_the_wheel_carries_no_outputs(tmp_path):
    """Only the committed artefacts of data/: a developer's data/runs or data/reproduce stays out of the wheel."""
    carried = _wheel_files()
    assert set(carried) == {"urdf", "objects_ycb", "data/stable_grasp"}
    assert all(f.is_relative_to(REPO / "data" / "stable_grasp") for f in carried["data/stable_grasp"])


def test_outputs_default_to_the_current_directory_and_per_user_dirs(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "share"))
    assert paths.default_runs_dir() == tmp_path / "runs"
    assert paths.default_reproduce_dir() == tmp_path / "reproduce"
    assert paths.default_reproduce_dir(quick=True) == tmp_path / "reproduce-quick"
    assert paths.default_demonstrations_dir() == tmp_path / "stable_grasp"
    if sys.platform.startswith("linux"):
        assert paths.user_cache_dir() == tmp_path / "cache" / "tactile-workbench"
        assert paths.user_catalogs_dir() == tmp_path / "share" / "tactile-workbench" / "catalogs"
    assert list(tmp_path.iterdir()) == []  # the functions name folders; the writers create them


def test_the_commands_default_outputs_follow_the_current_directory(monkeypatch, tmp_path, capsys):
    from workbench.web.app import ServeConfig
    from workbench.protocol import demonstrate
    from workbench.learning import reproduce
    from workbench.commands.cli import main
    from workbench.protocol.stable_grasp import StableGraspModel

    monkeypatch.chdir(tmp_path)
    calls = {}
    def fake_reproduce(**kw):
        calls.setdefault("reproduce", []).append(kw)
        report = SimpleNamespace(to_text=lambda: "the report")
        timings = {"collection_s": 1.0, "n_rows": 0, "evaluation_s": 1.0}
        return reproduce.Reproduction(report=report, data={"reproduce": timings}, out=kw["out"])

    monkeypatch.setattr(reproduce, "reproduce", fake_reproduce)
    assert main(["reproduce", "--quick"]) == 0 and main(["reproduce"]) == 0
    assert [c["out"] for c in calls["reproduce"]] == [tmp_path / "reproduce-quick", tmp_path / "reproduce"]
    # reproduce labels its table as one collection's and names the command that replicates it
    printed = capsys.readouterr().out
    assert printed.count("One collection, seed 0:") == 2 and "workbench replicate" in printed

    def fake_demonstrate(**kw):
        calls["demonstrate"] = kw
        return pd.DataFrame({"stable": [True], "held": [True]}), StableGraspModel.load()

    monkeypatch.setattr(demonstrate, "demonstrate", fake_demonstrate)
    assert main(["demonstrate", "--objects", "golf_ball"]) == 0
    assert calls["demonstrate"]["out_csv"] == tmp_path / "stable_grasp" / "demonstrations.csv"
    assert calls["demonstrate"]["out_model"] == tmp_path / "stable_grasp" / "gmm.json"
    config = ServeConfig()
    assert config.runs_dir == tmp_path / "runs" and config.root == tmp_path


def _snapshot() -> dict[str, tuple[int, int]]:
    """Every file under the package and the model folders: (size, mtime_ns) by path.

    `__pycache__` is left out: bytecode is the interpreter's cache (pip compiles it when it installs a wheel;
    `.ci/wheel_smoke.sh` compares the installed package including it).
    """
    roots = {Path(workbench.__file__).resolve().parent, Path(web.__file__).resolve().parent}
    roots |= {paths.ROOT / name for name in ("urdf", "objects_ycb", "data")}
    found = {}
    for root in roots:
        for f in root.rglob("*"):
            if "__pycache__" not in f.parts:
                st = f.lstat()
                found[str(f)] = (st.st_size, st.st_mtime_ns)
    return found


@pytest.mark.slow
def test_no_command_writes_under_the_package(tmp_path):
    """trial, collect, evaluate, objects and serve's start-up, run from elsewhere, write only where they are told."""
    work = tmp_path / "work"
    work.mkdir()
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache"), "XDG_DATA_HOME": str(tmp_path / "share"),
           "MPLBACKEND": "Agg"}

    def workbench_cli(*args: str) -> None:
        done = subprocess.run([sys.executable, "-m", "workbench.commands.cli", *args], cwd=work, env=env,
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, f"workbench {' '.join(args)}: {done.stderr[-2000:]}"

    before = _snapshot()
    assert before, "nothing to watch"
    workbench_cli("objects")
    workbench_cli("trial", "--object", "tennis_ball", "--condition", "stabilized", "--seed", "1",
                  "--save", "series.parquet")
    workbench_cli("collect", "--objects", "tennis_ball,plum", "--trials", "5", "--conditions", "benchmark",
                  "--workers", "2", "--out", "runs/d.parquet", "--no-progress")
    workbench_cli("evaluate", "runs/d.parquet", "--out", "plots", "--json", "report.json", "--curve-repeats", "1")
    server = subprocess.Popen([sys.executable, "-m", "workbench.commands.cli", "serve", "--port", "0"], cwd=work,
                              env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line) for line in server.stdout], daemon=True).start()
    try:
        deadline = time.monotonic() + 120
        line = ""
        while "open http" not in line:
            assert server.poll() is None, "workbench serve exited before it was ready"
            try:
                line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                pytest.fail("workbench serve did not print its address within 120 s")
        assert re.search(r"open http://127\.0\.0\.1:\d+", line), line
    finally:
        server.send_signal(signal.SIGTERM)
        assert server.wait(timeout=60) == 0
    assert _snapshot() == before
    assert {p.name for p in work.iterdir()} == {"series.parquet", "runs", "plots", "report.json"}
    assert (work / "runs" / "d.parquet").is_file()
