"""The object set: the catalog (`objects_ycb/catalog.json`), its validation, and user catalogs.

`catalog.json` is the only place that lists objects; this module reads it, checks every field, and hands out
immutable `ObjectSpec`s. Frames (see `objects_ycb/README.md`): an object's origin is its geometric centre,
local x is the pinch axis (thumb and middle finger squeeze along it, `grasp_width_m` is the extent along it),
local z is up when presented. Softness is PyBullet's per-body contact stiffness and damping.

Loading an object into PyBullet is `workbench.objects.body`'s (`load_object`, `object_pose`, `set_object_pose`,
kept importable from here).
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Iterator, Sequence
from dataclasses import asdict, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd

from workbench.core import paths
from workbench.core.errors import CatalogError, ConfigError, UnknownObjectError
from workbench.objects.body import load_object, object_pose, set_object_pose  # re-exported: see the docstring
from workbench.objects.spec import (  # re-exported: the catalog's vocabulary is read from here too
    CATALOG_FILE,
    CATALOG_FORMAT,
    FRICTION_RANGE,
    SHAPE_DIMS,
    SHAPES,
    SOFTNESS,
    SOURCES,
    ObjectSpec,
    Shape,
    Softness,
    Source,
    _is_number,
    _KEY_PATTERN,
)

if TYPE_CHECKING:
    from workbench.objects.mesh import MeshGeometry

__all__ = ["CATALOG_FILE", "CATALOG_FORMAT", "FRICTION_RANGE", "SHAPE_DIMS", "SHAPES", "SOFTNESS", "SOURCES",
           "Catalog", "ObjectSpec", "Shape", "Softness", "Source", "add_mesh_object", "catalog_file", "load_catalog",
           "load_object", "object_pose", "open_catalog", "set_object_pose"]

#: JSON field -> kind, in the catalog's order. Kinds: str (non-empty), str0 (may be empty), str? (string or null),
#: a tuple (one of those strings), num (> 0), num0 (>= 0), fric (in FRICTION_RANGE), dims (list > 0), file (path).
_FIELDS: dict[str, Any] = {
    "key": "str",
    "name": "str",
    "source": SOURCES,
    "ycb_id": "str?",
    "paper_name": "str0",
    "shape": SHAPES,
    "dims_m": "dims",
    "grasp_width_m": "num",
    "mass_kg": "num",
    "friction": "fric",
    "spinning_friction": "fric",
    "rolling_friction": "fric",
    "softness": SOFTNESS,
    "contact_stiffness_n_per_m": "num",
    "contact_damping_n_s_per_m": "num0",
    "mesh": "file",
    "urdf": "file",
    "notes": "str0",
}


def _parse_entry(raw: object, *, index: int, path: Path) -> ObjectSpec:
    """Validate one JSON entry and build its ObjectSpec; raises CatalogError naming file, object and field."""
    label = f"#{index}"
    if not isinstance(raw, dict):
        raise CatalogError(path, label, None, f"entry must be a JSON object, got {type(raw).__name__}")
    if isinstance(raw.get("key"), str) and raw["key"]:
        label = raw["key"]
    missing = [f for f in _FIELDS if f not in raw]
    if missing:
        raise CatalogError(path, label, missing[0], f"missing field; every entry needs: {', '.join(_FIELDS)}")
    unknown = sorted(set(raw) - set(_FIELDS))
    if unknown:
        raise CatalogError(path, label, unknown[0], f"unknown field; valid fields: {', '.join(_FIELDS)}")

    def fail(name: str, problem: str) -> CatalogError:
        return CatalogError(path, label, name, f"{problem}, got {raw[name]!r}")

    values: dict[str, Any] = {}
    for name, kind in _FIELDS.items():
        value = raw[name]
        if isinstance(kind, tuple):
            if not isinstance(value, str):
                raise fail(name, f"expected a string, one of {', '.join(kind)}")
            if value not in kind:
                raise fail(name, f"unknown {name}; valid: {', '.join(kind)}")
        elif kind in ("str", "str0", "file"):
            if not isinstance(value, str):
                raise fail(name, "expected a string")
            if kind != "str0" and not value.strip():
                raise fail(name, "expected a non-empty string")
        elif kind == "str?":
            if value is not None and (not isinstance(value, str) or not value.strip()):
                raise fail(name, "expected a non-empty string or null")
        elif kind in ("num", "num0", "fric"):
            if not _is_number(value) or not math.isfinite(value):
                raise fail(name, "expected a finite number")
            value = float(value)
            if kind == "num" and value <= 0.0:
                raise fail(name, "expected a positive number")
            if kind == "num0" and value < 0.0:
                raise fail(name, "expected a number >= 0")
            lo, hi = FRICTION_RANGE
            if kind == "fric" and not lo <= value <= hi:
                raise fail(name, f"expected a coefficient in [{lo:g}, {hi:g}]")
        elif kind == "dims":
            if not isinstance(value, list) or not all(_is_number(v) and math.isfinite(v) for v in value):
                raise fail(name, "expected a list of finite numbers (m)")
            if any(v <= 0.0 for v in value):
                raise fail(name, "expected every size to be positive")
            value = tuple(float(v) for v in value)
        values[name] = value

    if not _KEY_PATTERN.fullmatch(values["key"]):
        raise fail("key", "expected lower-case letters, digits and underscores (keys are used in KEY,KEY lists)")
    n_dims = SHAPE_DIMS[values["shape"]]
    if len(values["dims_m"]) != n_dims:
        raise fail("dims_m", f"shape {values['shape']!r} takes {n_dims} number{'s' if n_dims != 1 else ''}")
    if values["source"] == "ycb" and values["ycb_id"] is None:
        raise fail("ycb_id", "a YCB object needs its YCB id")
    if values["source"] == "extra" and values["ycb_id"] is not None:
        raise fail("ycb_id", "an extra object has ycb_id null")
    resolved = {}
    for name in ("mesh", "urdf"):
        file = (path.parent / values.pop(name)).resolve()
        if not file.is_file():
            raise CatalogError(path, label, name, f"file not found: {file}")
        resolved[f"{name}_path"] = file
    return ObjectSpec(**values, **resolved)


class Catalog:
    """The object set: an ordered, immutable collection of ObjectSpec, indexed by key."""

    def __init__(self, specs: Sequence[ObjectSpec], *, path: Path | None = None):
        self._specs: tuple[ObjectSpec, ...] = tuple(specs)
        self._by_key: dict[str, ObjectSpec] = {s.key: s for s in self._specs}
        if len(self._by_key) != len(self._specs):
            raise ValueError("duplicate keys in catalog")
        self.path = path

    @property
    def keys(self) -> tuple[str, ...]:
        """Object keys, in catalog order."""
        return tuple(s.key for s in self._specs)

    def __getitem__(self, key: str) -> ObjectSpec:
        try:
            return self._by_key[key]
        except (KeyError, TypeError):
            raise UnknownObjectError(str(key), self.keys) from None

    def __iter__(self) -> Iterator[ObjectSpec]:
        return iter(self._specs)

    def __len__(self) -> int:
        return len(self._specs)

    def __contains__(self, key: object) -> bool:
        return key in self._by_key

    def __repr__(self) -> str:
        return f"Catalog({len(self)} objects from {self.path})"

    def select(self, spec: str) -> list[ObjectSpec]:
        """Objects named by a selection string.

        Args:
            spec: "all", "ycb", "extra", or comma-separated keys ("apple,tennis_ball"), in the order given.

        Returns:
            The selected specs (catalog order for "all"/"ycb"/"extra").

        Raises:
            UnknownObjectError: a key the catalog does not list (the message lists the known keys).
            ConfigError: an empty selection or a key named twice.
        """
        text = spec.strip()
        if text == "all":
            return list(self._specs)
        if text in SOURCES:
            return [s for s in self._specs if s.source == text]
        keys = [k.strip() for k in text.split(",")]
        if not text or any(not k for k in keys):
            raise ConfigError.out_of_range("objects", spec, "'all', 'ycb', 'extra' or KEY,KEY,... without empty items")
        seen: set[str] = set()
        for k in keys:
            if k in seen:
                raise ConfigError.out_of_range("objects", spec, f"each key once ({k!r} is repeated)")
            seen.add(k)
        return [self[k] for k in keys]

    def to_frame(self) -> pd.DataFrame:
        """One row per object, one column per ObjectSpec field (paths as strings), plus `is_ycb`."""
        rows = []
        for s in self._specs:
            row = asdict(s)
            row["mesh_path"], row["urdf_path"] = str(s.mesh_path), str(s.urdf_path)
            row["is_ycb"] = s.is_ycb
            rows.append(row)
        columns = [f.name for f in fields(ObjectSpec)] + ["is_ycb"]
        return pd.DataFrame(rows, columns=columns)


def _read_catalog(path: Path) -> Catalog:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CatalogError(path, None, None, "catalog file not found") from None
    except OSError as exc:
        raise CatalogError(path, None, None, f"cannot read the catalog: {exc.strerror}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        problem = f"not valid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}"
        raise CatalogError(path, None, None, problem) from None
    if not isinstance(data, dict):
        problem = f'expected a JSON object {{"format": 1, "objects": [...]}}, got {type(data).__name__}'
        raise CatalogError(path, None, None, problem)
    if data.get("format") != CATALOG_FORMAT:
        raise CatalogError(path, None, "format", f"expected format {CATALOG_FORMAT}, got {data.get('format')!r}")
    objects = data.get("objects")
    if not isinstance(objects, list) or not objects:
        raise CatalogError(path, None, "objects", "expected a non-empty list of entries")
    specs: list[ObjectSpec] = []
    seen: dict[str, int] = {}
    for index, raw in enumerate(objects):
        if isinstance(raw, dict) and raw.get("shape") == "mesh" and "urdf" not in raw:  # a short mesh entry
            from workbench.objects.mesh import parse_mesh_entry

            spec, _ = parse_mesh_entry(raw, index=index, path=path, builtin=_default_catalog)
        else:
            spec = _parse_entry(raw, index=index, path=path)
        if spec.key in seen:
            raise CatalogError(path, spec.key, "key", f"duplicate key (entries #{seen[spec.key]} and #{index})")
        seen[spec.key] = index
        specs.append(spec)
    return Catalog(specs, path=path)


@functools.lru_cache(maxsize=1)
def _default_catalog() -> Catalog:
    return _read_catalog(Path(paths.CATALOG))


def load_catalog(path: str | Path | None = None) -> Catalog:
    """Read and validate a catalog.

    Args:
        path: catalog file; None for the project's `objects_ycb/catalog.json` (read once, then cached).

    Returns:
        The validated Catalog.

    Raises:
        CatalogError: unreadable file, bad JSON (with line and column), or an entry with a missing, unknown or
            invalid field, a duplicate key, or a missing mesh/URDF file. The message names the file, the object
            and the field.
    """
    if path is None:
        return _default_catalog()
    return _read_catalog(Path(path))


def catalog_file(location: str | Path) -> Path:
    """The catalog file a `--catalog` argument names: a folder's `catalog.json`, or the file itself (absolute)."""
    path = Path(location).expanduser()
    if path.is_dir() or (not path.suffix and not path.exists()):
        path = path / CATALOG_FILE
    return path.resolve()


