"""A tab's Session and its panels talk to the server only through `SessionHost`, and `WorkbenchApp` provides all
of it."""

import importlib
import inspect
import pkgutil
import re
import typing

from conftest import IdleWorker
from workbench.web import panels, session
from workbench.web.app import ServeConfig, WorkbenchApp
from workbench.web.panels import host
from workbench.web.panels.host import ServeSettings, SessionHost

#: The tab's modules: the session and every panel.
TAB_MODULES = [session] + [importlib.import_module(f"workbench.web.panels.{m.name}") for m in pkgutil.iter_modules(panels.__path__)]


def _members(protocol: type) -> tuple[set[str], set[str]]:
    attributes = set(typing.get_type_hints(protocol, vars(host)))
    methods = {n for n, v in vars(protocol).items() if not n.startswith("_") and (callable(v) or isinstance(v, property))}
    return attributes, methods


def test_the_tab_does_not_import_the_app():
    assert len(TAB_MODULES) > 2
    for module in TAB_MODULES:
        source = inspect.getsource(module)
        assert "from workbench.web.app" not in source and "import workbench.web.app" not in source, module.__name__


def test_the_app_provides_everything_a_session_uses(tmp_path):
    app = WorkbenchApp(ServeConfig(port=0, runs_dir=tmp_path), worker=IdleWorker())
    try:
        attributes, methods = _members(SessionHost)
        assert attributes and methods
        missing = sorted(n for n in attributes | methods if not hasattr(app, n))
        assert not missing, f"WorkbenchApp lacks {missing} of SessionHost"
        for name in methods - {"eval_root"}:
            wanted = inspect.signature(getattr(SessionHost, name))
            got = inspect.signature(getattr(WorkbenchApp, name))
            assert list(got.parameters) == list(wanted.parameters), name
        settings, setting_methods = _members(ServeSettings)
        assert not [n for n in settings | setting_methods if not hasattr(app.config, n)]
    finally:
        app.close()


def test_every_app_member_the_tab_reads_is_declared():
    source = "".join(inspect.getsource(m) for m in TAB_MODULES)
    used = set(re.findall(r"(?<![\w.])app\.(\w+)", source))
    attributes, methods = _members(SessionHost)
    assert used <= attributes | methods, f"undeclared in SessionHost: {sorted(used - attributes - methods)}"
    config_used = set(re.findall(r"(?<![\w.])(?:app\.config|config)\.(\w+)", source))
    settings, setting_methods = _members(ServeSettings)
    undeclared = sorted(config_used - settings - setting_methods)
    assert config_used and not undeclared, f"undeclared in ServeSettings: {undeclared}"
