"""The flat module names of release 0.1 (`workbench.env`, `workbench.dataset`, ...), kept importable for one release.

Each old name is an alias of the module that now holds its code (`MOVED`); importing it warns once with a
`DeprecationWarning` that names the new module. `workbench.objects` and `workbench.protocol` were modules and are now
packages: their package `__init__` keeps the old module's names (see there). CHANGELOG.md lists what moved.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings
from collections.abc import Callable, Mapping
from typing import Any

#: old module (under `workbench.`) -> the module that holds its code now
MOVED: dict[str, str] = {
    "errors": "core.errors", "paths": "core.paths", "atomic": "core.atomic", "libm": "core.libm",
    "bullet": "core.bullet",
    "object_spec": "objects.spec", "object_body": "objects.body", "mesh_objects": "objects.mesh", "sdf": "objects.sdf",
    "world": "sim.world", "hand": "sim.hand", "tactile": "sim.tactile", "operator": "sim.presentation",
    "env": "sim.env", "gym_env": "sim.gym",
    "controllers": "protocol.controllers", "stable_grasp": "protocol.stable_grasp", "features": "protocol.features",
    "results": "protocol.results", "trial_config": "protocol.config", "settings": "protocol.settings",
    "demonstrate": "protocol.demonstrate",
    "trial_function": "data.trial_function", "schema": "data.schema", "parts": "data.parts",
    "dataset": "data.dataset", "backends": "data.backends",
    "krls": "learning.krls", "crossval": "learning.crossval", "comparison": "learning.comparison",
    "experiments": "learning.experiments", "recognition": "learning.recognition", "analysis": "learning.analysis",
    "analysis_report": "learning.analysis_report", "ablate": "learning.ablate",
    "ablation_report": "learning.ablation_report", "plots": "learning.plots", "reproduce": "learning.reproduce",
    "bench": "commands.bench", "cli": "commands.cli",
}


class _Alias(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds `workbench.<old>` and loads it as the module that holds its code now."""

    def find_spec(self, fullname, path=None, target=None):
        package, _, name = fullname.rpartition(".")
        if package != "workbench" or name not in MOVED:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec):
        new = f"workbench.{MOVED[spec.name.rpartition('.')[2]]}"
        warnings.warn(f"{spec.name} is deprecated and will be removed in the next release; import {new}",
                      DeprecationWarning, stacklevel=4)
        return importlib.import_module(new)

    def exec_module(self, module):  # the module is already executed under its new name
        return None


def install() -> None:
    """Put the alias finder on `sys.meta_path` (once)."""
    if not any(isinstance(f, _Alias) for f in sys.meta_path):
        sys.meta_path.append(_Alias())


def package_getattr(package: str, public: Mapping[str, str], former: str,
                    moved: Mapping[str, tuple[str, str]] | None = None) -> Callable[[str], Any]:
    """A package's module `__getattr__` (PEP 562) for a package that replaced a module of the same name.

    Args:
        package: the package's name (`workbench.objects`).
        public: the package's public names -> the submodule that defines each (imported on first use).
        former: the submodule that holds the former module's code (`catalog`): its other names still resolve,
            with a DeprecationWarning.
        moved: former names that live elsewhere now -> (module, name there), also with a DeprecationWarning.
    """
    moved = dict(moved or {})

    def __getattr__(name: str) -> Any:
        if name in public:
            return getattr(importlib.import_module(f"{package}.{public[name]}"), name)
        if name.startswith("__") or importlib.util.find_spec(f"{package}.{name}") is not None:
            raise AttributeError(name)  # a submodule: the import system loads it
        if name in moved:
            module, new_name = moved[name]
            warnings.warn(f"{package}.{name} is deprecated; import {module}.{new_name}", DeprecationWarning,
                          stacklevel=2)
            return getattr(importlib.import_module(module), new_name)
        home = importlib.import_module(f"{package}.{former}")
        if hasattr(home, name):
            warnings.warn(f"{package}.{name} is deprecated; import it from {package}.{former}", DeprecationWarning,
                          stacklevel=2)
            return getattr(home, name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__
