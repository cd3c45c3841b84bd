"""Sphinx configuration of the fmkernel documentation.

Build (warnings are errors, as in CI -- ``tests/test_docs.py`` runs exactly this)::

    .venv/bin/python -m sphinx -W --keep-going -b html docs docs/_build/html

The pages are Markdown (MyST).  ``contents.rst`` is the root: it holds the table of contents of
every page, so that ``index.md`` stays a plain Markdown page readable on a code forge too.  A new
``docs/*.md`` page not filed there yet is listed under "More pages" by :func:`setup`'s hook.
``_ext/fmkernel_run.py`` runs fmkernel commands during the build for the tutorial's output.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any

_HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(_HERE.parent))
sys.path.insert(0, str(_HERE / "_ext"))      # fmkernel_run: real command output in the pages

project = "fmkernel"
author = "the fmkernel authors"
copyright = "2026, the fmkernel authors"
release = "0.1.0"

root_doc = "contents"
extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx_click",
    "fmkernel_run",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "_ext", "Thumbs.db", ".DS_Store"]

# MyST: `[text](page.md#heading)` links need heading anchors; $...$ math in a few pages.
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 4

# A JSON example with "..." in it is still shown (highlighted in relaxed mode): not an error.
suppress_warnings = ["misc.highlighting_failure"]

# autodoc: numpydoc-style docstrings, members in source order, type hints in the description.
autodoc_member_order = "bysource"
autodoc_typehints = "description"
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False

html_theme = "alabaster"
html_title = "fmkernel"
html_static_path: list[str] = []


def _list_unlisted_pages(app: object, docname: str, source: list[str]) -> None:
    """Append the Markdown pages that ``contents.rst`` does not list yet under "More pages",
    so that a page another engineer adds is part of the site before it is filed in its place
    (and ``-W`` does not fail on a page in no toctree)."""
    if docname != root_doc:
        return
    listed = set(re.findall(r"^\s{3}([\w./-]+)\s*$", source[0], re.MULTILINE))
    extra = sorted(p.stem for p in _HERE.glob("*.md") if p.stem not in listed)
    if extra:
        source[0] += ("\n.. toctree::\n   :maxdepth: 2\n   :caption: More pages\n\n"
                      + "".join(f"   {name}\n" for name in extra))


def _reread_root(app: object, env: object, added: set[str], changed: set[str],
                 removed: set[str]) -> list[str]:
    return [root_doc] if added or removed else []     # its "More pages" list may change


def setup(app: Any) -> None:
    app.connect("source-read", _list_unlisted_pages)
    app.connect("env-get-outdated", _reread_root)
