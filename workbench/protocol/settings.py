"""Settings files: every field of the trial's config dataclasses, read from and written as TOML.

    workbench config > my.toml        # the defaults, every field with its unit and meaning
    workbench trial --object plum --config my.toml

The schema is the dataclasses themselves (`TrialConfig` and what it nests: `WorldConfig`, `ProtocolConfig`,
`OperatorConfig`, the controllers' configs, ...): a nested dataclass is a TOML table (`[world.physics]`), a field
a key. A field added to any of them is covered without a change here. A file may set any subset; the rest keep
their defaults. Unknown tables or keys and values of the wrong type are refused naming the dotted path and what
was expected; values out of range are refused by the dataclasses' own checks, with the dotted path prefixed.
TOML has no null: a field whose default is None (a path such as `catalog`) is written as a comment and unset by
leaving it out.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import math
import re
import types
import typing
from pathlib import Path
from typing import Any

from workbench.core.errors import ConfigError

#: Units of field-name suffixes (the house rule: units in field names), longest first.
_UNIT_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("_n_s_per_rad", "N s/rad"), ("_n_per_rad_s", "N/(rad s)"), ("_counts_per_n", "counts/N"),
    ("_n_s_per_m", "N s/m"), ("_n_per_rad", "N/rad"), ("_n_per_m", "N/m"), ("_per_n_s", "1/(N s)"),
    ("_s_per_n", "s/N"), ("_n_m_s", "N m s/rad"), ("_kg_m2", "kg m^2"), ("_m_s2", "m/s^2"), ("_rad_s", "rad/s"),
    ("_m_s", "m/s"), ("_n_m", "N m"), ("_per_n", "1/N"), ("_m2", "m^2"), ("_deg", "deg"), ("_rad", "rad"),
    ("_counts", "counts"), ("_kg", "kg"), ("_s", "s"), ("_n", "N"), ("_m", "m"),
)


def unit_of(name: str) -> str | None:
    """The unit a field name declares by its suffix ("grip_init_n" -> "N"), or None (dimensionless, flags)."""
    for suffix, unit in _UNIT_SUFFIXES:
        if name.endswith(suffix):
            return unit
    return None


@functools.lru_cache(maxsize=None)
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


@functools.lru_cache(maxsize=None)
def _descriptions(cls: type) -> dict[str, str]:
    """Field descriptions from the Google-style `Attributes:` section of a dataclass's docstring."""
    doc = cls.__doc__ or ""
    out: dict[str, str] = {}
    match = re.search(r"^\s*Attributes:\s*$", doc, re.M)
    if not match:
        return out
    current = None
    for line in doc[match.end():].splitlines():
        item = re.match(r"^\s{8}(\w+): (.*)$", line)
        if item:
            current = item.group(1)
            out[current] = item.group(2).strip()
        elif current and re.match(r"^\s{12,}\S", line):
            out[current] += " " + line.strip()
        elif line.strip():
            current = None
    return out


def _is_config(t: Any) -> bool:
    return isinstance(t, type) and dataclasses.is_dataclass(t)


def _optional(t: Any) -> tuple[Any, bool]:
    """(the type without None, whether None is allowed)."""
    args = typing.get_args(t)
    if (typing.get_origin(t) in (typing.Union, types.UnionType)) and type(None) in args:
        rest = [a for a in args if a is not type(None)]
        return (rest[0] if len(rest) == 1 else typing.Union[tuple(rest)]), True
    return t, False


def _expected(t: Any) -> str:
    t, optional = _optional(t)
    origin = typing.get_origin(t)
    if t is bool:
        text = "true or false"
    elif t is int:
        text = "an integer"
    elif t is float:
        text = "a number"
    elif t in (str, Path):
        text = "a string"
    elif origin is typing.Literal:
        text = "one of " + ", ".join(repr(a) for a in typing.get_args(t))
    elif origin in (tuple, list):
        text = "an array"
    else:
        text = str(t)
    return text + (" (leave the key out for None)" if optional else "")


