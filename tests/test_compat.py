"""The names of release 0.1 keep working for one release, each with a DeprecationWarning that names its new home.

Each check runs in a fresh interpreter: an alias warns when it is first imported, and this process has imported
the new modules long before.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

from workbench._compat import MOVED

#: each check starts an interpreter that imports the whole workbench: seconds, so outside the fast tier
pytestmark = pytest.mark.slow

#: the Python API as release 0.1's README taught it, and what each name must be now
OLD_API = """
from workbench.protocol import run_trial, TrialConfig
from workbench.dataset import collect, read_dataset
from workbench.experiments import evaluate
from workbench.krls import KernelRLSClassifier
from workbench.analysis import analyze
from workbench.recognition import Recognizer
from workbench.objects import load_catalog, open_catalog, add_mesh_object
from workbench.env import HandEnv
from workbench.world import World
from workbench import settings
"""


def _run(code: str) -> dict:
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=300,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_every_old_module_is_its_new_module_and_warns_where_it_went():
    found = _run(f"""
        import importlib, json, warnings
        out = {{}}
        for old, new in {dict(MOVED)!r}.items():
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                module = importlib.import_module("workbench." + old)
            messages = [str(w.message) for w in caught if w.category is DeprecationWarning]
            out[old] = [module is importlib.import_module("workbench." + new), messages]
        print(json.dumps(out))
    """)
    for old, new in MOVED.items():
        same, messages = found[old]
        assert same, f"workbench.{old} is not workbench.{new}"
        assert any(f"workbench.{old} is deprecated" in m and f"import workbench.{new}" in m for m in messages), \
            (old, messages)


def test_the_old_readmes_python_api_still_imports_with_warnings():
    found = _run(f"""
        import json, warnings
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            exec({OLD_API!r})
        from workbench.protocol.trial import run_trial as new_run_trial
        from workbench.data.dataset import collect as new_collect
        from workbench.sim.env import HandEnv as NewHandEnv
        from workbench.protocol import settings as new_settings
        print(json.dumps({{"same": [run_trial is new_run_trial, collect is new_collect, HandEnv is NewHandEnv,
                                    settings is new_settings],
                           "warned": sorted({{str(w.message).split(" is deprecated")[0] for w in caught
                                             if w.category is DeprecationWarning}})}}))
    """)
    assert all(found["same"]), found
    # the flat modules warn; the two names that became packages keep their public names without a warning
    assert {"workbench.dataset", "workbench.env", "workbench.world", "workbench.krls"} <= set(found["warned"]), found
    assert "workbench.protocol" not in found["warned"] and "workbench.objects" not in found["warned"]


def test_a_former_modules_other_names_resolve_on_its_package_with_a_warning_and_submodules_still_import():
    found = _run("""
        import json, warnings
        import workbench.protocol as protocol, workbench.objects as objects
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            got = [protocol.ScriptedProtocol is protocol.trial.ScriptedProtocol,
                   objects.catalog_file is objects.catalog.catalog_file]
            from workbench.protocol import wrap, holding, series     # submodules, not former names
        print(json.dumps({"got": got, "warned": [str(w.message) for w in caught]}))
    """)
    assert all(found["got"]), found
    assert found["warned"] == ["workbench.objects.catalog_file is deprecated; import it from workbench.objects.catalog"]


def test_the_gymnasium_id_is_still_registered_by_the_old_module():
    found = _run("""
        import json, warnings
        warnings.simplefilter("ignore")
        import gymnasium as gym
        import workbench.gym_env
        print(json.dumps({"registered": "workbench/iCubHandPinch-v0" in gym.registry}))
    """)
    assert found["registered"]
