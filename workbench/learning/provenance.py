"""Where a report's numbers came from: the code, the protocol, the model, the config, the objects, the machine.

`report_provenance` is the `provenance` entry of every report (`workbench evaluate`, `analyze`, `ablate`,
`reproduce`, `replicate`; text and JSON): the workbench version and git commit (with a dirty flag; None outside a
git checkout), the protocol version, the stable-grasp model's sha256, sha256 digests of the config in force and
of the catalog (each object's fields and the CONTENTS of its mesh, URDF and the collision hulls its URDF names),
this process's environment (`workbench.data.provenance.environment`) and, for a dataset that carries one, the
collection manifest's own record (seed, trial function, protocol version, environment of the collection).

None of it is a setting: a collection's resume (`workbench.data.parts`) checks its manifest, never the commit.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
import subprocess
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from workbench import __version__
from workbench.core.atomic import jsonable
from workbench.core.digest import file_sha256  # noqa: F401 (public here as before: the catalog's files)
from workbench.data.parts import config_dict
from workbench.data.provenance import environment
from workbench.protocol.stable_grasp import model_path, model_sha256

__all__ = ["MANIFEST_FIELDS", "catalog_digest", "config_digest", "file_sha256", "format_provenance", "git_state",
           "report_provenance", "stable_grasp_digest"]

#: The collection manifest's entries a report repeats (the dataset's `attrs["workbench"]`).
MANIFEST_FIELDS = ("seed", "trial_fn", "protocol_version", "provenance", "catalog_version", "workbench_version",
                   "environment", "trials", "conditions")

_CHECKOUT = Path(__file__).resolve().parents[2]
_URDF_FILE = re.compile(r'filename="([^"]+)"')


def git_state(root: str | Path | None = None) -> dict[str, Any] | None:
    """The checkout's commit and whether tracked files differ from it.

    Args:
        root: the directory to ask (None: the folder holding the `workbench` package).

    Returns:
        {"commit": 40 hex digits, "dirty": bool (tracked files modified; None if git could not tell)}, or None
        when there is no git or no checkout there (an installed wheel): never an exception.
    """
    where = Path(root) if root is not None else _CHECKOUT
    if not (where / ".git").exists():
        return None
    try:
        head = subprocess.run(["git", "-C", str(where), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=20)
        if head.returncode != 0:
            return None
        commit = head.stdout.strip()
        status = subprocess.run(["git", "-C", str(where), "status", "--porcelain", "--untracked-files=no"],
                                capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return None
    dirty = bool(status.stdout.strip()) if status.returncode == 0 else None
    return {"commit": commit, "dirty": dirty}


def _sha256_json(value: Any) -> str:
    text = json.dumps(value, default=jsonable, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _object_files(spec: Any) -> list[Path]:
    """An object's mesh, its URDF and every file the URDF names (visual mesh and collision hulls), sorted."""
    files = {Path(p) for p in (getattr(spec, "mesh_path", None), getattr(spec, "urdf_path", None)) if p}
    urdf = getattr(spec, "urdf_path", None)
    if urdf is not None:
        try:
            text = Path(urdf).read_text(encoding="utf-8")
        except OSError:
            text = ""
        for name in _URDF_FILE.findall(text):
            if "://" not in name:
                files.add((Path(urdf).parent / name).resolve())
    return sorted(files, key=lambda p: (p.name, str(p)))


def catalog_digest(catalog: Any) -> dict[str, Any]:
    """A digest of a catalog: every entry's fields (paths by file name) and its files' contents.

    Args:
        catalog: a `workbench.objects.catalog.Catalog` (or any iterable of ObjectSpec dataclasses).

    Returns:
        {"sha256" (64 hex digits, over the entries in catalog order), "n_objects", "n_files" (files hashed),
        "missing" (files an entry names that cannot be read, by name), "path" (the catalog file's name, or
        None)}.
    """
    outer = hashlib.sha256()
    n_files, missing = 0, []
    specs = list(catalog)
    for spec in specs:
        fields = dataclasses.asdict(spec) if dataclasses.is_dataclass(spec) else {"repr": repr(spec)}
        fields = {k: (Path(v).name if isinstance(v, Path) else v) for k, v in fields.items()}
        contents = []
        for path in _object_files(spec):
            digest = file_sha256(path)
            if digest is None:
                missing.append(path.name)
            else:
                n_files += 1
            contents.append([path.name, digest])
        outer.update(_sha256_json({"fields": fields, "files": contents}).encode("ascii"))
    location = getattr(catalog, "path", None)
    return {"sha256": outer.hexdigest(), "n_objects": len(specs), "n_files": n_files, "missing": missing,
            "path": Path(location).name if location is not None else None}


