"""Generate the 30-object set: one visual mesh, one URDF per object, and `catalog.json`.

The input is the source table (`workbench.objects.ycb.sources`); the geometry of each row is
`workbench.objects.ycb.geometry`'s, its contact parameters `workbench.objects.contact`'s, its URDF
`workbench.objects.urdf`'s. Output is byte-for-byte reproducible: every float is rounded before it is written,
and nothing depends on time, randomness or dictionary order. `python objects_ycb/generate.py [--out DIR]` runs
`generate` (objects_ycb/README.md).

Frames: the object frame has its origin at the geometric centre (the centre of the bounding box of the
shape), local x is the pinch axis (thumb and middle finger squeeze along it), local z is up when presented.
The inertial frame sits at the centre of mass, axes parallel to the object frame.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import trimesh

from workbench.objects import urdf
from workbench.objects.contact import RIGID_STIFFNESS_N_PER_M
from workbench.objects.hulls import PartBudget, ReducedHull, reduce_hull, visual_error_m
from workbench.objects.sdf import BULLET_MESH_MARGIN_M
from workbench.objects.contact import contact_parameters as _contact_from_stiffness
from workbench.objects.spec import CATALOG_FORMAT
from workbench.objects.ycb import shapes as ycb_shapes
from workbench.objects.ycb.geometry import (
    CUP_WALL_SEGMENTS,
    MassProperties,
    _element_semi_axes_m,
    collision_elements,
    mass_properties,
    visual_mesh,
)
from workbench.objects.ycb.sources import (
    DIMS_MEANING,
    EXTRA_FACTS,
    FRICTION_FACTS,
    MATERIALS,
    REFERENCE,
    SOURCES,
    YCB_FACTS,
    Source,
)

__all__ = ["catalog_entry", "contact_parameters", "dims_m", "generate", "grasp_width_m", "notes", "obj_text",
           "urdf_text"]


def _clean(x: float, digits: int) -> float:
    """Round to `digits` decimals and turn -0.0 into 0.0, so the text never depends on float noise."""
    return float(round(float(x), digits)) + 0.0


def contact_parameters(src: Source) -> dict[str, float]:
    """Contact stiffness, damping, spinning and rolling friction from softness and mass (see README)."""
    m = src.mass_g / 1000.0
    if src.key in MATERIALS:
        k = MATERIALS[src.key].stiffness_n_per_m
    elif src.stiffness_range_n_per_m is None:
        k = RIGID_STIFFNESS_N_PER_M
    else:
        k = 0.5 * (src.stiffness_range_n_per_m[0] + src.stiffness_range_n_per_m[1])
    return _contact_from_stiffness(src.softness, m, k)


def dims_m(src: Source) -> list[float]:
    """The catalog's `dims_m`: the Source's dims, or a mesh's bounding-box extents (m)."""
    if src.shape == "mesh":
        return [_clean(x, 6) for x in ycb_shapes.visual_mesh_m(src.key).extents]
    return [_clean(x / 1000.0, 6) for x in src.dims_mm]


def grasp_width_m(src: Source) -> float:
    """Extent of the shape along local x, the pinch axis (m)."""
    return dims_m(src)[0] if src.shape == "mesh" else _clean(src.dims_mm[0] / 1000.0, 6)


