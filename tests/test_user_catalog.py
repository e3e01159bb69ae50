"""A user catalog (`--catalog DIR`) extends the built-in set and reaches every trial, in any process."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from workbench.core import paths
from workbench.commands.cli import main
from workbench.data.dataset import collect, read_dataset
from workbench.core.errors import CatalogError, UnknownObjectError
from workbench.objects.catalog import load_catalog, open_catalog
from workbench.protocol.trial import TrialConfig, run_trial


def user_catalog(folder: Path, key: str = "my_plum", like: str = "plum") -> Path:
    """A catalog folder with one primitive object: a copy of a built-in one under another key."""
    entry = dict(next(e for e in json.loads(paths.CATALOG.read_text())["objects"] if e["key"] == like))
    entry.update(key=key, name=key.replace("_", " "))
    for name in ("mesh", "urdf"):  # absolute: resolved against the user folder otherwise
        entry[name] = str((paths.CATALOG.parent / entry[name]).resolve())
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "catalog.json").write_text(json.dumps({"format": 1, "objects": [entry]}))
    return folder


def test_user_catalog_extends_the_builtin_set(tmp_path):
    catalog = open_catalog(user_catalog(tmp_path / "cat"))
    assert catalog.keys == (*load_catalog().keys, "my_plum")
    assert catalog.path == (tmp_path / "cat" / "catalog.json").resolve()
    assert open_catalog(None) is load_catalog() and open_catalog(paths.CATALOG) is load_catalog()
    with pytest.raises(CatalogError, match=r"object 'plum', field 'key': clashes with the built-in object 'plum'"):
        open_catalog(user_catalog(tmp_path / "clash", key="plum"))
    with pytest.raises(CatalogError, match="catalog file not found"):
        open_catalog(tmp_path / "nowhere")


@pytest.mark.slow
def test_the_trial_uses_the_given_catalog(tmp_path):
    folder = user_catalog(tmp_path / "cat")
    with pytest.raises(UnknownObjectError, match="unknown object 'my_plum'"):
        run_trial("my_plum", "benchmark", 1)  # the built-in set alone does not know it
    config = TrialConfig(catalog=str(folder))
    assert config.catalog == str((folder / "catalog.json").resolve())
    assert run_trial("my_plum", "benchmark", 1, config=config).ok


@pytest.mark.slow
def test_collect_carries_the_catalog_to_worker_processes_and_the_manifest(tmp_path):
    folder = user_catalog(tmp_path / "cat")
    out = tmp_path / "d.parquet"
    frame = collect(objects="my_plum,plum", trials=1, conditions="benchmark", out=out, workers=2, progress=False,
                    catalog=folder)
    assert sorted(frame["object"]) == ["my_plum", "plum"]
    assert set(frame["status"]) == {"ok"}, frame[["object", "status", "message"]]
    manifest = read_dataset(out).attrs["workbench"]
    assert manifest["config"]["catalog"] == str((folder / "catalog.json").resolve())


@pytest.mark.slow
def test_catalog_option_of_the_commands(tmp_path, capsys):
    folder = user_catalog(tmp_path / "cat")
    assert main(["trial", "--object", "my_plum", "--condition", "benchmark", "--seed", "1", "--json",
                 "--catalog", str(folder)]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "ok"
    assert main(["trial", "--object", "my_plum", "--condition", "benchmark"]) == 2
    assert "unknown object 'my_plum'" in capsys.readouterr().err
    assert main(["objects", "--catalog", str(folder), "--select", "my_plum"]) == 0
    assert "my_plum" in capsys.readouterr().out
    for command in ("collect", "reproduce", "demonstrate", "serve"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        assert "--catalog DIR" in capsys.readouterr().out


@pytest.mark.slow
def test_the_web_app_offers_user_objects_and_gives_its_batches_the_settings(tmp_path):
    from workbench.web.app import ServeConfig, WorkbenchApp
    from workbench.web.figures import settings_markdown
    from workbench.protocol.trial import ProtocolConfig

    config = TrialConfig(protocol=ProtocolConfig(squeeze_wait_s=1.0), catalog=str(user_catalog(tmp_path / "cat")))
    app = WorkbenchApp(ServeConfig(port=0, runs_dir=tmp_path / "runs", trial_config=config))
    try:
        assert "my_plum" in app.catalog.keys and app.worker.config == config
        job = app.start_batch(objects=("my_plum",), trials=1, conditions=("benchmark",), seed=0, workers=1)
        assert job.wait(300) == "done", job.message
    finally:
        app.close()
    manifest = read_dataset(job.spec.out).attrs["workbench"]
    assert manifest["config"]["catalog"] == config.catalog
    assert manifest["config"]["protocol"]["squeeze_wait_s"] == 1.0
    text = settings_markdown(config)
    assert "squeeze_wait_s = 1.0" in text and f'catalog = "{config.catalog}"' in text
    assert "(the defaults)" in settings_markdown(None)


# The catalog on Ray's workers (a local instance and a two-node cluster): tests/test_scale_out.py.


@pytest.mark.slow
def test_parts_collected_before_the_catalog_setting_existed_still_resume(tmp_path):
    out = tmp_path / "d.parquet"
    collect(objects="plum", trials=1, conditions="benchmark", out=out, workers=1, progress=False)
    manifest_path = out.with_name(out.name + ".parts") / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    del manifest["config"]["catalog"]  # as an older version of the workbench wrote it
    manifest_path.write_text(json.dumps(manifest))
    frame = collect(objects="plum", trials=2, conditions="benchmark", out=out, workers=1, progress=False)
    assert len(frame) == 2
    with pytest.raises(Exception, match=r"setting config\.catalog differs"):
        collect(objects="plum", trials=2, conditions="benchmark", out=out, workers=1, progress=False,
                catalog=user_catalog(tmp_path / "cat"))
