"""The trial-function contract: the one loader, the signature check, and the fakes and run_trial meeting it."""

import pandas as pd
import pytest

from conftest import stand_in_trial
from workbench.data.dataset import collect
from workbench.core.errors import ConfigError
from workbench.data.trial_function import check_trial_fn, load_trial_fn, trial_fn_name


def _collect_only(object_key, condition, seed, *, config=None, record_series=False):
    return None


def _positional_only(object_key, condition):
    return None


def test_run_trial_meets_both_contracts_and_is_loaded_by_name():
    from workbench.protocol.trial import run_trial

    assert load_trial_fn("workbench.protocol.trial:run_trial") is run_trial
    assert load_trial_fn("workbench.protocol.trial:run_trial", contract="stream") is run_trial
    assert trial_fn_name(run_trial) == "workbench.protocol.trial:run_trial"


def test_the_shared_stand_in_meets_the_collection_contract_only():
    assert check_trial_fn(stand_in_trial) is stand_in_trial
    with pytest.raises(ConfigError, match=r"trial_fn='conftest:stand_in_trial': it cannot be called as "
                                          r"fn\(object_key, condition, seed, \*, config=..., on_tick=...\)"):
        check_trial_fn(stand_in_trial, contract="stream")


@pytest.mark.parametrize("spec, message", [
    ("no_colon", r"trial_fn='no_colon'.*'package.module:function'"),
    (":run", r"'package.module:function'"),
    ("no_such_module_xyz:run", r"trial_fn='no_such_module_xyz:run': cannot import 'no_such_module_xyz'"),
    ("workbench.core.errors:no_such_fn", r"'workbench.core.errors' has no callable 'no_such_fn'"),
    ("test_trial_function:_positional_only", r"test_trial_function:_positional_only'.*cannot be called as"),
])
def test_loader_names_what_is_wrong(spec, message):
    with pytest.raises(ConfigError, match=message):
        load_trial_fn(spec)


class Plugin:
    @staticmethod
    def trial(object_key, condition, seed, *, config=None, record_series=False):
        return None


def test_a_dotted_attribute_is_followed():
    assert load_trial_fn("test_trial_function:Plugin.trial") is Plugin.trial


def test_not_a_callable_is_refused():
    with pytest.raises(ConfigError, match=r"trial_fn=42; expected a callable or 'module:function'"):
        check_trial_fn(42)


def test_collect_refuses_a_trial_function_of_another_signature_before_touching_the_disk(tmp_path):
    out = tmp_path / "runs" / "x.parquet"
    with pytest.raises(ConfigError, match=r"cannot be called as fn\(object_key, condition, seed, \*, config=..., "
                                          r"record_series=...\)"):
        collect(objects=["apple"], trials=1, out=out, trial_fn=_positional_only, workers=1)
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())
    assert check_trial_fn(_collect_only) is _collect_only


# --------------------------------------------------------------------------------------------- moved trial functions


def _recorded_as(out, name: str) -> None:
    """Rewrite what a collection's manifest (its parts directory's and its dataset's) records as its trial function,
    as an older version of the workbench wrote it."""
    import json

    import pyarrow.parquet as pq

    from workbench.data.parts import parts_dir
    from workbench.data.schema import MANIFEST_META

    manifest = parts_dir(out) / "manifest.json"
    saved = json.loads(manifest.read_text())
    saved["trial_fn"] = name
    manifest.write_text(json.dumps(saved, indent=2, sort_keys=True) + "\n")
    table = pq.read_table(out)
    meta = dict(table.schema.metadata)
    inner = json.loads(meta[MANIFEST_META])
    inner["trial_fn"] = name
    meta[MANIFEST_META] = json.dumps(inner).encode()
    pq.write_table(table.replace_schema_metadata(meta), out)


def test_a_moved_trial_function_loads_under_the_name_an_older_manifest_records():
    from workbench.data.trial_function import MOVED_TRIAL_FNS, canonical_trial_fn_name
    from workbench.protocol.trial import run_trial

    assert canonical_trial_fn_name("workbench.protocol:run_trial") == "workbench.protocol.trial:run_trial"
    assert canonical_trial_fn_name("conftest:stand_in_trial") == "conftest:stand_in_trial"
    for old, new in MOVED_TRIAL_FNS.items():
        assert load_trial_fn(old) is load_trial_fn(new)
    assert load_trial_fn("workbench.protocol:run_trial") is run_trial


def test_a_collection_recorded_under_a_moved_name_resumes(tmp_path, monkeypatch):
    # the mechanism, with the stand-in: parts whose manifest names the function as it was called before its move
    from workbench.data import trial_function

    out = tmp_path / "d.parquet"
    first = collect(objects=["apple"], trials=1, conditions="benchmark", out=out, trial_fn=stand_in_trial,
                    workers=1, progress=False)
    _recorded_as(out, "old_home:stand_in_trial")
    with pytest.raises(ConfigError, match=r"setting trial_fn differs.*'old_home:stand_in_trial'"):
        collect(objects=["apple"], trials=2, conditions="benchmark", out=out, trial_fn=stand_in_trial, workers=1,
                progress=False)
    monkeypatch.setitem(trial_function.MOVED_TRIAL_FNS, "old_home:stand_in_trial", "conftest:stand_in_trial")
    again = collect(objects=["apple"], trials=2, conditions="benchmark", out=out, trial_fn=stand_in_trial,
                    workers=1, progress=False)
    assert len(again) == 2
    pd.testing.assert_frame_equal(again.iloc[:1], first)


@pytest.mark.slow
def test_a_collection_of_the_flat_layout_resumes_with_run_trial(tmp_path):
    # a dataset collected when run_trial was `workbench.protocol:run_trial` (the flat layout) resumes and extends
    from workbench.data.dataset import collect_with_stats

    out = tmp_path / "d.parquet"
    first = collect(objects=["golf_ball"], trials=1, conditions="benchmark", out=out, workers=1, progress=False)
    _recorded_as(out, "workbench.protocol:run_trial")
    again, stats = collect_with_stats(objects=["golf_ball"], trials=2, conditions="benchmark", out=out, workers=1,
                                      progress=False)
    assert (stats.n_resumed, stats.n_run) == (1, 1)
    timing = ["wall_time_s", "step_time_s"]
    pd.testing.assert_frame_equal(again.iloc[:1].drop(columns=timing), first.drop(columns=timing))