def notes(src: Source, contact: dict[str, float]) -> str:
    """The catalog entry's notes: the sources of its numbers and the modelling choices, in one sentence list."""
    facts = YCB_FACTS if src.ycb_id else EXTRA_FACTS
    if src.key in MATERIALS:
        mat = MATERIALS[src.key]
        soft = (f"{src.softness} (the reference's class, a label): own material, {mat.surface}; contact stiffness "
                f"{contact['contact_stiffness_n_per_m']:g} N/m per contact from {mat.source}")
    elif src.stiffness_range_n_per_m is None:
        soft = (f"rigid in the reference: contact stiffness {RIGID_STIFFNESS_N_PER_M:.0f} N/m so that the "
                "fingertip's compliance dominates")
    else:
        lo, hi = src.stiffness_range_n_per_m
        soft = (f"{src.softness}: contact stiffness {contact['contact_stiffness_n_per_m']:g} N/m, the midpoint of "
                f"the reference's {lo:g}-{hi:g} N/m")
    parts = [
        f"{src.ycb_id or 'extra object'}" + (f" (paper: {src.paper_name})" if src.paper_name else ""),
        f"size and mass: {facts}",
        f"friction {src.friction:g}: {REFERENCE} ({FRICTION_FACTS})",
        f"pinch: {src.pinch_note}",
        soft,
        "damping, spinning and rolling friction derived as in README.md",
    ]
    if src.extra_note:
        parts.append(src.extra_note)
    # the path these notes name is the committed catalog's text (`workbench.objects.ycb.shapes` holds the code)
    if src.shape == "mesh" and src.key in ycb_shapes.SWEPT:
        shape = ycb_shapes.SWEPT[src.key]
        if shape.cup is not None:
            collision = (f"{CUP_WALL_SEGMENTS} 2 mm boxes tilted to the taper round the wall, {CUP_WALL_SEGMENTS} "
                         "3 mm boxes round the rim bead, a bottom disc")
        else:
            collision = (f"{shape.slabs} convex hulls of z slabs of the same surface (rims and body apart), their "
                         "faces moved in by the 1 mm margin")
        parts.append(f"YCB-style swept mesh (objects_ycb/ycb_shapes.py): {shape.features}; collision: {collision}")
    elif src.shape == "mesh":
        shape = ycb_shapes.SHAPES[src.key]
        parts.append(f"YCB-style mesh (objects_ycb/ycb_shapes.py): {shape.features}; collision: "
                     f"{shape.slabs} convex hull{'s' if shape.slabs > 1 else ''} of the same surface sampled "
                     f"{ycb_shapes.N_AZIMUTH_COLLISION} x {ycb_shapes.N_POLAR_COLLISION}, moved in by the 1 mm margin")
    return "; ".join(parts) + "."


def obj_text(mesh: trimesh.Trimesh, header: str) -> str:
    """Wavefront OBJ text: vertices in metres with 1 micrometre resolution, 1-based triangle faces."""
    lines = [f"# {header}", "# generated by objects_ycb/generate.py; units: metres"]
    for v in np.asarray(mesh.vertices, dtype=float):
        lines.append("v {:.6f} {:.6f} {:.6f}".format(*(_clean(c, 6) for c in v)))
    for f in np.asarray(mesh.faces, dtype=int):
        lines.append("f {} {} {}".format(*(int(i) + 1 for i in f)))
    return "\n".join(lines) + "\n"


def urdf_text(src: Source, props: MassProperties, contact: dict[str, float], collisions: list[urdf.Collision]) -> str:
    """The object's URDF (`workbench.objects.urdf`), its visual mesh in ../meshes/."""
    return urdf.object_urdf(
        key=src.key,
        comment=f"{src.name}: generated by objects_ycb/generate.py from catalog values; do not edit by hand.\n"
                "     Frame: origin at the geometric centre, x = pinch axis, z = up. Load with\n"
                "     URDF_USE_INERTIA_FROM_FILE | URDF_USE_IMPLICIT_CYLINDER (workbench.objects.load_object does).",
        friction=src.friction, contact=contact, mass_kg=src.mass_g / 1000.0, com_m=props.com_m,
        inertia_kg_m2=props.inertia_kg_m2, visual_mesh=f"../meshes/{src.key}.obj", rgba=src.rgba,
        collisions=collisions)


def catalog_entry(src: Source, contact: dict[str, float]) -> dict[str, object]:
    return {
        "key": src.key,
        "name": src.name,
        "source": "ycb" if src.ycb_id else "extra",
        "ycb_id": src.ycb_id,
        "paper_name": src.paper_name,
        "shape": src.shape,
        "dims_m": dims_m(src),
        "grasp_width_m": grasp_width_m(src),
        "mass_kg": _clean(src.mass_g / 1000.0, 6),
        "friction": _clean(src.friction, 6),
        "spinning_friction": contact["spinning_friction"],
        "rolling_friction": contact["rolling_friction"],
        "softness": src.softness,
        "contact_stiffness_n_per_m": contact["contact_stiffness_n_per_m"],
        "contact_damping_n_s_per_m": contact["contact_damping_n_s_per_m"],
        "mesh": f"meshes/{src.key}.obj",
        "urdf": f"urdf/{src.key}.urdf",
        "notes": notes(src, contact),
    }


