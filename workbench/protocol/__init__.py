"""The protocol layer: the controllers, the stable-grasp model, the exploratory trial (a scripted policy over
`workbench.sim.env.HandEnv`), its settings and its features. It imports only the simulation, object and core layers.

The names below are this package's public API; the other names of the former module `workbench.protocol` (now
`workbench.protocol.trial`) still resolve here for one release, with a `DeprecationWarning`.
"""

from __future__ import annotations

from workbench._compat import package_getattr

#: public name -> the module that defines it
_PUBLIC = {
    "run_trial": "trial", "ScriptedProtocol": "trial", "TrialResult": "results",
    "TrialConfig": "config", "ProtocolConfig": "config",
}

__all__ = sorted(_PUBLIC)

__getattr__ = package_getattr(__name__, _PUBLIC, "trial")
