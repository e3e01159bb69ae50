"""Do two checkouts give the same outputs? A small collection, its evaluation, analysis and resume, compared.

    python docs/scripts/same_outputs.py BEFORE_CHECKOUT AFTER_CHECKOUT [--objects tennis_ball,foam_brick] [--trials 4]

Runs, with each checkout first on PYTHONPATH (one worker, nice 10): `workbench collect` (both conditions, --csv
--series), `workbench evaluate` (--json, plots, 2 curve repeats), `workbench analyze` (--out) and the same collect
again (a full resume). Then compares: the dataset and series tables (values, dtypes, column order) and their
Parquet schema metadata (the manifest), the CSV, every part file, the evaluation's JSON, the analysis' text and
JSON, the plots' names, and every command's stdout and stderr. Wall times (`wall_time_s`, `step_time_s`, the
reports' "timings", "N s" in printed text) and the temporary paths are left out; PyBullet's build-time banner
too (a checkout may print it, the other not). Prints one line per comparison and exits 1 if any differs.
Used for the refactors of issue 13: they must leave every output bit-identical.
"""

from __future__ import annotations

import argparse
import difflib
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq

TIMING_COLUMNS = ("wall_time_s", "step_time_s")


def run(checkout: Path, out: Path, objects: str, trials: int) -> None:
    """The commands, with `checkout` first on the path; stdout/stderr of each into `out`."""
    env = dict(os.environ, PYTHONPATH=str(checkout))
    data = out / "d.parquet"
    collect = ["collect", "--objects", objects, "--trials", str(trials), "--conditions", "stabilized,benchmark",
               "--out", str(data), "--workers", "1", "--seed", "5", "--no-progress"]
    commands = {
        "collect": collect + ["--csv", "--series"],
        "evaluate": ["evaluate", str(data), "--json", str(out / "eval.json"), "--curve-repeats", "2",
                     "--out", str(out / "plots")],
        "analyze": ["analyze", str(data), "--out", str(out / "analysis")],
        "resume": collect,
    }
    for name, argv in commands.items():
        done = subprocess.run(["nice", "-n", "10", sys.executable, "-m", "workbench.commands.cli", *argv], env=env,
                              capture_output=True, text=True, cwd=out)
        (out / f"{name}.out").write_text(done.stdout)
        (out / f"{name}.err").write_text(done.stderr)


def _text(path: Path, root: Path) -> str:
    text = path.read_text().replace(str(root), "DIR")
    text = "".join(line for line in text.splitlines(True) if not line.startswith("pybullet build time"))
    text = re.sub(r"\d+\.\d+ s\b", "T s", text)
    return re.sub(r"[\d.]+ trials/s", "R trials/s", text)


def _without_timings(raw: str) -> str:
    data = json.loads(raw)
    for d in (data, data.get("row") if isinstance(data, dict) else None):
        if isinstance(d, dict):
            for key in (*TIMING_COLUMNS, "timings"):
                d.pop(key, None)
    return json.dumps(data, sort_keys=True)


def compare(a: Path, b: Path) -> list[tuple[str, bool, str]]:
    """(what, same, detail) for every output."""
    results = []
    for name in ("d.parquet", "d_series.parquet"):
        fa, fb = pd.read_parquet(a / name), pd.read_parquet(b / name)
        drop = [c for c in TIMING_COLUMNS if c in fa.columns]
        fa, fb = fa.drop(columns=drop), fb.drop(columns=drop)
        same = list(fa.columns) == list(fb.columns) and fa.dtypes.equals(fb.dtypes) and fa.equals(fb)
        results.append((f"{name} table", same, ""))
        results.append((f"{name} metadata", pq.read_schema(a / name).metadata == pq.read_schema(b / name).metadata, ""))
    ca, cb = (pd.read_csv(p / "d.csv", dtype=str).drop(columns=list(TIMING_COLUMNS)) for p in (a, b))
    results.append(("d.csv", list(ca.columns) == list(cb.columns) and ca.equals(cb), ""))
    parts_a = sorted(p.name for p in (a / "d.parquet.parts").iterdir())
    parts_b = sorted(p.name for p in (b / "d.parquet.parts").iterdir())
    results.append(("part names", parts_a == parts_b, ""))
    rows = [n for n in parts_a if n.endswith(".json")]
    results.append(("part files (JSON)", all(
        _without_timings((a / "d.parquet.parts" / n).read_text()) == _without_timings((b / "d.parquet.parts" / n).read_text())
        for n in rows if (b / "d.parquet.parts" / n).exists()), ""))
    ja = _without_timings((a / "eval.json").read_text().replace(str(a), "DIR"))
    jb = _without_timings((b / "eval.json").read_text().replace(str(b), "DIR"))
    results.append(("eval.json", ja == jb, ""))
    for name in ("analysis.txt", "analysis.json"):
        results.append((f"analysis/{name}", _text(a / "analysis" / name, a) == _text(b / "analysis" / name, b), ""))
    results.append(("plot names", sorted(p.name for p in (a / "plots").iterdir())
                    == sorted(p.name for p in (b / "plots").iterdir()), ""))
    for command in ("collect", "evaluate", "analyze", "resume"):
        for stream in ("out", "err"):
            ta, tb = _text(a / f"{command}.{stream}", a), _text(b / f"{command}.{stream}", b)
            diff = "".join(list(difflib.unified_diff(ta.splitlines(True), tb.splitlines(True)))[:20])
            results.append((f"{command} std{stream}", ta == tb, diff))
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path, help="a checkout (its folder goes first on PYTHONPATH)")
    parser.add_argument("after", type=Path, help="the other checkout")
    parser.add_argument("--objects", default="tennis_ball,foam_brick", help="comma-separated object keys")
    parser.add_argument("--trials", type=int, default=4, help="trials per object and condition")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="same-outputs-") as tmp:
        outs = []
        for label, checkout in (("before", args.before), ("after", args.after)):
            out = Path(tmp) / label
            out.mkdir()
            run(checkout.resolve(), out, args.objects, args.trials)
            outs.append(out)
        results = compare(*outs)
    for what, same, detail in results:
        print(f"{'same   ' if same else 'DIFFERS'} {what}")
        if detail and not same:
            print(detail)
    differ = sum(not same for _, same, _ in results)
    print(f"{len(results) - differ} of {len(results)} outputs the same")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
