"""The user guide: Sphinx with furo and MyST, built with warnings as errors.

    pip install -e ".[docs]"
    python -m sphinx -W --keep-going -b html docs build/docs

The source root is docs/ itself: the Diataxis sections are folders (tutorials/, howto/, reference/,
explanation/), and the reference pages docs/*.md that code and other READMEs already name stay where they are.
docs/results/ and docs/configs/ are committed command outputs and inputs that the pages link, not pages.
"""

from __future__ import annotations

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / "_ext"))

import workbench  # noqa: E402  (first: it pins OpenBLAS's kernels before numpy loads)

project = "tactile workbench"
author = "tactile workbench contributors"
release = version = workbench.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "workbench_reference",
]

source_suffix = {".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "results/**", "configs/**", "scripts/**", "_ext/**"]

myst_enable_extensions = ["colon_fence", "deflist"]
myst_heading_anchors = 4  # `[...](page.md#a-heading)` links resolve to the heading's slug

# Google-style docstrings (the house style); nitpicky stays off, so a docstring's type names need no targets.
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_description_target = "documented_params"  # no second, undocumented parameter list for dataclasses
autodoc_default_options = {"members": True, "show-inheritance": False}
autodoc_inherit_docstrings = False  # an override without a docstring of its own (gymnasium's Env.step) shows none
nitpicky = False

# Only these known-harmless warning types are quieted, never all of them:
# - myst.xref_missing: none expected; kept loud.
# - ref.python: autodoc's cross-references of the same class name in two modules (e.g. `Placement`).
suppress_warnings: list[str] = []

html_theme = "furo"
html_title = f"tactile workbench {release}"
html_static_path: list[str] = []
