"""The object layer: what a catalog entry is, the catalog, objects as PyBullet bodies, objects from meshes, their
contact model and URDF text, the signed distance of their shapes, and the built-in set's generator (`ycb`). It
imports only `workbench.core`.

The names below are this package's public API; the other names of the former module `workbench.objects` (now
`workbench.objects.catalog`) still resolve here for one release, with a `DeprecationWarning`, and so do its
command-line functions, which are the `objects` command's now (`_COMMAND_LINE`).
"""

from __future__ import annotations

from workbench._compat import package_getattr

#: public name -> the module that defines it
_PUBLIC = {
    "ObjectSpec": "spec", "load_catalog": "catalog", "open_catalog": "catalog", "Catalog": "catalog",
    "add_mesh_object": "catalog",
}

#: the former module's command-line functions -> (the module that holds them now, their name there); looked up by
#: name only when an old import asks for one, since the object layer does not import the commands
_COMMAND_LINE = {
    "add_catalog_argument": ("workbench.commands.arguments", "add_catalog_argument"),
    "configure_objects": ("workbench.commands.objects", "configure"),
    "run_objects": ("workbench.commands.objects", "run"),
}

__all__ = sorted(_PUBLIC)

__getattr__ = package_getattr(__name__, _PUBLIC, "catalog", _COMMAND_LINE)
