"""Objects added from the browser (`web/uploads.py`): an uploaded mesh becomes an object of the server's own user
catalog with the same checks as `workbench objects add`, only when the server allows it and under its size
limit, and the running trial worker finds it."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest
import trimesh

from conftest import IdleWorker
from workbench.web.uploads import UploadSettings, add_uploaded_object, parse_mass_g, upload_dir
from workbench.core.errors import AccessError, CatalogError, ConfigError, LimitError

ON = UploadSettings(allowed=True, max_upload_mb=1.0)


def box_stl(extents_mm=(40.0, 40.0, 40.0)) -> bytes:
    buf = io.BytesIO()
    trimesh.creation.box(extents=extents_mm).export(buf, file_type="stl")
    return buf.getvalue()


def _add(folder: Path, settings: UploadSettings = ON, **kw):
    args = dict(filename="cube.stl", content=box_stl(), key="my_cube", mass_kg=0.05, softness="hard", scale=0.001)
    args.update(kw)
    return add_uploaded_object(folder, settings, **args)


def test_an_uploaded_box_becomes_a_mesh_object_of_the_server_catalog(tmp_path):
    folder = upload_dir(tmp_path)
    assert folder == tmp_path.resolve() / "uploaded_objects"
    spec, geometry, file = _add(folder, filename="../../etc/Cube.STL")  # only the suffix of the name is used
    assert file == folder / "catalog.json" and spec.key == "my_cube" and spec.shape == "mesh"
    assert sorted(p.name for p in (folder / "uploads").iterdir()) == ["my_cube.stl"]
    assert geometry.dims_m == pytest.approx((0.04, 0.04, 0.04), abs=1e-6)
    entries = json.loads(file.read_text())["objects"]
    assert [e["key"] for e in entries] == ["my_cube"] and entries[0]["scale"] == 0.001
    spec2, _, _ = _add(folder, key="my_cube_2", softness="soft", mass_kg=0.02)  # the catalog grows
    assert [e["key"] for e in json.loads(file.read_text())["objects"]] == ["my_cube", "my_cube_2"]
    assert spec2.softness == "soft"


def test_uploads_are_refused_when_off_too_large_or_not_a_mesh_and_leave_nothing(tmp_path):
    folder = upload_dir(tmp_path)
    with pytest.raises(AccessError, match="--allow-upload"):
        _add(folder, UploadSettings())
    with pytest.raises(LimitError, match=r"accepts mesh files up to 0.0005 MB \(--max-upload-mb\)"):
        _add(folder, UploadSettings(allowed=True, max_upload_mb=0.0005))
    with pytest.raises(CatalogError, match="not a mesh file trimesh reads; expected one ending in .obj"):
        _add(folder, filename="notes.txt")
    with pytest.raises(CatalogError, match="is empty"):
        _add(folder, content=b"")
    with pytest.raises(CatalogError, match="field 'key'"):
        _add(folder, key="../evil")
    with pytest.raises(CatalogError, match="clashes with the built-in object 'tennis_ball'"):
        _add(folder, key="tennis_ball")
    with pytest.raises(CatalogError):
        _add(folder, content=b"solid nothing\nendsolid nothing\n")  # readable as STL, but no surface
    with pytest.raises(CatalogError, match="too large"):
        _add(folder, scale=0.01)  # a 40 cm cube
    assert not folder.exists()  # every refusal left nothing behind
    _add(folder)
    with pytest.raises(CatalogError, match="already there; choose another key"):
        _add(folder)
    assert sorted(p.name for p in (folder / "uploads").iterdir()) == ["my_cube.stl"]


def test_upload_settings_and_mass_are_checked():
    with pytest.raises(ConfigError, match="max_upload_mb"):
        UploadSettings(max_upload_mb=0)
    assert UploadSettings().allowed is False and UploadSettings().max_upload_mb == 20.0
    assert parse_mass_g("57") == pytest.approx(0.057)
    for bad in ("", "abc", "-3", "0", "nan"):
        with pytest.raises(ConfigError, match="mass must be"):
            parse_mass_g(bad)


def test_serve_options_and_no_upload_together_with_a_catalog(tmp_path):
    import argparse

    from workbench.commands.serve import configure as configure_serve, shared_machine_settings
    from workbench.web.app import ServeConfig
    from workbench.protocol.trial import TrialConfig

    parser = argparse.ArgumentParser()
    configure_serve(parser)
    settings = shared_machine_settings(parser.parse_args(["--allow-upload", "--max-upload-mb", "5"]))
    assert settings["uploads"] == UploadSettings(allowed=True, max_upload_mb=5.0)
    assert shared_machine_settings(parser.parse_args([]))["uploads"] == UploadSettings()
    (tmp_path / "cat").mkdir()
    (tmp_path / "cat" / "catalog.json").write_text('{"format": 1, "objects": []}')
    with pytest.raises(ConfigError, match="either --allow-upload or --catalog"):
        ServeConfig(port=0, runs_dir=tmp_path, uploads=ON, trial_config=TrialConfig(catalog=str(tmp_path / "cat")))


@pytest.mark.slow
def test_the_running_worker_runs_a_trial_on_an_uploaded_object(tmp_path):
    from workbench.web.app import ServeConfig, WorkbenchApp
    from workbench.web.trial_worker import TrialRecording, TrialRequest

    app = WorkbenchApp(ServeConfig(port=0, runs_dir=tmp_path, uploads=ON))
    try:
        assert app.worker.wait_ready(90) and app.trial_config is None
        pid = app.worker.pid
        spec, _ = app.add_object(filename="cube.stl", content=box_stl(), key="my_cube", mass_kg=0.05,
                                 softness="hard", scale=0.001)
        assert "my_cube" in app.catalog.keys
        assert app.trial_config.catalog == str(upload_dir(tmp_path) / "catalog.json")
        assert "--config" in app._collect_args()  # batches get the upload catalog too
        rec = TrialRecording(TrialRequest("my_cube", "benchmark", 0, request_id=1))
        app.worker.run(rec)
        assert rec.wait_done(240)
        assert rec.status != "error", rec.message  # the worker found the object (an unknown key is an error)
        assert len(rec) > 10 and app.worker.pid == pid  # the same process, not restarted
    finally:
        app.close()
    # a new server on the same runs directory offers the uploaded objects again
    app = WorkbenchApp(ServeConfig(port=0, runs_dir=tmp_path, uploads=ON), worker=IdleWorker())
    try:
        assert "my_cube" in app.catalog.keys
    finally:
        app.close()
