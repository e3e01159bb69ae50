"""The trial-function contract: the one loader, the signature check, and the fakes and run_trial meeting it."""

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
