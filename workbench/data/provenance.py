"""A collection's provenance: what decides its results, and the machine and libraries that produced them.

`collection_manifest` builds the manifest a collection writes into its parts directory and its dataset
(`workbench.data.parts`): the settings that decide results (`RESULT_SETTINGS`, checked on resume) and what is
only recorded (the workbench version, `environment()`: interpreter, numerical libraries, CPU, BLAS kernels).
"""

from __future__ import annotations

import json
import platform
import sys
from collections.abc import Sequence
from importlib import metadata
from typing import Any

from workbench import __version__
from workbench.core.atomic import jsonable
from workbench.core.errors import WorkbenchError
from workbench.data.parts import FORMAT_VERSION, config_dict, entry_fingerprint
from workbench.data.trial_function import TrialFunction, trial_fn_name

#: The distributions whose versions `environment()` records.
_DISTRIBUTIONS = ("numpy", "scipy", "pybullet", "pandas", "scikit-learn")


def environment() -> dict[str, str | None]:
    """The interpreter, the numerical libraries and the machine that run the trials (recorded in a collection's
    manifest)."""
    out: dict[str, str | None] = {"python": platform.python_version(), "system": platform.system(),
                                  "machine": platform.machine(), "cpu": cpu_model()}
    for dist in _DISTRIBUTIONS:
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    out["blas_kernels"] = blas_kernels()
    return out


def blas_kernels() -> str | None:
    """The kernels numpy's OpenBLAS runs ("Haswell" where `workbench` pins them, README "Same seed, same bits")."""
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return None
    import numpy  # noqa: F401  (loads numpy's BLAS, so that it is listed)

    names = [i.get("architecture") for i in threadpool_info() if i.get("internal_api") == "openblas"]
    return names[0] if names else None


def cpu_model() -> str | None:
    """The CPU's model name (`/proc/cpuinfo`, else `platform.processor()`), or None."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or None


def protocol_version(fn: TrialFunction) -> Any:
    """The trial function's module's `PROTOCOL_VERSION` (any JSON value), or None."""
    module = sys.modules.get(getattr(fn, "__module__", ""), None)
    return getattr(module, "PROTOCOL_VERSION", None)


def trial_fn_provenance(fn: TrialFunction, config: Any) -> Any:
    """What the trial function's module reports, via an optional `provenance(config) -> dict`, about inputs
    that decide results but are not in the config (e.g. a digest of a trained model file), or None.

    Raises:
        WorkbenchError: the hook returned something that is not JSON-able.
    """
    module = sys.modules.get(getattr(fn, "__module__", ""), None)
    hook = getattr(module, "provenance", None)
    if not callable(hook):
        return None
    try:
        return json.loads(json.dumps(hook(config), default=jsonable, sort_keys=True))
    except TypeError as exc:
        raise WorkbenchError(f"{module.__name__}.provenance returned something not JSON-able: {exc}") from None


def collection_manifest(*, seed: int, trial_fn: TrialFunction, config: Any, catalog: Any,
                        object_keys: Sequence[str]) -> dict[str, Any]:
    """The manifest of a collection: the settings that decide its results, then what is only recorded.

    Args:
        seed: the collection's seed.
        trial_fn: the trial function (recorded by name, `trial_fn_name`).
        config: the config passed to every trial (`config_dict` of it is recorded).
        catalog: the catalog the objects come from (its `version`, and each entry's fingerprint).
        object_keys: the selected objects.

    Returns:
        The manifest, a JSON-able dict.
    """
    return {
        "format": FORMAT_VERSION,
        "seed": seed,
        "trial_fn": trial_fn_name(trial_fn),
        "protocol_version": protocol_version(trial_fn),
        "provenance": trial_fn_provenance(trial_fn, config),
        "catalog_version": getattr(catalog, "version", None),
        "config": config_dict(config),
        "objects": {k: entry_fingerprint(catalog[k]) for k in object_keys},
        # Recorded, not checked on resume: a new release may resume parts whose results it would reproduce
        # (protocol_version and provenance decide that); this is the version that wrote the files.
        "workbench_version": __version__,
        # Recorded, not checked: same seed, same bits holds on one environment; another CPU or another release
        # of these libraries may change last bits that the contact dynamics amplify (README, "Results").
        "environment": environment(),
    }
