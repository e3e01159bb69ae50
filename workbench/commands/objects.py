"""`workbench objects`: print the object catalog (`workbench.objects.catalog`); `objects add` adds an object from a
mesh (`workbench.objects.catalog.add_mesh_object`)."""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from dataclasses import asdict

from workbench.commands.arguments import add_catalog_argument
from workbench.core import paths
from workbench.core.errors import ConfigError
from workbench.objects.catalog import add_mesh_object, open_catalog
from workbench.objects.spec import SOFTNESS, ObjectSpec

__all__ = ["configure", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    """Options of `workbench objects` and `workbench objects add`."""
    parser.add_argument("--json", action="store_true", help="print the catalog entries as JSON")
    parser.add_argument("--select", default="all", metavar="SPEC",
                        help="'all' (default), 'ycb', 'extra' or KEY,KEY,...")
    add_catalog_argument(parser)
    actions = parser.add_subparsers(dest="action", metavar="{add}")
    add = actions.add_parser("add", help="add an object from a mesh file to a user catalog",
                             description="Add an object from a mesh file (OBJ, STL, PLY, GLB, ...) to a user "
                                         "catalog folder; prints what it computed.")
    add.add_argument("key", help="the new object's key: lower-case letters, digits, underscores")
    add.add_argument("--mesh", required=True, metavar="FILE", help="the mesh file")
    add.add_argument("--mass-kg", required=True, type=float, metavar="M", help="mass (kg)")
    add.add_argument("--softness", required=True, choices=SOFTNESS, help="softness class")
    add.add_argument("--scale", type=float, default=1.0, metavar="S",
                     help="file units to metres (default 1; 0.001 for a mesh in millimetres)")
    add.add_argument("--friction", type=float, default=None, metavar="F",
                     help="lateral friction coefficient (default: the median of the built-in objects of the class)")
    add.add_argument("--name", default=None, help="display name (default: from the key)")
    add.add_argument("--pinch-axis", default=None, metavar="X,Y,Z",
                     help="pinch direction in the mesh's frame (default: from its principal axes)")
    add.add_argument("--catalog", dest="add_catalog", default=str(paths.user_catalogs_dir() / "objects"),
                     metavar="DIR",
                     help="the user catalog folder to write (default: objects/ in the per-user catalogs "
                          "directory); use it with --catalog DIR")


def _table(specs: Sequence[ObjectSpec]) -> str:
    header = ("key", "name", "source", "shape", "pinch mm", "mass g", "friction", "softness", "stiffness N/m")
    rows = [(s.key, s.name, s.source, s.shape, f"{s.grasp_width_m * 1000:.1f}", f"{s.mass_kg * 1000:.1f}",
             f"{s.friction:.2f}", s.softness, f"{s.contact_stiffness_n_per_m:.0f}") for s in specs]
    numeric = {4, 5, 6, 8}
    widths = [max(len(r[i]) for r in (header, *rows)) for i in range(len(header))]

    def fmt(row: Sequence[str]) -> str:
        cells = (c.rjust(w) if i in numeric else c.ljust(w) for i, (c, w) in enumerate(zip(row, widths)))
        return "  ".join(cells).rstrip()

    return "\n".join([fmt(header), fmt(["-" * w for w in widths]), *(fmt(r) for r in rows)])


def _entry(spec: ObjectSpec) -> dict:
    """A catalog entry as JSON: every ObjectSpec field, paths as strings, dims as a list."""
    entry = asdict(spec)
    entry["mesh_path"], entry["urdf_path"] = str(spec.mesh_path), str(spec.urdf_path)
    entry["dims_m"] = list(spec.dims_m)
    return entry


def _run_add(args: argparse.Namespace) -> int:
    from workbench.objects.mesh import describe

    axis = None
    if args.pinch_axis is not None:
        try:
            axis = [float(v) for v in args.pinch_axis.split(",")]
        except ValueError:
            axis = None
        if axis is None or len(axis) != 3:
            raise ConfigError.out_of_range("--pinch-axis", args.pinch_axis, "three numbers X,Y,Z")
    spec, geometry, path = add_mesh_object(args.add_catalog, key=args.key, mesh=args.mesh, mass_kg=args.mass_kg,
                                           softness=args.softness, scale=args.scale, friction=args.friction,
                                           name=args.name, pinch_axis=axis)
    print(describe(spec, geometry))
    print(f"added {spec.key!r} to {path}; run it with: workbench trial --object {spec.key} --catalog {path.parent}")
    return 0


def run(args: argparse.Namespace) -> int:
    """Print the catalog (or a selection of it) as a table, or as JSON with `--json`; or `objects add`."""
    if getattr(args, "action", None) == "add":
        return _run_add(args)
    catalog = open_catalog(args.catalog)
    specs = catalog.select(args.select)
    if args.json:
        print(json.dumps([_entry(s) for s in specs], indent=2))
    else:
        print(_table(specs))
        n_ycb = sum(s.is_ycb for s in specs)
        print(f"\n{len(specs)} objects ({n_ycb} YCB, {len(specs) - n_ycb} extra) from {catalog.path}")
    return 0
