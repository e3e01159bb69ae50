"""The README is a front door that works: its code blocks run, its commands parse, its links resolve.

- every ```python block runs (a block after an `<!-- slow ... -->` line only in the slow tier);
- every `workbench ...` line of a ```bash block parses with the real parser of that command (the one
  `workbench.commands.cli.main` builds), shell variables replaced by placeholders; the cheap ones
  (`workbench objects`, `workbench config`, `--version`, `--help`) run; the guide's (docs/) bash lines parse too;
- at most 150 lines, no commit ids or other hex hashes, and every relative link names a file of the checkout.
"""

from __future__ import annotations

import argparse
import importlib
import re
import shlex
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
README = REPO / "README.md"
_FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```\s*$", re.M | re.S)


def _blocks(language: str, path: Path = README) -> list[tuple[int, str, bool]]:
    """(line number, code, slow) of each fenced block of `language` in `path`."""
    text = path.read_text(encoding="utf-8")
    out = []
    for m in _FENCE.finditer(text):
        if m.group(1) != language:
            continue
        before = text[:m.start()].rstrip("\n").rsplit("\n", 1)[-1]
        out.append((text[:m.start()].count("\n") + 1, m.group(2), before.startswith("<!-- slow")))
    return out


def _python_params():
    return [pytest.param(code, id=f"line{line}", marks=[pytest.mark.slow] if slow else [])
            for line, code, slow in _blocks("python")]


@pytest.mark.parametrize("code", _python_params())
def test_python_block_runs(code, tmp_path, monkeypatch, capsys):
    if "gymnasium" in code:
        pytest.importorskip("gymnasium")
    monkeypatch.chdir(tmp_path)
    exec(compile(code, str(README), "exec"), {"__name__": "__readme__"})
    capsys.readouterr()


def _expand(line: str) -> str:
    """Shell substitutions as placeholders: $(...), ${...}, $NAME."""
    while (start := line.find("$(")) >= 0:  # a command substitution, with its nested parentheses
        depth, end = 0, start + 1
        for end in range(start + 1, len(line)):
            depth += {"(": 1, ")": -1}.get(line[end], 0)
            if depth == 0:
                break
        line = line[:start] + "SUBSTITUTED" + line[end + 1:]
    line = re.sub(r"\$\{[^}]*\}", "VARIABLE", line)
    return re.sub(r"\$\w+", "VARIABLE", line)


def _workbench_commands(path: Path = README) -> list[tuple[int, list[str]]]:
    """(line, argv after `workbench`) of every `workbench` invocation in the bash blocks of `path`."""
    out = []
    for first, code, _ in _blocks("bash", path):
        for offset, line in enumerate(code.splitlines()):
            lexer = shlex.shlex(_expand(line), posix=True, punctuation_chars=True)
            lexer.whitespace_split = True
            lexer.commenters = "#"
            words, segment = list(lexer), []
            for word in [*words, ";"]:
                if word and set(word) <= set(";&|()<>"):
                    if segment and segment[0] == "workbench":
                        out.append((first + 1 + offset, segment[1:]))
                    segment = []
                    if word.startswith(">") or word.startswith("<"):
                        segment = ["redirect target"]  # the file name that follows is not a command
                else:
                    segment.append(word)
    return out


def _parser(name: str) -> argparse.ArgumentParser:
    from workbench.commands.cli import COMMANDS

    module_name, help_text = COMMANDS[name]
    parser = argparse.ArgumentParser(prog=f"workbench {name}", description=help_text)
    importlib.import_module(module_name).configure(parser)
    return parser


COMMAND_LINES = _workbench_commands()
CHEAP = {("objects",), ("config",), ("--version",), ("--help",), ("-h",)}


def test_the_readme_has_workbench_commands():
    assert len(COMMAND_LINES) >= 5, COMMAND_LINES


GUIDE_LINES = [(f"{page.relative_to(REPO)}:{line}", argv) for page in sorted((REPO / "docs").rglob("*.md"))
               if "results" not in page.parts for line, argv in _workbench_commands(page)]


@pytest.mark.parametrize("line, argv", COMMAND_LINES + GUIDE_LINES,
                         ids=[f"line{n}" if isinstance(n, int) else n for n, _ in COMMAND_LINES + GUIDE_LINES])
def test_workbench_line_parses(line, argv):
    """The README's commands, and the guide's too, parse with the parser of the command they name."""
    from workbench.commands.cli import COMMANDS

    line = line if isinstance(line, str) else f"README.md:{line}"
    if argv and argv[0] == "--result":
        argv = argv[2:]
    if not argv or argv[0] in ("--version", "--help", "-h"):
        assert len(argv) <= 1, f"{line}: `workbench {' '.join(argv)}`"
        return
    assert argv[0] in COMMANDS, f"{line}: unknown command {argv[0]!r}"
    try:
        _parser(argv[0]).parse_args(argv[1:])
    except SystemExit as exc:
        pytest.fail(f"{line}: `workbench {' '.join(argv)}` does not parse (exit {exc.code})")


@pytest.mark.parametrize("argv", sorted({tuple(a) for _, a in COMMAND_LINES if tuple(a) in CHEAP}))
def test_cheap_workbench_line_runs(argv, tmp_path, monkeypatch, capsys):
    from workbench.commands.cli import main

    monkeypatch.chdir(tmp_path)
    try:
        code = main(list(argv))
    except SystemExit as exc:  # --version may exit through argparse
        code = exc.code
    assert code == 0
    assert capsys.readouterr().out.strip()


def test_the_cheap_commands_are_in_the_readme():
    ran = {tuple(a) for _, a in COMMAND_LINES}
    assert {("objects",), ("config",), ("--version",)} <= ran, "the README shows the cheap commands, which run"


def test_at_most_150_lines():
    lines = README.read_text(encoding="utf-8").splitlines()
    assert len(lines) <= 150, f"README.md has {len(lines)} lines; the front door keeps to 150"


def test_no_commit_ids_or_hashes():
    text = README.read_text(encoding="utf-8")
    hexes = [w for w in re.findall(r"(?<![\w.%/-])[0-9a-fA-F]{7,}(?![\w.%/-])", text) if re.search(r"\d", w)]
    assert not hexes, f"commit-like hex ids in README.md: {hexes}"


def test_relative_links_resolve():
    text = README.read_text(encoding="utf-8")
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text):
        if "://" in target:
            continue
        assert (REPO / target).exists(), f"README links to {target}, which is not in the checkout"


#: The README's headline table: its column headers as feature sets, its row labels as report entries.
_HEADLINE_SETS = {"Theta_grasp_init": "theta_grasp_init", "Theta_grasp": "theta_grasp", "Theta_all": "theta_all",
                  "tau": "tau", "All": "all"}
_HEADLINE_ROWS = {"stabilized": ("stabilized",), "benchmark": ("benchmark",),
                  "YCB only, stabilized": ("ycb_only", "stabilized"), "YCB only, benchmark": ("ycb_only", "benchmark"),
                  "stabilized, paper": ("paper", "table_i", "stabilized"),
                  "benchmark, paper": ("paper", "table_i", "benchmark"),
                  "YCB only, paper": ("paper", "ycb_only", "stabilized")}


def _headline_table(text: str) -> tuple[str, list[str], dict[str, list[str]]]:
    """(the paragraph before the README's accuracy table, its feature-set columns, row label -> cells)."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| features |"))
    header = [c.strip() for c in lines[start].strip("|").split("|")][1:]
    rows = {}
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        rows[cells[0]] = cells[1:]
    before = "\n".join(lines[max(0, start - 6):start])
    return before, header, rows


def _cell(text: str) -> tuple[float, tuple[float, ...] | None] | None:
    """'57.3 +- 4.3' -> (57.3, (4.3,)); '84.1 [82.0, 86.2]' -> (84.1, (82.0, 86.2)); '82.5' -> (82.5, None);
    '' -> None."""
    if text == "":
        return None
    m = re.fullmatch(r"(\d+\.\d)(?:\s*\+-\s*(\d+\.\d)|\s*\[(\d+\.\d), (\d+\.\d)\])?", text)
    assert m, f"README table cell {text!r}: expected 'mean +- std' or 'mean [low, high]' in percent to one decimal"
    spread = m.group(2), m.group(3), m.group(4)
    return float(m.group(1)), (tuple(float(x) for x in spread if x) or None)


def test_the_readmes_accuracy_table_is_the_committed_results_it_names():
    import json

    before, header, rows = _headline_table(README.read_text(encoding="utf-8"))
    sources = re.findall(r"\]\((docs/results/[^)]+)\)", before)
    assert sources, "the paragraph before the README's accuracy table must link the docs/results file it comes from"
    folder = (REPO / sources[0]).parent
    assert set(header) <= set(_HEADLINE_SETS), header
    replicate = folder / "replicate.json"
    report = json.loads((replicate if replicate.exists() else folder / "report.json").read_text(encoding="utf-8"))
    checked = 0
    for label, cells in rows.items():
        assert label in _HEADLINE_ROWS, f"README table row {label!r}: expected one of {sorted(_HEADLINE_ROWS)}"
        path = _HEADLINE_ROWS[label]
        for column, text in zip(header, cells):
            value = _cell(text)
            if value is None:
                continue
            name = _HEADLINE_SETS[column]
            if path[0] == "paper":
                entry = report["paper"][path[1]][path[2]][name]
                expected = (100 * entry[0], (100 * entry[1],))
            elif replicate.exists():
                entry = report["summary"][path[-1]] if path[0] != "ycb_only" else report["ycb_only"][path[-1]]
                expected = (100 * entry[name]["mean"], tuple(100 * x for x in entry[name]["ci95"]))
            else:
                entry = report
                for key in path:
                    entry = entry[key]
                entry = entry[name]
                expected = (100 * entry["mean"], (100 * entry["std"],))
            # as the reports print them (`workbench.core.formatting.percent`: one decimal); a replicate's cells
            # carry the 95 % interval over the collections, a report's the std over folds
            assert value[0] == float(f"{expected[0]:.1f}"), f"README {label} / {column}: {text}, results {expected[0]:.2f}"
            if value[1] is not None:
                assert len(value[1]) == len(expected[1]), f"README {label} / {column}: {text}, results {expected}"
                assert value[1] == tuple(float(f"{x:.1f}") for x in expected[1]), (
                    f"README {label} / {column}: {text}, results {expected[1]}")
            checked += 1
    assert checked >= 10, checked
