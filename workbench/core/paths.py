"""Where the workbench reads its models and where it writes its outputs: the one place that decides both.

Models (read only). The hand (`urdf/`), the object set (`objects_ycb/`) and the committed artefacts
(`data/stable_grasp/`) live at the top of the repository, which is their source of truth. A wheel carries
copies of them inside the package, as `workbench/assets/` with the same layout (pyproject.toml maps the
folders there). `ROOT` is the first of:

1. `$TACTILE_WORKBENCH_ROOT`, if set (a folder with that layout);
2. the checkout around this package, if it holds the models (a git clone, an editable install, PYTHONPATH);
3. `workbench/assets/` of the installed package, found through `importlib.resources`.

Outputs never go under `ROOT` or the package. Datasets and reproduce outputs go where the user works: the path
given (`--out`, `--runs-dir`) or the current directory (`default_runs_dir()`, `default_reproduce_dir()`). Caches
(such as generated collision meshes) and user catalogs go to per-user directories (`user_cache_dir()`,
`user_data_dir()`, `user_catalogs_dir()`; platformdirs: on Linux `$XDG_CACHE_HOME/tactile-workbench`, default
`~/.cache/tactile-workbench`, and `$XDG_DATA_HOME/tactile-workbench`, default `~/.local/share/tactile-workbench`).
Editable installs and checkouts behave the same way. The functions return paths and create nothing: the
writer creates the folder it writes into.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

import platformdirs

#: The name of the per-user directories (the distribution's name).
APP_NAME = "tactile-workbench"

#: Files that make a folder a model root (checked before choosing a checkout over the bundled copy).
_MARKERS = ("urdf/icub_right_hand.urdf", "objects_ycb/catalog.json", "data/stable_grasp/gmm.json")


def is_model_root(path: Path) -> bool:
    """True if `path` holds the hand, the catalog and the stable-grasp model in the repository's layout."""
    return all((path / marker).is_file() for marker in _MARKERS)


def bundled_root() -> Path:
    """The models carried inside the installed package (`workbench/assets/`; present in a wheel install).

    Raises:
        RuntimeError: the package is not on a file system (a zip import): PyBullet reads models from files.
    """
    bundled = resources.files("workbench") / "assets"
    if not isinstance(bundled, Path):
        raise RuntimeError(f"the workbench package must be installed on a file system to read its models; "
                           f"it is at {bundled!r}")
    return bundled


def find_root() -> Path:
    """The folder the models are read from: `$TACTILE_WORKBENCH_ROOT`, else the checkout, else the package's copy."""
    override = os.environ.get("TACTILE_WORKBENCH_ROOT")
    if override:
        return Path(override)
    checkout = Path(__file__).resolve().parents[2]  # workbench/core/paths.py -> the checkout
    if is_model_root(checkout):
        return checkout
    return bundled_root()


ROOT = find_root()
URDF_DIR = ROOT / "urdf"
HAND_URDF = URDF_DIR / "icub_right_hand.urdf"
OBJECTS_DIR = ROOT / "objects_ycb"
CATALOG = OBJECTS_DIR / "catalog.json"
#: The committed artefacts (read only; outputs go elsewhere, see the functions below).
DATA_DIR = ROOT / "data"
STABLE_GRASP_DIR = DATA_DIR / "stable_grasp"
#: The stable-grasp GMM every stabilized trial uses unless its config names another (`workbench demonstrate` fits it).
STABLE_GRASP_MODEL = STABLE_GRASP_DIR / "gmm.json"


# ----------------------------------------------------------------------------------------------- outputs


def default_runs_dir() -> Path:
    """Where datasets go when no path is given (`workbench serve`'s batch collections): `./runs` of the cwd."""
    return Path.cwd() / "runs"


def default_reproduce_dir(*, quick: bool = False) -> Path:
    """Where `workbench reproduce` writes without --out: `./reproduce` (`./reproduce-quick`) of the cwd."""
    return Path.cwd() / ("reproduce-quick" if quick else "reproduce")


def default_ablate_dir(*, quick: bool = False) -> Path:
    """Where `workbench ablate` writes without --out: `./ablate` (`./ablate-quick`) of the cwd."""
    return Path.cwd() / ("ablate-quick" if quick else "ablate")


def default_demonstrations_dir() -> Path:
    """Where `workbench demonstrate` writes its demonstrations and model without --out/--model: `./stable_grasp`."""
    return Path.cwd() / "stable_grasp"


def user_cache_dir() -> Path:
    """The per-user cache (files the workbench can regenerate, such as collision meshes)."""
    return platformdirs.user_cache_path(APP_NAME)


def user_data_dir() -> Path:
    """The per-user data directory (files the user made and keeps, such as catalogs of their own objects)."""
    return platformdirs.user_data_path(APP_NAME)


def user_catalogs_dir() -> Path:
    """Where catalogs of the user's own objects are kept (`user_data_dir()/catalogs`)."""
    return user_data_dir() / "catalogs"
