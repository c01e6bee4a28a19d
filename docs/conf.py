"""Sphinx configuration of the delta_gym documentation (builds offline: no intersphinx)."""

from __future__ import annotations

import re
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(ROOT))

project = "delta_gym"
author = "delta_gym developers"
copyright = "2026, delta_gym developers"  # noqa: A001
release = version = "0.1.0"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "delta_env_tables",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]
templates_path = ["_templates"]
html_theme = "furo"
html_title = "delta_gym"
highlight_language = "none"  # the command blocks are shell lines and tables, not Python

myst_heading_anchors = 3
myst_enable_extensions = ["colon_fence"]

autosummary_generate = True
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # signatures stay short; the docstrings name the types and units
napoleon_google_docstring = True
napoleon_numpy_docstring = False


def _deprecated_modules() -> list[str]:
    """Modules that only forward to a new home and warn on import (left out of the API reference)."""
    found = []
    for path in (ROOT / "delta_gym").rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        shim = re.search(r"^__getattr__, __dir__, __all__ = deprecation\.moved\(", text, flags=re.M)
        if shim or re.search(r"warnings\.warn\([^)]*DeprecationWarning", text, flags=re.S):
            parts = path.relative_to(ROOT).with_suffix("").parts
            found.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return sorted(found)


autosummary_context = {"deprecated_modules": _deprecated_modules()}
autodoc_inherit_docstrings = False  # Gymnasium's own docstrings (Env.step, ...) are not ours to lint


def _plain_bars(app, what, name, obj, options, lines):
    """Docstrings write norms as |x|: a literal bar, not a reStructuredText substitution."""
    lines[:] = [line.replace("|", "\\|") for line in lines]


def setup(app):
    app.connect("autodoc-process-docstring", _plain_bars)