def _check_source(src: Source) -> None:
    if src.shape not in DIMS_MEANING:
        raise ValueError(f"{src.key}: unknown shape {src.shape!r}")
    if not 20.0 <= src.dims_mm[0] <= 80.0:
        raise ValueError(f"{src.key}: pinch width {src.dims_mm[0]} mm outside the 20-80 mm aperture")
    if src.shape == "compound":
        centres = np.array([el.centre_mm for el in src.elements])
        semis = np.array([_element_semi_axes_m(el) * 1000.0 for el in src.elements])
        lo, hi = (centres - semis).min(axis=0), (centres + semis).max(axis=0)
        if not (np.allclose(hi - lo, src.dims_mm) and np.allclose(hi + lo, 0.0)):
            raise ValueError(f"{src.key}: elements span {hi - lo} mm centred at {(hi + lo) / 2}, "
                             f"expected {src.dims_mm} centred at the origin")


def _budget(src: Source, generated: dict[str, trimesh.Trimesh], kept: dict[str, ReducedHull], *,
            all_meshes: bool) -> PartBudget:
    """One object's row of the hull table: its parts' vertices before and after the cut, and (where every
    collision element is a part) how far the visual mesh lies outside the contact surface of each."""
    visual = np.asarray(visual_mesh(src).vertices, dtype=float)
    before = [(np.asarray(m.vertices, dtype=float), np.asarray(m.faces)) for m in generated.values()]
    after = [(k.vertices, k.faces) for k in kept.values()]
    return PartBudget(
        key=src.key, vertices_in=tuple(k.n_input for k in kept.values()),
        vertices_kept=tuple(len(k.vertices) for k in kept.values()), error_m=max(k.error_m for k in kept.values()),
        visual_error_before_m=visual_error_m(visual, before, BULLET_MESH_MARGIN_M) if all_meshes else None,
        visual_error_after_m=visual_error_m(visual, after, BULLET_MESH_MARGIN_M) if all_meshes else None)


def generate(out_dir: Path, *, budgets: list[PartBudget] | None = None, visual_errors: bool = False) -> list[Path]:
    """Write catalog.json, meshes/ and urdf/ under `out_dir`; return the files written.

    Every convex collision part is cut to the hull budget (`workbench.objects.hulls`); with `budgets` a list,
    what each object's parts kept is appended to it (with `visual_errors`, also the visual mesh's distance
    outside the contact surface before and after the cut: a minute more).
    """
    (out_dir / "meshes").mkdir(parents=True, exist_ok=True)
    (out_dir / "urdf").mkdir(parents=True, exist_ok=True)
    keys = [s.key for s in SOURCES]
    if len(set(keys)) != len(keys):
        raise ValueError("duplicate keys in SOURCES")
    written: list[Path] = []
    # Files of objects no longer in SOURCES would linger and mislead: remove generated files not rewritten.
    stale = {p for sub, ext in (("meshes", "*.obj"), ("urdf", "*.urdf")) for p in (out_dir / sub).glob(ext)}

    def write(rel: str, text: str) -> None:
        path = out_dir / rel
        path.write_text(text, encoding="utf-8", newline="\n")
        written.append(path)

    entries = []
    for src in SOURCES:
        _check_source(src)
        contact = contact_parameters(src)
        props = mass_properties(src)
        collisions, generated = collision_elements(src)
        col_meshes = {fname: reduce_hull(np.asarray(mesh.vertices, dtype=float)) for fname, mesh in generated.items()}
        write(f"meshes/{src.key}.obj", obj_text(visual_mesh(src), f"{src.name}: visual mesh"))
        for fname, part in col_meshes.items():
            write(f"meshes/{fname}", obj_text(trimesh.Trimesh(part.vertices, part.faces, process=False),
                                              f"{src.name}: convex collision hull"))
        if budgets is not None and col_meshes:
            budgets.append(_budget(src, generated, col_meshes, all_meshes=visual_errors and len(collisions) == len(generated)))
        if src.shape == "mesh" and not visual_mesh(src).is_watertight:
            raise ValueError(f"{src.key}: the generated mesh is not watertight")
        write(f"urdf/{src.key}.urdf", urdf_text(src, props, contact, collisions))
        entries.append(catalog_entry(src, contact))
    catalog = {"format": CATALOG_FORMAT, "objects": entries}
    write("catalog.json", json.dumps(catalog, indent=2, ensure_ascii=False) + "\n")
    for path in sorted(stale - set(written)):
        path.unlink()
    return written
