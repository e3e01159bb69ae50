"""Reference pages generated at build time from the code itself, so that they cannot drift from it.

Two directives:

- ``workbench-commands``: every command of `workbench.commands.cli.COMMANDS`, its usage and its arguments, from the
  argparse parser that `workbench COMMAND` builds (`module.configure(parser)`), sub-commands included.
- ``workbench-config``: every field of `TrialConfig` and the config dataclasses it nests, as the TOML tables
  `workbench config` prints: key, unit (from the field name's suffix, `workbench.protocol.settings.unit_of`),
  default and meaning (the `Attributes:` section of the dataclass's docstring).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import re
import typing
from typing import Any

from docutils import nodes
from docutils.parsers.rst import Directive

_CODE = re.compile(r"``([^`]+)``|`([^`]+)`")


def _inline(text: str) -> list[nodes.Node]:
    """Text with `backticked` spans as inline code; nothing else is interpreted (so no markup warnings)."""
    out: list[nodes.Node] = []
    pos = 0
    for m in _CODE.finditer(text):
        if m.start() > pos:
            out.append(nodes.Text(text[pos:m.start()]))
        out.append(nodes.literal(text=m.group(1) or m.group(2)))
        pos = m.end()
    if pos < len(text):
        out.append(nodes.Text(text[pos:]))
    return out


def _paragraph(text: str) -> nodes.paragraph:
    return nodes.paragraph("", "", *_inline(text))


def _table(header: list[str], rows: list[list[str | nodes.Node]], widths: list[int]) -> nodes.table:
    table = nodes.table(classes=["workbench-reference"])
    group = nodes.tgroup(cols=len(header))
    table += group
    for width in widths:
        group += nodes.colspec(colwidth=width)

    def row(cells: list[str | nodes.Node]) -> nodes.row:
        r = nodes.row()
        for cell in cells:
            entry = nodes.entry()
            entry += cell if isinstance(cell, nodes.Node) else _paragraph(cell)
            r += entry
        return r

    head = nodes.thead()
    head += row(list(header))
    group += head
    body = nodes.tbody()
    for cells in rows:
        body += row(cells)
    group += body
    return table


def _section(document: Any, title: str, anchor: str) -> nodes.section:
    section = nodes.section(ids=[nodes.make_id(anchor)], names=[nodes.fully_normalize_name(anchor)])
    section += nodes.title("", "", *_inline(title))
    document.note_implicit_target(section, section)
    return section


# -- commands -----------------------------------------------------------------------------------------------------

def _help(parser: argparse.ArgumentParser, action: argparse.Action) -> str:
    if not action.help or action.help == argparse.SUPPRESS:
        return ""
    text = parser._get_formatter()._expand_help(action)  # noqa: SLF001  (argparse's own %(default)s expansion)
    from workbench.core import paths

    return text.replace(f"{paths.ROOT}/", "")  # the package's own files by their path in it, not on this machine


def _argument_rows(parser: argparse.ArgumentParser) -> list[list[str | nodes.Node]]:
    rows: list[list[str | nodes.Node]] = []
    for action in parser._actions:  # noqa: SLF001
        if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):  # noqa: SLF001
            continue
        if action.option_strings:
            metavar = "" if action.nargs == 0 else " " + (action.metavar or action.dest.upper())
            name = ", ".join(f"{o}{metavar}" for o in action.option_strings)
        else:
            name = action.metavar or action.dest
        choices = "" if action.choices is None else ", ".join(str(c) for c in action.choices)
        default = ""
        if action.option_strings and action.nargs != 0 and action.default not in (None, argparse.SUPPRESS):
            default = repr(action.default) if isinstance(action.default, str) else str(action.default)
        rows.append([nodes.paragraph("", "", nodes.literal(text=name)), _help(parser, action), choices,
                     nodes.paragraph("", "", nodes.literal(text=default)) if default else ""])
    return rows


def _parser_nodes(document: Any, parser: argparse.ArgumentParser, title: str, anchor: str) -> nodes.section:
    section = _section(document, title, anchor)
    if parser.description:
        section += _paragraph(parser.description)
    usage = parser.format_usage().removeprefix("usage: ").strip()
    section += nodes.literal_block(usage, usage, language="text")
    rows = _argument_rows(parser)
    if rows:
        section += _table(["argument", "meaning", "choices", "default"], rows, [22, 52, 14, 12])
    for action in parser._actions:  # noqa: SLF001
        if isinstance(action, argparse._SubParsersAction):  # noqa: SLF001
            for name, sub in action.choices.items():
                section += _parser_nodes(document, sub, f"`{sub.prog}`", sub.prog.replace(" ", "-"))
    return section


def command_parser(name: str) -> argparse.ArgumentParser:
    """The parser `workbench NAME` builds (as `workbench.commands.cli.main` does)."""
    from workbench.commands.cli import COMMANDS

    module_name, help_text = COMMANDS[name]
    parser = argparse.ArgumentParser(prog=f"workbench {name}", description=help_text)
    importlib.import_module(module_name).configure(parser)
    return parser


class CommandsDirective(Directive):
    """Every `workbench` command, from its own parser."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        from workbench.commands.cli import COMMANDS

        document = self.state.document
        return [_parser_nodes(document, command_parser(name), f"`workbench {name}`", f"workbench-{name}")
                for name in COMMANDS]


# -- config -------------------------------------------------------------------------------------------------------

