"""The protocol layer: the controllers, the stable-grasp model, the exploratory trial (a scripted policy over
`workbench.sim.env.HandEnv`), its settings and its features. It imports only the simulation, object and core layers.

The names below are this package's public API; the other names of the former module `workbench.protocol` (now
`workbench.protocol.trial`) still resolve here for one release, with a `DeprecationWarning`.
"""

from __future__ import annotations

import importlib
import warnings
from typing import Any

#: public name -> the module that defines it
_PUBLIC = {
    "run_trial": "trial", "ScriptedProtocol": "trial", "TrialResult": "results",
    "TrialConfig": "config", "ProtocolConfig": "config",
}
_SUBMODULES = {"config", "controllers", "demonstrate", "features", "results", "settings", "stable_grasp", "trial"}

__all__ = sorted(_PUBLIC)


def __getattr__(name: str) -> Any:
    if name in _PUBLIC:
        return getattr(importlib.import_module(f"{__name__}.{_PUBLIC[name]}"), name)
    if name in _SUBMODULES or name.startswith("__"):
        raise AttributeError(name)
    trial = importlib.import_module(f"{__name__}.trial")
    if hasattr(trial, name):
        warnings.warn(f"workbench.protocol.{name} is deprecated; import it from workbench.protocol.trial",
                      DeprecationWarning, stacklevel=2)
        return getattr(trial, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
