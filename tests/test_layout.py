"""The README's layout table matches the tree: every folder has a row, every module is named in its folder's row."""

import re
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def _layout_rows() -> dict[str, str]:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    table = text.split("## Layout", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in table.splitlines():
        m = re.match(r"\| `([^`]+)/` \| (.*) \|$", line)
        if m:
            rows[m.group(1)] = m.group(2)
    return rows


def test_every_folder_of_the_checkout_has_a_row():
    rows = _layout_rows()
    folders = {p.name for p in REPO.iterdir() if p.is_dir() and (not p.name.startswith(".") or p.name == ".ci")
               and not p.name.endswith(".egg-info") and p.name not in ("build", "dist", "__pycache__")}
    assert folders <= set(rows), f"folders without a layout row: {sorted(folders - set(rows))}"
    assert set(rows) <= folders, f"layout rows for missing folders: {sorted(set(rows) - folders)}"


def test_every_module_is_named_in_its_packages_row_and_every_named_module_exists():
    rows = _layout_rows()
    for package in ("workbench", "web"):
        modules = {p.relative_to(REPO / package).as_posix() for p in (REPO / package).rglob("*.py")
                   if p.name != "__init__.py" and "__pycache__" not in p.parts}
        named = set(re.findall(r"`([\w/]+\.py)`", rows[package]))
        assert modules == named, (f"{package}/: not in the README's layout row {sorted(modules - named)}, "
                                  f"named but missing {sorted(named - modules)}")
        for sub in {p.parent.relative_to(REPO / package).as_posix() for p in (REPO / package).rglob("__init__.py")} - {"."}:
            assert f"`{sub}/`" in rows[package], f"{package}/{sub}/: a subpackage without its own mention"


def test_every_package_of_the_checkout_is_in_the_wheel():
    text = (REPO / "pyproject.toml").read_text(encoding="utf-8")
    listed = set(re.findall(r'"([\w.]+)"', text.split("packages = [", 1)[1].split("]", 1)[0]))
    for package in ("workbench", "web"):
        found = {".".join(p.parent.relative_to(REPO).parts) for p in (REPO / package).rglob("__init__.py")}
        assert found <= listed, f"packages pyproject.toml does not ship: {sorted(found - listed)}"


def test_the_readmes_command_table_lists_every_command_and_no_other():
    from workbench.commands.cli import COMMANDS

    text = (REPO / "README.md").read_text(encoding="utf-8")
    table = text.split("## Commands", 1)[1].split("\n## ", 1)[0]
    listed = re.findall(r"^\| `workbench ([\w-]+)", table, flags=re.MULTILINE)
    commands = {name for name in listed if not name.startswith("-")}
    assert commands == set(COMMANDS), (f"README rows without a command {sorted(commands - set(COMMANDS))}, "
                                       f"commands without a row {sorted(set(COMMANDS) - commands)}")
    assert {"--version", "--result"} <= set(re.findall(r"^\| `workbench (--[\w-]+)", table, flags=re.MULTILINE))