def _user_catalog(path: Path) -> Catalog:
    # read every time (a trial's cost is seconds, this milliseconds): an edited catalog or mesh file is seen
    user = _read_catalog(path)
    builtin = _default_catalog()
    for spec in user:
        if spec.key in builtin:
            raise CatalogError(path, spec.key, "key",
                               f"clashes with the built-in object {spec.key!r} of {builtin.path}; a user catalog "
                               "extends the built-in set, so choose another key")
    return Catalog([*builtin, *user], path=path)


def open_catalog(location: str | Path | None = None) -> Catalog:
    """The object set for a `--catalog` argument: the built-in set, extended by a user catalog.

    A user catalog is a folder holding `catalog.json` (what `workbench objects add` writes) or that file; its
    entries follow the built-in ones, and none may reuse a built-in key. Trials, collections and the web UI
    resolve their objects through this (the path travels in `TrialConfig.catalog`).

    Args:
        location: a user catalog folder or file; None, or the built-in catalog file itself, for the built-in set.

    Returns:
        The Catalog; its `path` is the user catalog file (or the built-in one).

    Raises:
        CatalogError: the user catalog is missing or invalid, or an entry's key clashes with a built-in one.
    """
    if location is None:
        return _default_catalog()
    path = catalog_file(location)
    if path == Path(paths.CATALOG).resolve():
        return _default_catalog()
    if not path.is_file():
        raise CatalogError(path, None, None, "catalog file not found; expected a folder holding "
                                             f"{CATALOG_FILE} (see `workbench objects add`) or that file")
    return _user_catalog(path)


