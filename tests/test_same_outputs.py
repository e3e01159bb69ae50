"""Same seed, same outputs: a small collection, its evaluation, analysis and resume against their committed
fingerprints (tests/data/same_outputs.json).

Runs, as a user does (`python -m workbench.commands.cli`, one worker): `workbench collect` (tennis ball and foam
brick, both conditions, 4 trials each, seed 5, --csv --series), `workbench evaluate` (--json, plots, 2 curve
repeats), `workbench analyze` (--out) and the same collect again (a full resume). Fingerprinted: the dataset and
series tables (values and column order), the manifest (without `environment`, which names the machine), the
CSV, every part file's name and content, the evaluation's JSON, the analysis' text and JSON, the plots' names,
and every command's stdout and stderr. Wall times (`wall_time_s`, `step_time_s`, the reports' "timings", "N s"
in printed text), the reports' provenance (the commit, the machine), the temporary folder and PyBullet's
build-time banner are left out.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

from fingerprint import TIMINGS, check, digest, frame_fingerprint

COLLECT = ["collect", "--objects", "tennis_ball,foam_brick", "--trials", "4", "--conditions", "stabilized,benchmark",
           "--out", "d.parquet", "--workers", "1", "--seed", "5", "--no-progress"]
COMMANDS = {
    "collect": COLLECT + ["--csv", "--series"],
    "evaluate": ["evaluate", "d.parquet", "--json", "eval.json", "--curve-repeats", "2", "--out", "plots"],
    "analyze": ["analyze", "d.parquet", "--out", "analysis"],
    "resume": COLLECT,
}


def _text(text: str, root: Path) -> str:
    """Printed text without the folder, PyBullet's banner, wall times and rates."""
    text = text.replace(str(root), "DIR")
    text = "".join(line for line in text.splitlines(True) if not line.startswith("pybullet build time"))
    # the reports' provenance block names the commit and the machine, not a result
    text = re.sub(r"^Provenance\n(  .*\n?)*", "", text, flags=re.MULTILINE)
    text = re.sub(r"\d+\.\d+ s\b", "T s", text)
    return re.sub(r"[\d.]+ trials/s", "R trials/s", text)


def _without_timings(data):
    if isinstance(data, dict):
        return {k: _without_timings(v) for k, v in data.items() if k not in TIMINGS and k != "provenance"}
    if isinstance(data, list):
        return [_without_timings(v) for v in data]
    return data


def _json(path: Path, root: Path):
    return _without_timings(json.loads(path.read_text().replace(str(root), "DIR")))


def outputs(root: Path) -> dict:
    """The fingerprint of everything the commands wrote and printed in `root`."""
    out: dict = {}
    for name in ("d.parquet", "d_series.parquet"):
        out[name] = frame_fingerprint(pd.read_parquet(root / name))
        metadata = {k.decode(): v.decode() for k, v in (pq.read_schema(root / name).metadata or {}).items()}
        manifest = {k: (v if k == "pandas" else json.loads(v)) for k, v in metadata.items()}
        manifest.pop("pandas", None)  # pandas' own record of its version and index layout
        for value in manifest.values():
            if isinstance(value, dict):
                value.pop("environment", None)
        out[f"{name} metadata"] = digest(manifest)
    out["d.csv"] = frame_fingerprint(pd.read_csv(root / "d.csv", dtype=str))
    parts = sorted(p.name for p in (root / "d.parquet.parts").iterdir())
    out["part names"] = parts
    out["part files (JSON)"] = {n: digest(_json(root / "d.parquet.parts" / n, root)) for n in parts
                                if n.endswith(".json") and n != "manifest.json"}
    out["eval.json"] = digest(_json(root / "eval.json", root))
    out["analysis/analysis.txt"] = digest(_text((root / "analysis" / "analysis.txt").read_text(), root))
    out["analysis/analysis.json"] = digest(_json(root / "analysis" / "analysis.json", root))
    out["plot names"] = sorted(p.name for p in (root / "plots").iterdir())
    for command in COMMANDS:
        for stream in ("out", "err"):
            out[f"{command} std{stream}"] = digest(_text((root / f"{command}.{stream}").read_text(), root))
    return out


@pytest.mark.slow
def test_a_collection_its_evaluation_analysis_and_resume_are_bit_identical(tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg")
    for name, argv in COMMANDS.items():
        done = subprocess.run([sys.executable, "-m", "workbench.commands.cli", *argv], env=env, cwd=tmp_path,
                              capture_output=True, text=True, timeout=900)
        (tmp_path / f"{name}.out").write_text(done.stdout)
        (tmp_path / f"{name}.err").write_text(done.stderr)
        assert done.returncode == 0, f"workbench {' '.join(argv)}:\n{done.stderr[-2000:]}"
    check("same_outputs", outputs(tmp_path))
