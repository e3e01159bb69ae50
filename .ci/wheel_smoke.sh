#!/usr/bin/env bash
# CI: the package as a user gets it. Builds the wheel from the checkout's tracked files, checks that it installs
# one top-level package, `workbench` (the UI inside it, once; every package of the checkout), installs it with its
# dependencies from the package index (pip's cache is reused; no --system-site-packages, so a missing
# dependency fails here) into a fresh virtual environment outside the checkout, and from an empty directory runs
# `workbench --version`, a trial, a tiny collection and `workbench serve` (on 127.0.0.1 and a free port: its page
# is fetched, then it is stopped, each bounded in time). Then checks that the wheel carried every model file
# unchanged and that nothing was written under the installed packages.
#   bash .ci/wheel_smoke.sh      (alone, or from .ci/run after pytest)
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
python="${PYTHON:-python}"
work="$(mktemp -d -t workbench-wheel-XXXXXX)"
server_pid=""
cleanup() {
    if [ -n "$server_pid" ]; then kill "$server_pid" 2>/dev/null || true; wait "$server_pid" 2>/dev/null || true; fi
    rm -rf "$work"
}
trap cleanup EXIT
started=$(date +%s)
step() { echo "wheel smoke [$(( $(date +%s) - started )) s]: $*"; }

# The user's shell, not the developer's: no checkout on the path, no model root override.
unset PYTHONPATH TACTILE_WORKBENCH_ROOT
export MPLBACKEND=Agg

step "copy the tracked files and build the wheel"
mkdir -p "$work/src" "$work/dist" "$work/run"
if git -C "$repo" rev-parse --is-inside-work-tree >/dev/null 2>&1; then
    # Tracked files only (as they are in the work tree): what a clone holds, no stale build/ or outputs.
    git -C "$repo" ls-files -z | tar -C "$repo" --null -T - -cf - | tar -C "$work/src" -xf -
