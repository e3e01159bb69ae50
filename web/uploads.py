"""Objects added from the browser: an uploaded mesh file becomes a mesh object of the server's own user catalog.

The upload goes through `workbench.objects.catalog.add_mesh_object`, the same validation and errors as
`workbench objects add`. The catalog folder is the server's (`<runs dir>/uploaded_objects`), never the package's
built-in set; the uploaded file is stored in it under the object's key, so a browser-chosen file name never
becomes a path.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from workbench.core.atomic import write_bytes_atomic
from workbench.core.errors import AccessError, CatalogError, ConfigError, LimitError

UPLOAD_DIR_NAME = "uploaded_objects"
MESH_DIR_NAME = "uploads"
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".glb", ".off")  # formats trimesh reads from a single file
DEFAULT_MAX_UPLOAD_MB = 20.0  # a YCB `textured.obj` is 2..8 MB; a scan beyond 20 MB is better decimated first
SCALES = {"metres (1)": 1.0, "millimetres (0.001)": 0.001, "centimetres (0.01)": 0.01, "inches (0.0254)": 0.0254}


@dataclass(frozen=True)
class UploadSettings:
    """Whether and how much the browser may upload.

    Attributes:
        allowed: the operator allows uploads (`workbench serve --allow-upload`).
        max_upload_mb: the largest mesh file accepted (MB, 10^6 bytes).
    """

    allowed: bool = False
    max_upload_mb: float = DEFAULT_MAX_UPLOAD_MB

    def __post_init__(self) -> None:
        if not 0 < self.max_upload_mb <= 500:
            raise ConfigError.out_of_range("max_upload_mb", self.max_upload_mb, "in (0, 500] MB")

    @property
    def max_upload_bytes(self) -> int:
        return int(self.max_upload_mb * 1e6)

    def describe(self) -> str:
        if not self.allowed:
            return ("Adding objects from the browser is off on this server (start it with `workbench serve "
                    "--allow-upload`), or add them with `workbench objects add KEY --mesh FILE --catalog DIR`.")
        return (f"Mesh files up to {self.max_upload_mb:g} MB ({', '.join(s[1:].upper() for s in MESH_SUFFIXES)}); "
                "the same checks as `workbench objects add`.")


def upload_dir(runs_dir: Path) -> Path:
    """The server's user catalog folder for uploaded objects (inside its runs directory)."""
    return Path(runs_dir).expanduser().resolve() / UPLOAD_DIR_NAME


def mesh_suffix(filename: str) -> str:
    """The upload's mesh format from its file name (lower case, with the dot).

    Raises:
        CatalogError: a name without one of `MESH_SUFFIXES`.
    """
    suffix = Path(str(filename)).suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise CatalogError("upload", None, "mesh", f"uploaded file {filename!r} is not a mesh file trimesh reads; "
                                               f"expected one ending in {', '.join(MESH_SUFFIXES)}")
    return suffix


def parse_mass_g(value: Any) -> float:
    """The mass typed in grams -> kg (the check of its range is `add_mesh_object`'s)."""
    text = str(value).strip()
    try:
        grams = float(text)
    except ValueError:
        raise ConfigError(f"mass must be a number of grams; got {text!r}") from None
    if not grams > 0 or grams != grams or grams == float("inf"):
        raise ConfigError(f"mass must be a positive number of grams; got {text!r}")
    return grams / 1000.0


_lock = threading.Lock()  # one upload at a time: the catalog file is read, extended and replaced


def add_uploaded_object(catalog_dir: Path, settings: UploadSettings, *, filename: str, content: bytes, key: str,
                        mass_kg: float, softness: str, scale: float) -> tuple[Any, Any, Path]:
    """Store an uploaded mesh in the server's catalog folder and add it as a mesh object.

    Args:
        catalog_dir: the server's upload catalog folder (`upload_dir`).
        settings: whether uploads are allowed and the size limit.
        filename: the name the browser sent (only its suffix is used).
        content: the file's bytes.
        key: the new object's key.
        mass_kg: its mass (kg).
        softness: "hard", "compliant" or "soft".
        scale: factor from the file's units to metres.

    Returns:
        (the new ObjectSpec, its MeshGeometry, the catalog file), as `add_mesh_object`.

    Raises:
        AccessError: uploads are off on this server.
        LimitError: the file is larger than the limit.
        CatalogError: what `add_mesh_object` refuses (key clash, unreadable mesh, zero volume, too large for the
            hand), or a file that is not a mesh; nothing is left behind.
    """
    from workbench.objects.catalog import add_mesh_object

    if not settings.allowed:
        raise AccessError("adding objects from the browser is off on this server; expected a server started with "
                          "`workbench serve --allow-upload`")
    if len(content) > settings.max_upload_bytes:
        raise LimitError(f"uploaded file {filename!r} is {len(content) / 1e6:.1f} MB; this server accepts mesh "
                         f"files up to {settings.max_upload_mb:g} MB (--max-upload-mb)")
    if not content:
        raise CatalogError("upload", key, "mesh", f"uploaded file {filename!r} is empty; expected a mesh file")
    suffix = mesh_suffix(filename)
    key = str(key).strip()
    folder = Path(catalog_dir)
    meshes = folder / MESH_DIR_NAME
    with _lock:
        from workbench.objects.catalog import _KEY_PATTERN

        if not _KEY_PATTERN.fullmatch(key):  # checked here too: the key names the stored file
            raise CatalogError(folder / "catalog.json", key, "key", "expected lower-case letters, digits and "
                                                                     "underscores")
        target = meshes / f"{key}{suffix}"
        if target.exists():
            raise CatalogError(folder / "catalog.json", key, "key", f"an uploaded mesh {target.name} is already "
                                                                     "there; choose another key")
        created_folder = not folder.exists()
        meshes.mkdir(parents=True, exist_ok=True)
        write_bytes_atomic(target, content)
        try:
            return add_mesh_object(folder, key=key, mesh=target, mass_kg=mass_kg, softness=softness, scale=scale)
        except BaseException:
            target.unlink(missing_ok=True)  # a refused object leaves nothing behind
            if created_folder:
                import shutil

                shutil.rmtree(folder, ignore_errors=True)
            raise
