"""The one atomic writer and the one JSON converter (workbench/core/atomic.py)."""

import enum
import json
import math
from pathlib import Path

import numpy as np
import pytest

from workbench.core.atomic import (
    TMP_SUFFIX,
    jsonable,
    write_atomic,
    write_bytes_atomic,
    write_json,
    write_report,
    write_text_atomic,
)


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "report.json"
    target.write_text("old")

    def half_then_fail(tmp: Path) -> None:
        tmp.write_text("half")
        raise RuntimeError("writer died")

    with pytest.raises(RuntimeError, match="writer died"):
        write_atomic(target, half_then_fail)
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["report.json"]


def test_writers_replace_the_content_and_create_parents(tmp_path):
    text = write_text_atomic(tmp_path / "a" / "b.txt", "θ\n")
    assert text.read_bytes() == "θ\n".encode("utf-8")
    raw = write_bytes_atomic(tmp_path / "c" / "d.bin", b"\x00\x01")
    assert raw.read_bytes() == b"\x00\x01"
    path = write_json({"x": [1, 2.5]}, tmp_path / "e" / "f.json")
    assert path.read_text() == json.dumps({"x": [1, 2.5]}, indent=2) + "\n"
    write_text_atomic(text, "new")
    assert text.read_text() == "new"
    assert not [p for p in tmp_path.rglob("*") if p.name.endswith(TMP_SUFFIX)]


def test_write_json_refuses_nan_and_keeps_the_old_file(tmp_path):
    path = write_json({"x": 1}, tmp_path / "r.json")
    with pytest.raises(ValueError):
        write_json({"x": math.nan}, path)
    assert json.loads(path.read_text()) == {"x": 1}


class _Colour(enum.Enum):
    RED = "red"


def test_jsonable_gives_plain_types():
    value = {1: (np.float64(0.5), np.int32(3), np.bool_(True)), "a": np.array([[1.0, np.nan]]),
             "s": frozenset({"b", "a"}), "p": Path("x") / "y", "e": _Colour.RED, "n": None, "inf": math.inf}
    out = jsonable(value)
    assert out == {"1": [0.5, 3, True], "a": [[1.0, None]], "s": ["a", "b"], "p": str(Path("x") / "y"),
                   "e": "red", "n": None, "inf": None}
    assert [type(v) for v in out["1"]] == [float, int, bool]
    json.dumps(out, allow_nan=False)


def test_jsonable_refuses_what_json_cannot_hold():
    with pytest.raises(TypeError, match="cannot write object"):
        jsonable({"x": object()})
    with pytest.raises(TypeError, match="cannot write object"):
        json.dumps({"x": object()}, default=jsonable)


def test_a_report_is_its_text_json_and_plots_written_in_that_order_each_path_printed(tmp_path, capsys):
    def plots(data, out):
        assert (out / "r.txt").exists() and (out / "r.json").exists()  # the plots come last
        return [write_bytes_atomic(out / f"{name}.png", b"png") for name in data["plots"]]

    out = tmp_path / "new" / "dir"
    written = write_report(out, text_name="r.txt", text="the report", json_name="r.json",
                           data={"plots": ["a", "b"]}, plots=plots)
    assert written == [out / "r.txt", out / "r.json", out / "a.png", out / "b.png"]
    assert (out / "r.txt").read_text() == "the report\n" and json.loads((out / "r.json").read_text()) == {"plots": ["a", "b"]}
    assert capsys.readouterr().out == "".join(f"wrote {p}\n" for p in written)
    assert write_report(out, text_name="r.txt", text="again", json_name="r.json", data={"plots": []}, plots=plots,
                        echo=False) == [out / "r.txt", out / "r.json"]
    assert capsys.readouterr().out == "" and (out / "r.txt").read_text() == "again\n"