else
    cp -r "$repo/." "$work/src"
    rm -rf "$work/src/build" "$work/src"/*.egg-info
fi
"$python" -m pip wheel --no-deps --disable-pip-version-check -q -w "$work/dist" "$work/src"
wheel="$(ls "$work/dist"/*.whl)"
step "built $(basename "$wheel") ($(du -k "$wheel" | cut -f1) KiB)"

# One top-level package, `workbench`: the UI's web/ inside it as workbench/web/ (pyproject's package-dir), once
# (workbench/web is a symlink to ../web in the checkout), every package of the checkout there, nothing else at the top.
"$python" - "$wheel" "$work/src" <<'EOF'
import csv
import io
import sys
import zipfile
from collections import Counter
from pathlib import Path

wheel, src = Path(sys.argv[1]), Path(sys.argv[2])
with zipfile.ZipFile(wheel) as z:
    names = z.namelist()
    info = next(n.rsplit("/", 1)[0] for n in names if n.endswith(".dist-info/RECORD"))
    record = [row[0] for row in csv.reader(io.TextIOWrapper(z.open(f"{info}/RECORD"), encoding="utf-8")) if row]
    top_level = z.read(f"{info}/top_level.txt").decode().split()
assert top_level == ["workbench"], f"top_level.txt names {top_level}, expected only workbench"
tops = {n.split("/")[0] for n in record if not n.startswith(info + "/")}
assert tops == {"workbench"}, f"the wheel installs {sorted(tops)} at the top, expected only workbench"
twice = [n for n, k in Counter(record).items() if k > 1]
assert not twice and sorted(record) == sorted(names), f"RECORD lists {twice or 'other files than the wheel holds'}"
ui = {n.removeprefix("workbench/web/") for n in record if n.startswith("workbench/web/") and n.endswith(".py")}
checkout = {f.relative_to(src / "web").as_posix() for f in (src / "web").rglob("*.py")}
assert ui == checkout, f"workbench/web/ in the wheel differs from web/: {sorted(ui ^ checkout)}"
packages = {f.parent.relative_to(src).as_posix()
            for top in ("workbench", "web") for f in (src / top).rglob("__init__.py")
            if not f.parent.relative_to(src).is_relative_to("workbench/web")}
carried = {n.rsplit("/", 1)[0] for n in record if n.endswith("/__init__.py")}
missing = sorted(p for p in packages if ("workbench/" + p if p.split("/")[0] == "web" else p) not in carried)
assert not missing, f"the wheel lacks the package(s) {missing} (pyproject.toml's [tool.setuptools] packages)"
print(f"wheel smoke: one top-level package, workbench ({len(record)} files, {len(ui)} of them the UI's, "
      f"{len(carried)} packages)")
EOF

step "install it into a fresh virtual environment"
"$python" -m venv "$work/venv"
venv_python="$work/venv/bin/python"
"$venv_python" -m pip install -q --disable-pip-version-check "$wheel"
workbench="$work/venv/bin/workbench"
step "installed"

# The workbench's per-user directories in $work (set after pip, whose cache lives there too and is reused).
export XDG_CACHE_HOME="$work/xdg-cache" XDG_DATA_HOME="$work/xdg-data"
cd "$work/run"
version="$("$workbench" --version)"
expected="workbench $(basename "$wheel" | cut -d- -f2)"
[ "$version" = "$expected" ] || { echo "workbench --version printed '$version', expected '$expected'" >&2; exit 1; }
step "$version"

# The models are read from the installed package, and they are the repository's files, byte for byte.
"$venv_python" - "$repo" <<'EOF'
import sys
from pathlib import Path

import workbench.web as web
import workbench
from workbench.core import paths

repo = Path(sys.argv[1])
site = Path(workbench.__file__).resolve().parent
assert paths.ROOT == paths.bundled_root() == site / "assets", (paths.ROOT, site)
assert Path(web.__file__).resolve().is_relative_to(site.parent), web.__file__
expected = [f for pattern in ("urdf/*.urdf", "urdf/*.csv", "urdf/README.md", "objects_ycb/catalog.json",
                              "objects_ycb/README.md", "objects_ycb/meshes/*.obj", "objects_ycb/urdf/*.urdf",
                              "data/stable_grasp/*") for f in sorted(repo.glob(pattern))]
assert len(expected) > 60, f"only {len(expected)} model files found in {repo}"
for source in expected:
    rel = source.relative_to(repo)
    copy = paths.ROOT / rel
    assert copy.is_file(), f"the wheel lacks {rel}"
    assert copy.read_bytes() == source.read_bytes(), f"the wheel's {rel} differs from the repository's"
print(f"wheel smoke: {len(expected)} model files carried by the wheel, equal to the repository's")
EOF

# Everything under the installed packages, to compare after the commands (pip compiled the bytecode already).
snapshot() { "$venv_python" - <<'EOF'
from pathlib import Path

import workbench.web as web
import workbench

for pkg in (workbench, web):
    root = Path(pkg.__file__).resolve().parent
    for f in sorted(root.rglob("*")):
        st = f.lstat()
        print(f.relative_to(root.parent), st.st_size, st.st_mtime_ns)
EOF
}
snapshot > "$work/before.txt"

step "a trial"
"$workbench" trial --object tennis_ball --condition stabilized --seed 1

step "a tiny collection"
"$workbench" collect --objects tennis_ball,golf_ball --trials 1 --conditions stabilized --workers 1 \
    --out runs/tiny.parquet --no-progress
[ -f runs/tiny.parquet ] || { echo "collect did not write runs/tiny.parquet in the current directory" >&2; exit 1; }

step "workbench serve's start-up"
port="$("$venv_python" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
"$workbench" serve --host 127.0.0.1 --port "$port" > "$work/serve.log" 2>&1 &
server_pid=$!
# Ready when it has printed its address ("workbench serve: open URL ...") and that page answers, within 120 s.
if ! "$venv_python" - "$port" "$server_pid" "$work/serve.log" <<'EOF'
import os
import re
import sys
import time
import urllib.request
from pathlib import Path

port, pid, log = int(sys.argv[1]), int(sys.argv[2]), Path(sys.argv[3])
deadline = time.monotonic() + 120
while time.monotonic() < deadline:
    found = re.search(r"^workbench serve: open (http://\S+)", log.read_text(errors="replace"), flags=re.MULTILINE)
    url = found.group(1) if found else None
    if url is not None:
        assert url == f"http://127.0.0.1:{port}", f"workbench serve printed {url}, expected http://127.0.0.1:{port}"
        try:
            with urllib.request.urlopen(url + "/", timeout=5) as response:
                assert response.status == 200 and b"<html" in response.read(4096).lower()
                print(f"wheel smoke: workbench serve printed {url} and answers HTTP 200 there")
                sys.exit(0)
        except OSError:
            pass
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        sys.exit("workbench serve exited before answering")
    time.sleep(0.5)
sys.exit("workbench serve did not print its address and answer there within 120 s")
EOF
then
    cat "$work/serve.log" >&2
    exit 1
fi
kill -TERM "$server_pid"
# bounded: a server still running 60 s after SIGTERM is killed, and fails the smoke below
for _ in $(seq 120); do kill -0 "$server_pid" 2>/dev/null || break; sleep 0.5; done
if kill -0 "$server_pid" 2>/dev/null; then
    echo "workbench serve did not stop within 60 s of SIGTERM" >&2
    kill -KILL "$server_pid" 2>/dev/null || true
fi
set +e; wait "$server_pid"; rc=$?; set -e
server_pid=""
if [ "$rc" -ne 0 ]; then
    echo "workbench serve exited with status $rc after SIGTERM" >&2
    cat "$work/serve.log" >&2
    exit 1
fi
grep -q "workbench serve: stopped" "$work/serve.log" || { cat "$work/serve.log" >&2; exit 1; }

snapshot > "$work/after.txt"
if ! diff -u "$work/before.txt" "$work/after.txt"; then
    echo "the commands above wrote under the installed package (diff above)" >&2
    exit 1
fi
step "passed: nothing written under the installed package"