def add_mesh_object(catalog_dir: str | Path, *, key: str, mesh: str | Path, mass_kg: float, softness: str,
                    scale: float = 1.0, friction: float | None = None, name: str | None = None,
                    pinch_axis: list[float] | None = None) -> tuple[ObjectSpec, MeshGeometry, Path]:
    """Add a mesh object to a user catalog folder (created if needed); the built-in catalog is never written.

    Builds the generated files first and writes `catalog.json` last (atomically), so a refused object leaves
    the catalog as it was.

    Args:
        catalog_dir: the user catalog folder.
        key: the new object's key (lower-case letters, digits, underscores), unused by the built-in set and the
            user catalog.
        mesh: the mesh file; stored relative to the folder when inside it, else as an absolute path.
        mass_kg: mass (kg).
        softness: "hard", "compliant" or "soft".
        scale: factor from the file's units to metres (0.001 for millimetres).
        friction: lateral friction coefficient (None: the class median).
        name: display name (None: from the key).
        pinch_axis: the pinch direction in the mesh's frame (None: from the principal axes).

    Returns:
        (the new ObjectSpec, its MeshGeometry, the catalog file).

    Raises:
        CatalogError: a key clash, an invalid value, or a mesh that cannot be used (unreadable, zero volume,
            too large for the hand).
    """
    import shutil

    from workbench.objects.mesh import parse_mesh_entry

    folder = Path(catalog_dir).expanduser().resolve()
    path = folder / CATALOG_FILE
    if folder == Path(load_catalog().path).resolve().parent:
        raise CatalogError(path, key, None, "the built-in catalog is read-only; add objects to a user catalog "
                                            "folder (--catalog DIR)")
    existing: list[dict] = []
    if path.is_file():
        _read_catalog(path)  # the folder's catalog must be valid before it is extended
        existing = json.loads(path.read_text(encoding="utf-8"))["objects"]
    builtin = load_catalog()
    if key in builtin:
        raise CatalogError(path, key, "key", f"clashes with the built-in object {key!r}; choose another key")
    if any(e.get("key") == key for e in existing):
        raise CatalogError(path, key, "key", f"clashes with an object of {path} of the same key; choose another "
                                             "key, or delete that entry first")
    mesh_path = Path(mesh).expanduser().resolve()
    try:
        stored = str(mesh_path.relative_to(folder))
    except ValueError:
        stored = str(mesh_path)
    entry: dict[str, Any] = {"key": key, "name": name or key.replace("_", " "), "shape": "mesh", "mesh": stored,
                             "scale": scale, "mass_kg": mass_kg, "softness": softness}
    if friction is not None:
        entry["friction"] = friction
    if pinch_axis is not None:
        entry["pinch_axis"] = list(pinch_axis)
    created = not folder.exists()
    folder.mkdir(parents=True, exist_ok=True)
    try:
        spec, geometry = parse_mesh_entry(entry, index=len(existing), path=path, builtin=load_catalog)
    except BaseException:
        if created:  # a refused object leaves nothing behind
            shutil.rmtree(folder, ignore_errors=True)
        raise
    from workbench.core.atomic import write_text_atomic

    write_text_atomic(path, json.dumps({"format": CATALOG_FORMAT, "objects": [*existing, entry]}, indent=2) + "\n")
    return spec, geometry, path