def attribute_docs(cls: type) -> dict[str, str]:
    """Field descriptions from the Google-style `Attributes:` section of a dataclass's docstring."""
    doc = cls.__doc__ or ""
    match = re.search(r"^\s*Attributes:\s*$", doc, re.M)
    out: dict[str, str] = {}
    if not match:
        return out
    current, indent = None, None
    for line in doc[match.end():].splitlines():
        if not line.strip():
            continue
        item = re.match(r"^(\s+)(\w+)(?: \([^)]*\))?: ?(.*)$", line)
        if item and (indent is None or len(item.group(1)) == indent):
            indent = len(item.group(1))
            current = item.group(2)
            out[current] = item.group(3).strip()
        elif current and indent is not None and len(line) - len(line.lstrip()) > indent:
            out[current] += " " + line.strip()
        else:
            break
    return out


def _default(field: dataclasses.Field) -> Any:
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
        return field.default_factory()  # type: ignore[misc]
    return dataclasses.MISSING


def _toml(value: Any) -> str:
    if value is None:
        return "(unset)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(value)


def config_tables(cls: type, prefix: str = "") -> list[tuple[str, type, list[tuple[str, str, str, str]]]]:
    """(TOML table, dataclass, [(key, unit, default, meaning)]) for `cls` and every dataclass it nests."""
    from workbench.protocol.settings import unit_of

    hints = typing.get_type_hints(cls)
    docs = attribute_docs(cls)
    rows, nested = [], []
    for field in dataclasses.fields(cls):
        if not field.init:
            continue
        t = hints.get(field.name)
        if isinstance(t, type) and dataclasses.is_dataclass(t):
            nested.extend(config_tables(t, f"{prefix}{field.name}."))
            continue
        rows.append((field.name, unit_of(field.name) or "", _toml(_default(field)), docs.get(field.name, "")))
    return [(prefix.rstrip("."), cls, rows), *nested]


class ConfigDirective(Directive):
    """Every field of `TrialConfig`'s tree, table by table."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        from workbench.protocol.config import TrialConfig

        document = self.state.document
        out: list[nodes.Node] = []
        for table, cls, rows in config_tables(TrialConfig):
            title = f"`[{table}]`" if table else "Top level"
            section = _section(document, title, f"config-{table or 'top'}")
            summary = (cls.__doc__ or "").strip().split("\n\n", 1)[0].replace("\n", " ")
            section += _paragraph(f"`{cls.__module__}.{cls.__qualname__}`: {summary}")
            section += _table(["key", "unit", "default", "meaning"],
                              [[nodes.paragraph("", "", nodes.literal(text=k)), u,
                                nodes.paragraph("", "", nodes.literal(text=d)), m] for k, u, d, m in rows],
                              [20, 8, 12, 60])
            out.append(section)
        return out


# -- docstrings -----------------------------------------------------------------------------------------------------
# The house writes docstrings in Google style with `single backticks` for code, and other engineers edit them
# all the time; the guide must build from whatever they write, without a warning and without silencing any.
# Two hooks on autodoc: before napoleon, `code` becomes an inline literal; after napoleon, a docstring that still
# is not valid reStructuredText is shown as it was written, as a literal block, instead of warning.

_SINGLE_TICKS = re.compile(r"(?<![`:\w\\])`([^`\n]+)`(?![`_])")
_ORIGINALS: dict[tuple[str, str], list[str]] = {}
_HARMLESS = ("Unknown interpreted text role", "Unknown directive type", "No role entry", "No directive entry",
             'Unknown target name', 'Duplicate explicit target name', 'Duplicate implicit target name')


def _literal_ticks(app: Any, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    _ORIGINALS[(what, name)] = list(lines)

    def literal(m: re.Match) -> str:
        after = m.string[m.end():m.end() + 1]
        return f"``{m.group(1)}``" + ("\\ " if after and (after.isalnum() or after in "(") else "")

    lines[:] = [_SINGLE_TICKS.sub(literal, line) for line in lines]


def _rst_problems(text: str, env: Any = None) -> list[str]:
    import io

    from docutils.core import publish_doctree
    from docutils.utils import SystemMessage

    try:  # Sphinx's roles are registered with docutils and read `settings.env`
        tree = publish_doctree(text, settings_overrides={"report_level": 5, "halt_level": 5, "env": env,
                                                         "warning_stream": io.StringIO(), "file_insertion_enabled": False})
    except SystemMessage as exc:  # pragma: no cover - halt_level 5 never halts
        return [str(exc)]
    except Exception:  # noqa: BLE001 - a role that needs more than the env: the real parse will say
        return []
    problems = []
    for message in tree.findall(nodes.system_message):
        text = message.astext()
        if message["level"] >= 2 and not any(h in text for h in _HARMLESS):
            problems.append(text)
    return problems


def _literal_if_not_rst(app: Any, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    if not lines or not _rst_problems("\n".join(lines), app.env):
        return
    original = _ORIGINALS.get((what, name), lines)
    lines[:] = ["::", ""] + [f"    {line}" if line.strip() else "" for line in original] + [""]


def setup_docstrings(app: Any) -> None:
    app.connect("autodoc-process-docstring", _literal_ticks, priority=400)   # napoleon: 500
    app.connect("autodoc-process-docstring", _literal_if_not_rst, priority=600)


def setup(app: Any) -> dict[str, Any]:
    app.add_directive("workbench-commands", CommandsDirective)
    app.add_directive("workbench-config", ConfigDirective)
    setup_docstrings(app)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