def _convert(value: Any, t: Any, where: str) -> Any:
    """A TOML value as the field's type, or a ConfigError naming `where` and what was expected."""
    t, _ = _optional(t)
    origin = typing.get_origin(t)

    def fail() -> ConfigError:
        return ConfigError(f"invalid setting {where}={value!r}; expected {_expected(t)}")

    if t is bool:
        if not isinstance(value, bool):
            raise fail()
        return value
    if t is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise fail()
        return value
    if t is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise fail()
        return float(value)
    if t in (str, Path):
        if not isinstance(value, str):
            raise fail()
        return t(value)
    if origin is typing.Literal:
        if value not in typing.get_args(t):
            raise fail()
        return value
    if origin in (tuple, list):
        if not isinstance(value, list):
            raise fail()
        args = typing.get_args(t)
        element = args[0] if args else Any
        items = [v if element is Any else _convert(v, element, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    return value


def build(cls: type, table: dict[str, Any], *, where: str = "") -> Any:
    """An instance of config dataclass `cls` from a (parsed TOML) table; missing keys keep their defaults.

    Args:
        cls: the dataclass, e.g. `TrialConfig`.
        table: keys and nested tables.
        where: the dotted path of `table` (for messages).

    Raises:
        ConfigError: an unknown key, a value of the wrong type, or a value the dataclass refuses; the message
            names the dotted path.
    """
    if not isinstance(table, dict):
        raise ConfigError(f"invalid setting {where}={table!r}; expected a table of {cls.__name__} settings")
    hints = _hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(table) - set(fields))
    if unknown:
        path = f"{where}.{unknown[0]}" if where else unknown[0]
        raise ConfigError(f"unknown setting {path}; {cls.__name__} takes: {', '.join(fields)}")
    kwargs = {}
    for name, value in table.items():
        path = f"{where}.{name}" if where else name
        t = hints[name]
        if _is_config(t):
            kwargs[name] = build(t, value, where=path)
        elif isinstance(value, dict):
            raise ConfigError(f"invalid setting {path}: a table; expected {_expected(t)}")
        else:
            kwargs[name] = _convert(value, t, path)
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        if not where:
            raise
        message = str(exc)
        for name in fields:  # the dataclass names the leaf; the reader needs the whole path
            message = re.sub(rf"\b(setting |setting: |^){name}\b", rf"\g<1>{where}.{name}", message)
        message = re.sub(r"^(?!invalid setting )", f"invalid settings [{where}]: ", message)
        raise ConfigError(message) from None
    except TypeError as exc:  # a field without a default that the file did not give
        raise ConfigError(f"invalid settings [{where or cls.__name__}]: {exc}") from None


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, Path):
        value = str(value)
    if isinstance(value, str):
        import json

        return json.dumps(value)  # a TOML basic string: JSON's escapes are TOML's
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise ConfigError(f"cannot write {type(value).__name__} {value!r} as TOML")


def to_toml(config: Any, *, comments: bool = True) -> str:
    """A config dataclass as TOML that `load` reads back to an equal config.

    Args:
        config: e.g. `TrialConfig()`.
        comments: write each field's meaning (from its class docstring) and unit (from its name) beside it.

    Returns:
        The TOML text: top-level keys, then one `[dotted.table]` per nested dataclass.
    """
    lines: list[str] = []

    def emit(obj: Any, where: str) -> None:
        cls = type(obj)
        descriptions = _descriptions(cls)
        scalars = [f for f in dataclasses.fields(obj) if not dataclasses.is_dataclass(getattr(obj, f.name))]
        tables = [f for f in dataclasses.fields(obj) if dataclasses.is_dataclass(getattr(obj, f.name))]
        if scalars:
            if where:
                lines.append("")
                if comments and cls.__doc__:
                    lines.append(f"# {cls.__name__}: {cls.__doc__.strip().splitlines()[0]}")
                lines.append(f"[{where}]")
            for f in scalars:
                value = getattr(obj, f.name)
                unit = unit_of(f.name)
                if comments and f.name in descriptions:
                    lines.append(f"# {descriptions[f.name]}")
                tail = f"  # {unit}" if comments and unit else ""
                if value is None:  # TOML has no null: show the key commented out
                    lines.append(f'# {f.name} = "..."')
                else:
                    lines.append(f"{f.name} = {_toml_value(value)}{tail}")
        for f in tables:
            emit(getattr(obj, f.name), f"{where}.{f.name}" if where else f.name)

    if comments:
        lines += [f"# {type(config).__name__}: every setting of a trial, with its default. Units are in the names",
                  "# (SI inside: _s seconds, _n newtons, _m metres, _rad radians; _deg degrees at the iCub's edges).",
                  "# Pass a file with any subset to `--config FILE.toml`; left-out keys keep these defaults."]
    emit(config, "")
    return "\n".join(lines).lstrip("\n") + "\n"


def load(path: str | Path, cls: type | None = None) -> Any:
    """Read a settings file into a config dataclass (default `TrialConfig`).

    Raises:
        ConfigError: the file is missing or not valid TOML (with line and column), or a setting is unknown,
            mistyped or out of range (named by its dotted path).
    """
    import tomllib

    if cls is None:
        from workbench.protocol.config import TrialConfig

        cls = TrialConfig
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"--config {path}: file not found; expected a TOML file (see `workbench config`)") from None
    except OSError as exc:
        raise ConfigError(f"--config {path}: cannot read it: {exc.strerror}") from None
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"--config {path}: not valid TOML: {exc}") from None
    try:
        return build(cls, table)
    except ConfigError as exc:
        raise ConfigError(f"--config {path}: {exc}") from None


def add_config_argument(parser: argparse.ArgumentParser) -> None:
    """The `--config FILE.toml` option of the commands that run trials."""
    parser.add_argument("--config", default=None, metavar="FILE.toml",
                        help="trial settings (any subset of `workbench config`'s output)")


def trial_config(args: argparse.Namespace) -> Any:
    """The TrialConfig of a command: the defaults, then `--config FILE.toml`, then `--catalog DIR`.

    A `--catalog` on the command line replaces a `catalog` the file sets.
    """
    from workbench.protocol.config import TrialConfig

    file = getattr(args, "config", None)
    config = load(file) if file else TrialConfig()
    catalog = getattr(args, "catalog", None)
    if catalog is not None:
        config = dataclasses.replace(config, catalog=str(catalog))
    return config
