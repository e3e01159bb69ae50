#!/usr/bin/env bash
# CI: the package as a user gets it. Builds the wheel from the checkout's tracked files, installs it with its
# dependencies from the package index (pip's cache is reused; no --system-site-packages, so a missing
# dependency fails here) into a fresh virtual environment outside the checkout, and from an empty directory runs
# `workbench --version`, a trial, a tiny collection and `workbench serve`'s start-up. Then checks that the wheel
# carried every model file unchanged and that nothing was written under the installed packages.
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
if ! "$venv_python" - "$port" "$server_pid" <<'EOF'
import os
import sys
import time
import urllib.request

port, pid = int(sys.argv[1]), int(sys.argv[2])
deadline = time.monotonic() + 120
while time.monotonic() < deadline:
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=5) as response:
            assert response.status == 200 and b"<html" in response.read(4096).lower()
            print(f"wheel smoke: workbench serve answers HTTP 200 on 127.0.0.1:{port}")
            sys.exit(0)
    except OSError:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            sys.exit("workbench serve exited before answering")
        time.sleep(0.5)
sys.exit("workbench serve did not answer within 120 s")
EOF
then
    cat "$work/serve.log" >&2
    exit 1
fi
kill -TERM "$server_pid"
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
