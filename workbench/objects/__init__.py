"""The object layer: what a catalog entry is, the catalog, objects as PyBullet bodies, objects from meshes, their
contact model and URDF text, the signed distance of their shapes, and the built-in set's generator (`ycb`). It
imports only `workbench.core`.

The names below are this package's public API; the other names of the former module `workbench.objects` (now
`workbench.objects.catalog`) still resolve here for one release, with a `DeprecationWarning`, and so do its
command-line functions, which are the `objects` command's now (`_COMMAND_LINE`).
"""

from __future__ import annotations

import importlib
import warnings
from typing import Any

#: public name -> the module that defines it
_PUBLIC = {
    "ObjectSpec": "spec", "load_catalog": "catalog", "open_catalog": "catalog", "Catalog": "catalog",
    "add_mesh_object": "catalog",
}
_SUBMODULES = {"body", "catalog", "contact", "grid_sdf", "mesh", "sdf", "spec", "urdf", "ycb"}

#: the former module's command-line functions -> (the module that holds them now, their name there); looked up by
#: name only when an old import asks for one, since the object layer does not import the commands
_COMMAND_LINE = {
    "add_catalog_argument": ("workbench.commands.arguments", "add_catalog_argument"),
    "configure_objects": ("workbench.commands.objects", "configure"),
    "run_objects": ("workbench.commands.objects", "run"),
}

__all__ = sorted(_PUBLIC)


def __getattr__(name: str) -> Any:
    if name in _PUBLIC:
        return getattr(importlib.import_module(f"{__name__}.{_PUBLIC[name]}"), name)
    if name in _SUBMODULES or name.startswith("__"):
        raise AttributeError(name)
    if name in _COMMAND_LINE:
        module, new_name = _COMMAND_LINE[name]
        warnings.warn(f"workbench.objects.{name} is deprecated; import {module}.{new_name}", DeprecationWarning,
                      stacklevel=2)
        return getattr(importlib.import_module(module), new_name)
    catalog = importlib.import_module(f"{__name__}.catalog")
    if hasattr(catalog, name):
        warnings.warn(f"workbench.objects.{name} is deprecated; import it from workbench.objects.catalog",
                      DeprecationWarning, stacklevel=2)
        return getattr(catalog, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
