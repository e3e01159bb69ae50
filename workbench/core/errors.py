"""The workbench's exceptions: one family, messages that say what was expected and what arrived."""

from __future__ import annotations

from collections.abc import Iterable


class WorkbenchError(Exception):
    """Base class of every error the workbench raises for bad input or an impossible request.

    The command line prints these as one line (no traceback) and exits with status 2.
    """


class ConfigError(WorkbenchError, ValueError):
    """A setting is outside its valid range."""

    @classmethod
    def out_of_range(cls, name: str, value: object, expected: str) -> "ConfigError":
        return cls(f"invalid setting {name}={value!r}; expected {expected}")


class UnknownObjectError(WorkbenchError, KeyError):
    """An object key that the catalog does not list."""

    def __init__(self, key: str, known: Iterable[str]):
        self.key = key
        self.known = sorted(known)
        super().__init__(f"unknown object {key!r}; known: {', '.join(self.known)}")

    def __str__(self) -> str:  # KeyError would quote the whole message
        return self.args[0]


class CatalogError(WorkbenchError):
    """A malformed entry in the object catalog."""

    def __init__(self, path: object, obj: str | None, field: str | None, problem: str):
        where = f"{path}"
        if obj is not None:
            where += f": object {obj!r}"
        if field is not None:
            where += f", field {field!r}"
        super().__init__(f"{where}: {problem}")


class DatasetError(WorkbenchError):
    """A dataset that cannot be used: missing columns, wrong types, NaN features, bad path."""


class SimulationError(WorkbenchError):
    """The physics produced something unusable (NaN state, exploded bodies)."""


class AccessError(WorkbenchError):
    """A request the server's access rules refuse: a path outside its data directories, a wrong token, a
    bind address that others can reach without permission."""


class LimitError(WorkbenchError):
    """A request over one of the server's limits (queued trials, collection size)."""
