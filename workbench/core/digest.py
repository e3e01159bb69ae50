"""Digests of the files a result depends on: one sha256 of a file's bytes, read in blocks."""

from __future__ import annotations

import hashlib
from pathlib import Path

__all__ = ["file_sha256"]


def file_sha256(path: str | Path) -> str | None:
    """The sha256 of a file's bytes.

    Args:
        path: the file.

    Returns:
        64 lowercase hex digits, or None if the file cannot be read (missing, a directory, no permission).
    """
    digest = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                digest.update(block)
    except OSError:
        return None
    return digest.hexdigest()
