"""PyBullet's build-time banner never reaches the user's terminal (workbench/core/bullet.py)."""

import subprocess
import sys

import pytest

BANNER = "pybullet build time"


def _run(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *argv], capture_output=True, text=True, timeout=300)


def test_bare_pybullet_prints_the_banner_so_the_check_below_can_fail():
    done = _run("-c", "import pybullet")
    assert done.returncode == 0 and BANNER in done.stderr + done.stdout


@pytest.mark.slow
def test_a_command_that_imports_pybullet_prints_no_banner():
    done = _run("-c", "import sys; import workbench.protocol.trial; "
                      "assert 'pybullet' in sys.modules, 'workbench.protocol.trial no longer imports pybullet'; "
                      "from workbench.commands.cli import main; sys.exit(main(['trial', '--help']))")
    assert done.returncode == 0, done.stderr
    assert "usage: workbench trial" in done.stdout
    assert BANNER not in done.stderr + done.stdout


def test_output_after_the_quiet_import_still_reaches_stdout_and_stderr():
    code = ("import os, sys; print('before-out'); print('before-err', file=sys.stderr); "
            "from workbench.core.bullet import pybullet; print('after-out'); print('after-err', file=sys.stderr); "
            "os.write(1, b'fd-out\\n'); os.write(2, b'fd-err\\n'); "
            "print(pybullet.connect(pybullet.DIRECT) >= 0)")
    done = _run("-c", code)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["before-out", "after-out", "fd-out", "True"]
    assert done.stderr.split() == ["before-err", "after-err", "fd-err"]


@pytest.mark.slow
def test_a_parallel_collection_prints_no_banner_from_its_workers(tmp_path):
    out = tmp_path / "d.parquet"
    done = _run("-m", "workbench.commands.cli", "collect", "--objects", "tennis_ball", "--trials", "1",
                "--conditions", "stabilized,benchmark", "--workers", "2", "--out", str(out), "--no-progress")
    assert done.returncode == 0, done.stderr
    assert out.exists() and "2 trials (ok" in done.stdout
    assert BANNER not in done.stderr + done.stdout


def test_no_module_imports_pybullet_but_through_workbench_bullet():
    import re
    from pathlib import Path

    repo = Path(__file__).resolve().parent.parent
    direct = re.compile(r"^\s*(import pybullet\b|from pybullet\b)", re.M)
    offenders = [str(p.relative_to(repo)) for folder in ("workbench", "web") for p in sorted((repo / folder).glob("*.py"))
                 if p.name != "bullet.py" and direct.search(p.read_text(encoding="utf-8"))]
    assert not offenders, f"import PyBullet through `from workbench.core.bullet import pybullet as p` in {offenders}"
