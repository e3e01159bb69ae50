"""The map matches the tree: the README's layout names every folder, the guide's module page every module, the wheel
every package, and the README's command table every command."""

import re
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
MODULE_PAGE = REPO / "docs" / "reference" / "modules.md"


def _layout_folders() -> set[str]:
    """The top-level folders the README's layout tree names (its unindented lines)."""
    text = (REPO / "README.md").read_text(encoding="utf-8")
    section = text.split("## Layout", 1)[1].split("\n## ", 1)[0]
    tree = section.split("```text", 1)[1].split("```", 1)[0]
    return {m.group(1) for m in re.finditer(r"^([\w.-]+)/\s", tree, flags=re.MULTILINE)}


def _ignored(path: Path) -> bool:
    """Whether git ignores this folder (outputs such as `runs/` or a collection's `*.parts/` left in the checkout)."""
    try:
        done = subprocess.run(["git", "check-ignore", "-q", str(path)], cwd=REPO, capture_output=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return False
    return done.returncode == 0


def test_every_folder_of_the_checkout_is_in_the_readmes_layout():
    named = _layout_folders()
    folders = {p.name for p in REPO.iterdir() if p.is_dir() and (not p.name.startswith(".") or p.name == ".ci")
               and not p.name.endswith(".egg-info") and p.name not in ("build", "dist", "__pycache__")
               and not _ignored(p)}
    assert folders <= named, f"folders the README's layout does not name: {sorted(folders - named)}"
    assert named <= folders, f"the README's layout names missing folders: {sorted(named - folders)}"


def _modules() -> dict[str, Path]:
    """Every module of the package by its import name; web/ is imported as workbench.web."""
    out = {}
    for root, prefix in ((REPO / "workbench", "workbench"), (REPO / "web", "workbench.web")):
        for p in root.rglob("*.py"):
            rel = p.relative_to(root)
            if "__pycache__" in rel.parts or (prefix == "workbench" and rel.parts[0] == "web"):
                continue  # workbench/web is the symlink to web/
            out[".".join([prefix, *rel.with_suffix("").parts])] = p
    return out


def test_every_module_is_on_the_guides_module_page_and_every_listed_module_exists():
    text = MODULE_PAGE.read_text(encoding="utf-8")
    listed = re.findall(r"^- `([\w.]+)`: \S", text, flags=re.MULTILINE)
    assert len(listed) == len(set(listed)), "a module listed twice on docs/reference/modules.md"
    modules = {name for name in _modules() if not name.endswith(".__init__")}
    assert modules == set(listed), (f"modules not on docs/reference/modules.md {sorted(modules - set(listed))}, "
                                    f"listed but missing {sorted(set(listed) - modules)}")
    headings = set(re.findall(r"^## `([\w.]+)`", text, flags=re.MULTILINE))
    packages = {name.removesuffix(".__init__") for name in _modules() if name.endswith(".__init__")}
    assert packages <= headings, f"subpackages without their own section: {sorted(packages - headings)}"


def test_every_package_of_the_checkout_is_in_the_wheel():
    text = (REPO / "pyproject.toml").read_text(encoding="utf-8")
    listed = set(re.findall(r'"([\w.]+)"', text.split("packages = [", 1)[1].split("]", 1)[0]))
    found = {name.removesuffix(".__init__") for name in _modules() if name.endswith(".__init__")}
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
