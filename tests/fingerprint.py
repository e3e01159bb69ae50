"""Fingerprints of results, bit for bit, and the committed fingerprints they are checked against.

A refactor or speed-up must leave every trial's row and time series unchanged. The bit-identity tests
(tests/test_same_results.py, test_same_outputs.py, test_same_presentations.py) reduce what they run to SHA-256
digests here and compare them with tests/data/<name>.json. The digests are of exact bits: a float enters as
`float.hex`, a numeric array as its raw bytes with its kind and width, text as itself; a pandas column's dtype
name does not enter (a newer pandas may read the same strings into another dtype).

After a change that is meant to change results, write the fingerprints again and commit them with it:

    WORKBENCH_WRITE_FINGERPRINTS=1 python -m pytest -q tests/test_same_results.py tests/test_same_outputs.py \
        tests/test_same_presentations.py
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

DATA = Path(__file__).resolve().parent / "data"
#: Set (to anything but "" or "0") to write the fingerprints instead of checking them.
WRITE = os.environ.get("WORKBENCH_WRITE_FINGERPRINTS", "") not in ("", "0")
#: Columns and keys that are wall-clock times: they differ from run to run and are left out.
TIMINGS = frozenset({"wall_time_s", "step_time_s", "timings"})


def canonical(value: Any) -> Any:
    """`value` as JSON-able data whose text is the same exactly when its bits are (floats as `float.hex`)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value).hex() if not math.isnan(value) else "nan"
    if isinstance(value, str) or value is None:
        return value
    if isinstance(value, dict):
        return {str(k): canonical(v) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))}
    if isinstance(value, np.ndarray):
        return {"shape": list(value.shape), "sha256": array_digest(value)}
    if isinstance(value, (list, tuple)):
        return [canonical(v) for v in value]
    raise TypeError(f"no fingerprint for a {type(value).__name__}: {value!r}")


def digest(value: Any) -> str:
    """SHA-256 (hex) of `canonical(value)`."""
    text = json.dumps(canonical(value), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def array_digest(values: np.ndarray) -> str:
    """SHA-256 of an array's bits: numeric ones raw (with their kind and width), any other as text."""
    values = np.asarray(values)
    h = hashlib.sha256()
    if values.dtype.kind in "biuf":
        h.update(f"{values.dtype.kind}{values.dtype.itemsize}:".encode())
        h.update(np.ascontiguousarray(values).tobytes())
    else:
        h.update("\x00".join("<NA>" if v is None or v is pd.NA else str(v) for v in values.ravel()).encode())
    return h.hexdigest()


def frame_fingerprint(frame: pd.DataFrame, *, drop: frozenset = TIMINGS) -> dict:
    """Rows, column order and one digest per column (its first 16 hex digits) of a table (timing columns left
    out)."""
    columns = [c for c in frame.columns if c not in drop]
    return {"rows": len(frame), "columns": digest(columns),
            "values": {c: array_digest(frame[c].to_numpy())[:16] for c in columns}}


def trial_fingerprint(result) -> dict:
    """A `TrialResult`'s status, its dataset row (timings left out) and its series, if recorded."""
    row = {k: v for k, v in result.to_row().items() if k not in TIMINGS}
    out = {"status": result.status, "sim_time_s": canonical(result.sim_time_s), "row": digest(row)}
    if result.series is not None:
        out["series"] = frame_fingerprint(result.series)
    return out


def differences(expected: Any, actual: Any, where: str = "") -> list[str]:
    """Where two fingerprints differ, one line each ("" when they are the same)."""
    if isinstance(expected, dict) and isinstance(actual, dict):
        out = [f"{where}/{k}: missing" for k in expected if k not in actual]
        out += [f"{where}/{k}: not in the committed fingerprint" for k in actual if k not in expected]
        for k in expected:
            if k in actual:
                out += differences(expected[k], actual[k], f"{where}/{k}")
        return out
    return [] if expected == actual else [f"{where}: {expected!r} committed, {actual!r} now"]


def check(name: str, actual: dict) -> None:
    """Compare `actual` with tests/data/<name>.json (or write it when WORKBENCH_WRITE_FINGERPRINTS is set)."""
    path = DATA / f"{name}.json"
    if WRITE:
        DATA.mkdir(exist_ok=True)
        path.write_text(json.dumps(actual, indent=1, sort_keys=True) + "\n")
        return
    expected = json.loads(path.read_text())
    diff = differences(expected, json.loads(json.dumps(actual)))
    assert not diff, (f"{len(diff)} differences from {path.name} (a change of results; if it is meant, write the "
                      f"fingerprints again, tests/fingerprint.py says how):\n" + "\n".join(diff[:40]))
