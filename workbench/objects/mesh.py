"""Catalog objects made from a mesh file: the `mesh` shape of a user catalog (`workbench objects add`).

A mesh entry lists only what a person knows about the object (the mesh file and its scale, the mass, the
softness class, optionally friction and the pinch axis); everything else is derived from the mesh here and
cached beside the catalog, in `generated/<key>-<digest>/`, rebuilt whenever the mesh file's content or a
geometric input changes (the digest is a SHA-256 of both):

- **frame**: x is the pinch axis, z is up, the origin the centre of the bounding box in that frame (the
  catalog's convention, objects_ycb/README.md). Unless `pinch_axis` is given, the axes are the principal axes of
  inertia (or, where two principal moments are within 1 %, so that those axes are not defined, the axes of the
  minimum-volume oriented bounding box): x is the one with the smallest extent the hand can pinch (20..80 mm),
  z the longer of the other two.
- **inertia**: of the solid the mesh bounds, at the catalog mass and uniform density. A mesh that is not a
  closed, consistently oriented surface (`trimesh.Trimesh.is_volume` false: open scans, holes, flipped faces),
  even after trimesh fills its small holes, has no inside, so its **convex hull** stands in for the solid
  (the documented fallback, stated in the object's notes and printed by `objects add`), for the inertia and
  for the collision shape (one convex part). The hull over-estimates a concave object's volume, which matters
  little for the inertia (the mass is the catalog's), and fills its concavities.
- **collision**: of a closed mesh, a convex decomposition by CoACD (Wei et al., SIGGRAPH 2022; `coacd` on
  PyPI, MIT licence), each part shrunk by Bullet's 1 mm convex margin so that the contact surface has the
  mesh's true size (as the built-in ellipsoids are, objects_ycb/README.md), then cut to the hull budget of the
  built-in set (`workbench.objects.hulls`: the fewest of its vertices within 0.2 mm of the part).
- **contact**: from the softness class. Stiffness: 2e5 N/m for hard objects (the built-in rule), else the
  median of the built-in objects of that class (compliant 5500 N/m, soft 575 N/m); damping, spinning and
  rolling friction by the built-in formulas (`workbench.objects.contact`; objects_ycb/README.md, "Softness
  model"); friction, unless given, the median of the built-in objects of the class.
- **URDF**: written by `workbench.objects.urdf`, the built-in set's writer too.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from workbench.core.atomic import write_text_atomic
from workbench.core.errors import CatalogError
from workbench.objects import urdf
from workbench.objects.hulls import HULL_TOLERANCE_M, reduce_hull
from workbench.objects.contact import (  # re-exported: the contact model was defined here
    DAMPING_RATIO,
    FINGERTIP_RADIUS_M,
    FINGERTIP_STIFFNESS_N_PER_M,
    NOMINAL_GRIP_FORCE_N,
    RIGID_STIFFNESS_N_PER_M,
    ROLLING_HYSTERESIS,
    class_defaults,
    contact_parameters,
)
from workbench.objects.sdf import BULLET_MESH_MARGIN_M
from workbench.objects.spec import FRICTION_RANGE, SOFTNESS, SOURCES, ObjectSpec, _is_number, _KEY_PATTERN

#: Version of what this module generates; bumping it rebuilds every cached mesh object.
BUILD_VERSION = 2  # 2: every convex part cut to the hull budget
#: Folder, beside a user catalog.json, of the generated files.
GENERATED_DIR = "generated"
#: The pinch widths the hand takes (m): the thumb-middle aperture the built-in objects are chosen for
#: (20..80 mm, objects_ycb/README.md); the open hand's pads are about 90 mm apart and the operator keeps 2 mm
#: clearance on each side (`workbench.sim.presentation`).
MIN_GRASP_WIDTH_M = 0.020
MAX_GRASP_WIDTH_M = 0.080
#: A mesh bounding less than this is flat or degenerate (m^3; 1 mm^3).
MIN_VOLUME_M3 = 1e-9
#: Two principal moments closer than this (relative) leave their axes undefined.
DEGENERATE_INERTIA = 0.01
#: CoACD settings: its default concavity threshold; parts limited to 64 vertices (fast contact queries); a
#: fixed seed, so that a rebuild gives the same parts.
COACD_THRESHOLD = 0.05
COACD_MAX_HULL_VERTICES = 64
COACD_SEED = 0

#: Fields of a mesh entry: name -> (required, default).
MESH_FIELDS: dict[str, tuple[bool, Any]] = {
    "key": (True, None), "shape": (True, None), "mesh": (True, None), "mass_kg": (True, None),
    "softness": (True, None), "name": (False, None), "scale": (False, 1.0), "friction": (False, None),
    "pinch_axis": (False, None), "source": (False, "extra"), "ycb_id": (False, None), "paper_name": (False, ""),
    "notes": (False, ""),
}


@dataclass(frozen=True)
class MeshGeometry:
    """What is derived from the mesh alone (cached in `geometry.json`), at unit mass.

    Attributes:
        dims_m: extents along the object's x (pinch), y, z (m).
        volume_m3: volume of the solid used for the inertia (m^3).
        com_m: centre of mass in the object frame (m), (3,).
        inertia_per_kg_m2: inertia tensor about the centre of mass per kg of mass (m^2), (3, 3).
        inertia_from: "mesh" (a closed surface) or "convex hull" (the fallback).
        axes_from: "principal axes", "oriented bounding box" or "given pinch axis".
        n_parts: convex parts of the collision decomposition.
        hull_vertices: vertices each part kept under the hull budget (`workbench.objects.hulls`).
        decomposition_s: wall time of the decomposition when it was built (s).
        mesh_sha256: digest of the mesh file.
    """

    dims_m: tuple[float, float, float]
    volume_m3: float
    com_m: tuple[float, float, float]
    inertia_per_kg_m2: tuple[tuple[float, ...], ...]
    inertia_from: str
    axes_from: str
    n_parts: int
    decomposition_s: float
    mesh_sha256: str
    hull_vertices: tuple[int, ...] = ()


# --------------------------------------------------------------------------------------------- geometry


def read_mesh(path: Path, scale: float, *, catalog: Path | None = None, key: str | None = None):
    """The mesh file as one trimesh.Trimesh, scaled to metres; CatalogError if unreadable or empty."""
    import trimesh

    def fail(problem: str) -> CatalogError:
        return CatalogError(catalog or path, key, "mesh" if catalog else None, problem)

    if not path.is_file():
        raise fail(f"mesh file not found: {path}")
    try:
        mesh = trimesh.load(str(path), force="mesh")
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise fail(f"cannot read mesh {path}: {type(exc).__name__}: {exc}; expected a mesh trimesh reads "
                   "(OBJ, STL, PLY, GLB, ...)") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise fail(f"cannot read mesh {path}: no triangles in it; expected a surface mesh (OBJ, STL, PLY, GLB)")
    if not np.all(np.isfinite(mesh.vertices)):
        raise fail(f"mesh {path} has non-finite vertex coordinates")
    mesh = mesh.copy()
    mesh.apply_scale(float(scale))
    return mesh


def _solid(mesh, *, fail) -> tuple[Any, str]:
    """The solid the object is: the mesh if it bounds a volume (after filling small holes), else its convex hull
    (the fallback)."""
    with np.errstate(all="ignore"):
        if not mesh.is_volume:
            repaired = mesh.copy()
            repaired.fill_holes()
            repaired.fix_normals()
            if repaired.is_volume:
                mesh = repaired
        if mesh.is_volume and mesh.volume > MIN_VOLUME_M3:
            return mesh, "mesh"
        try:
            hull = mesh.convex_hull
            volume = float(hull.volume)
        except Exception:  # qhull fails on flat or collinear point sets
            volume = 0.0
    if not volume > MIN_VOLUME_M3:
        raise fail(f"the mesh encloses zero volume ({volume:.3g} m^3, flat or degenerate); expected a solid object "
                   f"(check --scale: a mesh in millimetres needs 0.001)")
    return hull, "convex hull"


def pinchable_axes(extents_m) -> list[int]:
    """The axes whose extent the thumb and middle finger can pinch (`MIN_GRASP_WIDTH_M` .. `MAX_GRASP_WIDTH_M`),
    narrowest first, ties to the lower axis: the first is the pinch axis of a mesh without a given one (and of the
    uninformed operator, `workbench.sim.presentation.principal_pinch_axis`)."""
    extents = np.asarray(extents_m, float)
    return [int(i) for i in np.argsort(extents, kind="stable") if MIN_GRASP_WIDTH_M <= extents[i] <= MAX_GRASP_WIDTH_M]


def _frame(mesh, solid, pinch_axis, *, fail) -> tuple[np.ndarray, str]:
    """Rows x, y, z of the object frame in the mesh frame (a rotation), and where they came from."""
    import trimesh

    v = np.asarray(mesh.vertices)
    if pinch_axis is not None:
        x = np.asarray(pinch_axis, float)
        x = x / np.linalg.norm(x)
        candidates = np.asarray(solid.principal_inertia_vectors)
        rest = [c - (c @ x) * x for c in candidates]
        rest = [r / np.linalg.norm(r) for r in rest if np.linalg.norm(r) > 1e-6]
        extents = [np.ptp(v @ r) for r in rest]
        z = rest[int(np.argmax(extents))]
        source = "given pinch axis"
    else:
        moments = np.asarray(solid.principal_inertia_components, float)
        m = np.sort(moments)
        if np.any(np.diff(m) <= DEGENERATE_INERTIA * m[-1]):
            to_origin, _ = trimesh.bounds.oriented_bounds(mesh)
            axes, source = np.asarray(to_origin[:3, :3]), "oriented bounding box"
        else:
            axes, source = np.asarray(solid.principal_inertia_vectors), "principal axes"
        extents = np.array([np.ptp(v @ a) for a in axes])
        fits = pinchable_axes(extents)
        if not fits:
            mm = ", ".join(f"{1000 * e:.1f}" for e in sorted(extents))
            if extents.min() > MAX_GRASP_WIDTH_M:
                raise fail(f"too large for the hand: its extents along its principal axes are {mm} mm, every one "
                           f"above the {1000 * MAX_GRASP_WIDTH_M:.0f} mm the thumb and middle finger open to "
                           "(check --scale: a mesh in millimetres needs 0.001)")
            raise fail(f"no principal axis the hand can pinch: extents {mm} mm; expected one in "
                       f"{1000 * MIN_GRASP_WIDTH_M:.0f}..{1000 * MAX_GRASP_WIDTH_M:.0f} mm (give pinch_axis)")
        i = int(fits[0])
        x = axes[i]
        others = [j for j in range(3) if j != i]
        z = axes[max(others, key=lambda j: (extents[j], -j))]
    x = x / np.linalg.norm(x)
    z = z - (z @ x) * x
    z = z / np.linalg.norm(z)
    # a sign convention, so that the frame does not flip between equivalent eigen-solvers
    for axis in (x, z):
        if axis[np.argmax(np.abs(axis))] < 0:
            axis *= -1.0
    y = np.cross(z, x)
    return np.vstack([x, y, z]), source


def _shrink(vertices: np.ndarray, margin: float) -> tuple[np.ndarray, bool]:
    """A convex part moved inward by `margin` on every face (its hull's half-spaces offset); unchanged if the
    part is thinner than twice the margin."""
    from scipy.spatial import ConvexHull, HalfspaceIntersection, QhullError

    try:
        hull = ConvexHull(vertices)
        eq = hull.equations.copy()
        eq[:, 3] += margin
        centre = vertices[hull.vertices].mean(axis=0)
        if np.max(eq[:, :3] @ centre + eq[:, 3]) >= -1e-6:
            return vertices, False
        return HalfspaceIntersection(eq, centre).intersections, True
    except (QhullError, ValueError):
        return vertices, False


def _obj_text(vertices: np.ndarray, faces: np.ndarray, header: str) -> str:
    lines = [f"# {header}"] + [f"v {x:.7g} {y:.7g} {z:.7g}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    return "\n".join(lines) + "\n"


def decompose(mesh) -> list[np.ndarray]:
    """Convex parts (vertex arrays, m) of a mesh by CoACD; a convex mesh stays one part."""
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64)),
                            threshold=COACD_THRESHOLD, max_ch_vertex=COACD_MAX_HULL_VERTICES, seed=COACD_SEED)
    return [np.asarray(v, float) for v, _ in parts]


def _geometry_digest(mesh_bytes: bytes, scale: float, pinch_axis) -> str:
    h = hashlib.sha256(mesh_bytes)
    h.update(json.dumps({"scale": scale, "pinch_axis": pinch_axis, "version": BUILD_VERSION}).encode())
    return h.hexdigest()


def build_geometry(mesh_path: Path, scale: float, pinch_axis, out_dir: Path, *, key: str,
                   catalog: Path | None = None) -> MeshGeometry:
    """Derive the frame, visual and collision meshes and the unit-mass inertia of a mesh; write them to out_dir.

    Writes `visual.obj` (the surface in the object frame, m), `collision_NN.obj` (the shrunk convex parts) and
    `geometry.json` (a `MeshGeometry`).

    Raises:
        CatalogError: unreadable mesh, zero volume, no pinchable axis or too large for the hand.
    """
    def fail(problem: str) -> CatalogError:
        return CatalogError(catalog or mesh_path, key, "mesh", problem)

    raw = mesh_path.read_bytes()
    mesh = read_mesh(mesh_path, scale, catalog=catalog, key=key)
    solid, inertia_from = _solid(mesh, fail=fail)
    rotation, axes_from = _frame(mesh, solid, pinch_axis, fail=fail)
    v = np.asarray(mesh.vertices) @ rotation.T
    lo, hi = v.min(axis=0), v.max(axis=0)
    centre = (lo + hi) / 2.0
    dims = hi - lo
    if pinch_axis is not None and not MIN_GRASP_WIDTH_M <= dims[0] <= MAX_GRASP_WIDTH_M:
        raise fail(f"{'too large for the hand' if dims[0] > MAX_GRASP_WIDTH_M else 'too thin to pinch'}: "
                   f"{1000 * dims[0]:.1f} mm along the given pinch axis; expected "
                   f"{1000 * MIN_GRASP_WIDTH_M:.0f}..{1000 * MAX_GRASP_WIDTH_M:.0f} mm")
    transform = np.eye(4)
    transform[:3, :3] = rotation
    transform[:3, 3] = -centre  # p_obj = R p_mesh - centre
    surface = mesh.copy()
    surface.apply_transform(transform)
    body = solid.copy()
    body.apply_transform(transform)
    volume = float(body.volume)
    body.density = 1.0 / volume  # unit mass
    inertia = np.asarray(body.moment_inertia, float)
    com = np.asarray(body.center_mass, float)

    t0 = time.perf_counter()
    # a surface without an inside cannot be decomposed into solids: the hull is the solid (see the docstring)
    parts = decompose(body) if inertia_from == "mesh" else [np.asarray(body.vertices)]
    decomposition_s = time.perf_counter() - t0
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "visual.obj").write_text(_obj_text(surface.vertices, surface.faces,
                                                  f"{key}: {mesh_path.name} x {scale:g}, object frame (m)"))
    kept = []
    for n, part in enumerate(parts):
        shrunk, _ = _shrink(part, BULLET_MESH_MARGIN_M)
        reduced = reduce_hull(shrunk)  # the hull budget of every collision part (workbench.objects.hulls)
        kept.append(len(reduced.vertices))
        (out_dir / f"collision_{n:02d}.obj").write_text(
            _obj_text(reduced.vertices, reduced.faces,
                      f"{key}: convex part {n} (CoACD), shrunk 1 mm, cut to {1000 * HULL_TOLERANCE_M:g} mm"))
    geometry = MeshGeometry(
        dims_m=tuple(float(d) for d in dims), volume_m3=volume, com_m=tuple(float(c) for c in com),
        inertia_per_kg_m2=tuple(tuple(float(x) for x in row) for row in inertia), inertia_from=inertia_from,
        axes_from=axes_from, n_parts=len(parts), hull_vertices=tuple(kept), decomposition_s=decomposition_s,
        mesh_sha256=hashlib.sha256(raw).hexdigest(),
    )
    (out_dir / "geometry.json").write_text(json.dumps(geometry.__dict__, indent=1))
    return geometry


def cached_geometry(mesh_path: Path, scale: float, pinch_axis, catalog_dir: Path, *, key: str,
                    catalog: Path | None = None) -> tuple[Path, MeshGeometry]:
    """The generated folder and geometry of a mesh object, built on first use and whenever its inputs change.

    Built into a temporary folder and renamed into place, so that concurrent builders (worker processes) never
    see half-written files; older folders of the same key are removed.
    """
    raw = mesh_path.read_bytes() if mesh_path.is_file() else None
    if raw is None:
        read_mesh(mesh_path, scale, catalog=catalog, key=key)  # raises "not found"
    digest = _geometry_digest(raw, scale, pinch_axis)[:16]
    root = catalog_dir / GENERATED_DIR
    final = root / f"{key}-{digest}"
    if not (final / "geometry.json").is_file():
        root.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{key}-", dir=root))
        try:
            build_geometry(mesh_path, scale, pinch_axis, tmp, key=key, catalog=catalog)
            try:
                os.rename(tmp, final)
            except OSError:  # another process finished first: keep its files
                if not (final / "geometry.json").is_file():
                    raise
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        for old in root.glob(f"{key}-*"):
            if old != final and old.is_dir() and len(old.name) == len(final.name):
                shutil.rmtree(old, ignore_errors=True)
    data = json.loads((final / "geometry.json").read_text())
    data["dims_m"] = tuple(data["dims_m"])
    data["com_m"] = tuple(data["com_m"])
    data["inertia_per_kg_m2"] = tuple(tuple(r) for r in data["inertia_per_kg_m2"])
    return final, MeshGeometry(**data)


#: The colour of every mesh object's visual (RGBA).
MESH_RGBA = (0.75, 0.6, 0.45, 1.0)


def write_urdf(folder: Path, *, key: str, geometry: MeshGeometry, mass_kg: float, contact: dict[str, float],
               friction: float) -> Path:
    """The object's URDF in its generated folder, named by a digest of its contents (so that the dataset's
    object fingerprint, which sees file names, changes with it)."""
    parts = sorted(folder.glob("collision_*.obj"))
    text = urdf.object_urdf(
        key=key, comment=f"{key}: generated by workbench.objects.mesh from the user catalog; do not edit by hand.\n"
                         "     Frame: origin at the bounding-box centre, x = pinch axis, z = up.",
        friction=friction, contact=contact, mass_kg=mass_kg, com_m=geometry.com_m,
        inertia_kg_m2=np.asarray(geometry.inertia_per_kg_m2) * mass_kg, visual_mesh="visual.obj", rgba=MESH_RGBA,
        collisions=[urdf.Collision(f"part_{n:02d}", urdf.mesh(p.name)) for n, p in enumerate(parts)])
    path = folder / f"{key}-{hashlib.sha256(text.encode()).hexdigest()[:12]}.urdf"
    if not path.is_file():
        write_text_atomic(path, text)
    return path


# --------------------------------------------------------------------------------------------- catalog entries


def parse_mesh_entry(raw: dict, *, index: int, path: Path, builtin: Callable[[], Iterable[ObjectSpec]]):
    """Validate a mesh entry of a catalog file, build (or reuse) its generated files, return its ObjectSpec.

    Args:
        raw: the entry, as read from the JSON.
        index: its position in the catalog's list (for messages).
        path: the catalog file (relative mesh paths are read from its folder).
        builtin: returns the built-in catalog's objects, whose softness classes give the entry's defaults
            (called only when needed; `workbench.objects.catalog.load_catalog`).

    Raises:
        CatalogError: a missing, unknown or invalid field, or a mesh that cannot be used (the message names the
            catalog file, the object and the field).
    """
    label = raw.get("key") if isinstance(raw.get("key"), str) and raw.get("key") else f"#{index}"
    missing = [f for f, (required, _) in MESH_FIELDS.items() if required and f not in raw]
    if missing:
        raise CatalogError(path, label, missing[0], f"missing field; a mesh entry needs: "
                                                    f"{', '.join(f for f, (r, _) in MESH_FIELDS.items() if r)}")
    unknown = sorted(set(raw) - set(MESH_FIELDS))
    if unknown:
        raise CatalogError(path, label, unknown[0], f"unknown field; a mesh entry takes: {', '.join(MESH_FIELDS)}")
    v = {f: raw.get(f, default) for f, (_, default) in MESH_FIELDS.items()}

    def fail(name: str, problem: str) -> CatalogError:
        return CatalogError(path, label, name, f"{problem}, got {raw.get(name)!r}")

    if not isinstance(v["key"], str) or not _KEY_PATTERN.fullmatch(v["key"]):
        raise fail("key", "expected lower-case letters, digits and underscores")
    if not isinstance(v["mesh"], str) or not v["mesh"].strip():
        raise fail("mesh", "expected the path of a mesh file")
    for name, positive in (("mass_kg", True), ("scale", True)):
        if not _is_number(v[name]) or not math.isfinite(v[name]) or v[name] <= 0:
            raise fail(name, "expected a positive number")
    if v["softness"] not in SOFTNESS:
        raise fail("softness", f"expected one of {', '.join(SOFTNESS)}")
    if v["source"] not in SOURCES:
        raise fail("source", f"expected one of {', '.join(SOURCES)}")
    if (v["source"] == "ycb") != (v["ycb_id"] is not None):
        raise fail("ycb_id", "a YCB object needs its YCB id, an extra one has ycb_id null")
    lo, hi = FRICTION_RANGE
    if v["friction"] is not None and not (_is_number(v["friction"]) and lo <= v["friction"] <= hi):
        raise fail("friction", f"expected a coefficient in [{lo:g}, {hi:g}]")
    axis = v["pinch_axis"]
    if axis is not None:
        if (not isinstance(axis, list) or len(axis) != 3 or not all(_is_number(a) and math.isfinite(a) for a in axis)
                or np.linalg.norm(axis) == 0):
            raise fail("pinch_axis", "expected a non-zero [x, y, z] direction in the mesh's frame, or null")
        axis = [float(a) for a in axis]
    for name in ("name", "paper_name", "notes"):
        if v[name] is not None and not isinstance(v[name], str):
            raise fail(name, "expected a string")
    mesh_path = (path.parent / v["mesh"]).expanduser().resolve()
    folder, geometry = cached_geometry(mesh_path, float(v["scale"]), axis, path.parent, key=v["key"], catalog=path)
    defaults = class_defaults(v["softness"], builtin())
    friction = float(v["friction"]) if v["friction"] is not None else defaults["friction"]
    contact = contact_parameters(v["softness"], float(v["mass_kg"]), defaults["contact_stiffness_n_per_m"])
    urdf = write_urdf(folder, key=v["key"], geometry=geometry, mass_kg=float(v["mass_kg"]), contact=contact,
                      friction=friction)
    notes = (f"mesh {v['mesh']} (sha256 {geometry.mesh_sha256[:12]}) x {float(v['scale']):g}; frame from the "
             f"{geometry.axes_from}; inertia from the {geometry.inertia_from}"
             + (" (the mesh is not a closed surface)" if geometry.inertia_from == "convex hull" else "")
             + (f"; collision: {geometry.n_parts} convex part(s) by CoACD" if geometry.inertia_from == "mesh"
                else "; collision: the convex hull")
             + f"; contact from the {v['softness']} class"
             + (f"; friction {friction:g} (class median)" if v["friction"] is None else "")
             + (f". {v['notes']}" if v["notes"] else ""))
    return ObjectSpec(
        key=v["key"], name=v["name"] or v["key"].replace("_", " "), source=v["source"], ycb_id=v["ycb_id"],
        paper_name=v["paper_name"], shape="mesh", dims_m=geometry.dims_m, grasp_width_m=geometry.dims_m[0],
        mass_kg=float(v["mass_kg"]), friction=friction, spinning_friction=contact["spinning_friction"],
        rolling_friction=contact["rolling_friction"], softness=v["softness"],
        contact_stiffness_n_per_m=contact["contact_stiffness_n_per_m"],
        contact_damping_n_s_per_m=contact["contact_damping_n_s_per_m"], mesh_path=folder / "visual.obj",
        urdf_path=urdf, notes=notes,
    ), geometry


def describe(spec: Any, geometry: MeshGeometry) -> str:
    """What `objects add` computed, for a person."""
    dims = " x ".join(f"{1000 * d:.1f}" for d in geometry.dims_m)
    lines = [
        f"{spec.key} ({spec.name}): {dims} mm (x = pinch axis, from the {geometry.axes_from}), "
        f"volume {geometry.volume_m3 * 1e6:.1f} cm^3, {1000 * spec.mass_kg:g} g",
        f"  grasp width {1000 * spec.grasp_width_m:.1f} mm: fits the hand's "
        f"{1000 * MIN_GRASP_WIDTH_M:.0f}..{1000 * MAX_GRASP_WIDTH_M:.0f} mm thumb-middle aperture",
        f"  inertia from the {geometry.inertia_from}"
        + (" (FALLBACK: the mesh is not a closed surface, so its convex hull stands in for the solid)"
           if geometry.inertia_from == "convex hull" else ""),
        (f"  collision: {geometry.n_parts} convex part(s) by CoACD in {geometry.decomposition_s:.2f} s"
         if geometry.inertia_from == "mesh" else "  collision: the convex hull (1 part; no decomposition)")
        + (f", {'+'.join(map(str, geometry.hull_vertices))} vertices kept within "
           f"{1000 * HULL_TOLERANCE_M:g} mm" if geometry.hull_vertices else ""),
        f"  contact ({spec.softness}): stiffness {spec.contact_stiffness_n_per_m:g} N/m, damping "
        f"{spec.contact_damping_n_s_per_m:g} N s/m, friction {spec.friction:g}, spinning "
        f"{spec.spinning_friction:g} m, rolling {spec.rolling_friction:g} m",
        f"  files: {spec.urdf_path.parent}",
    ]
    return "\n".join(lines)