def config_digest(config: Any, *, source: str) -> dict[str, Any]:
    """The sha256 of a trial config as a collection's manifest records it (`config_dict`: keys sorted).

    Args:
        config: a TrialConfig, or its recorded dict.
        source: where it came from ("given", "defaults", "dataset manifest").

    Returns:
        {"sha256": 64 hex digits, "source"}.
    """
    value = config if isinstance(config, Mapping) else config_dict(config)
    return {"sha256": _sha256_json(value), "source": source}


def stable_grasp_digest(config: Any = None) -> dict[str, Any]:
    """The stable-grasp model a config uses: {"file": its name, "sha256": 64 hex digits or None if unreadable}."""
    model = getattr(config, "stable_grasp_model", None) if not isinstance(config, Mapping) else \
        config.get("stable_grasp_model")
    return {"file": model_path(model or None).name, "sha256": model_sha256(model or None)}


def report_provenance(*, config: Any = None, catalog: Any = None,
                      manifest: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The `provenance` entry of a report.

    Args:
        config: the TrialConfig in force (None: the dataset manifest's config if `manifest` records one, else
            this release's defaults).
        catalog: the catalog in force (None: the config's catalog, else the built-in objects).
        manifest: a dataset's collection manifest (`read_dataset(...).attrs.get("workbench")`), or None.

    Returns:
        {"workbench_version", "git": {"commit", "dirty"} or None, "protocol_version", "stable_grasp_model":
        {"file", "sha256"}, "config": {"sha256", "source"}, "catalog": `catalog_digest`, "environment",
        "collection": the manifest's `MANIFEST_FIELDS` (None without a manifest)}.
    """
    from workbench.objects.catalog import open_catalog
    from workbench.protocol.config import TrialConfig
    from workbench.protocol.trial import PROTOCOL_VERSION

    recorded = (manifest or {}).get("config")
    if config is not None:
        used, source = config, "given"
    elif recorded is not None:
        used, source = recorded, "dataset manifest"
    else:
        used, source = TrialConfig(), "defaults"
    if isinstance(catalog, (str, Path)):
        catalog = open_catalog(catalog)
    if catalog is None:
        location = used.get("catalog") if isinstance(used, Mapping) else getattr(used, "catalog", None)
        try:
            catalog = open_catalog(location)
        except Exception:  # a user catalog recorded by another machine: the built-in set stands in, and says so
            catalog, source = open_catalog(None), source + f" (its catalog {location!r} unreadable: built-in)"
    return {
        "workbench_version": __version__,
        "git": git_state(),
        "protocol_version": PROTOCOL_VERSION,
        "stable_grasp_model": stable_grasp_digest(used),
        "config": config_digest(used, source=source),
        "catalog": catalog_digest(catalog),
        "environment": environment(),
        "collection": None if manifest is None else jsonable({k: manifest.get(k) for k in MANIFEST_FIELDS}),
    }


def format_provenance(p: Mapping[str, Any] | None) -> list[str]:
    """Text lines of a `report_provenance` entry (the last block of every report)."""
    if not p:
        return ["Provenance: not recorded"]
    git = p.get("git")
    code = ("git " + git["commit"] + {True: " (dirty: tracked files modified)", False: " (clean)"}.get(
        git["dirty"], " (dirty: unknown)")) if git else "git: none (not a git checkout)"
    env = p.get("environment") or {}
    cat = p["catalog"]
    lines = [
        "Provenance",
        f"  workbench {p['workbench_version']}, {code}",
        f"  protocol version {p['protocol_version']}; stable-grasp model {p['stable_grasp_model']['file']} sha256 "
        f"{p['stable_grasp_model']['sha256']}",
        f"  config sha256 {p['config']['sha256']} ({p['config']['source']})",
        f"  catalog sha256 {cat['sha256']} ({cat['n_objects']} objects, {cat['n_files']} files hashed"
        + (f"; missing: {', '.join(cat['missing'])}" if cat["missing"] else "") + ")",
        "  environment " + ", ".join(f"{k} {v}" for k, v in env.items() if v is not None),
    ]
    c = p.get("collection")
    if c:
        lines.append(f"  collection: seed {c.get('seed')}, trial function {c.get('trial_fn')}, protocol version "
                     f"{c.get('protocol_version')}, workbench {c.get('workbench_version')}")
    return lines
