"""Sphinx configuration of the pvtol-sym documentation site.

Build it from the repository root with ``python -m sphinx -W --keep-going -b html docs docs/_build/html``.
The Markdown pages are read by MyST; the equations are rendered by MathJax, served from the site itself
(sphinx-mathjax-offline ships it), so the pages need no network.
"""

from __future__ import annotations

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))  # document this checkout, not another installed copy
sys.path.insert(0, str(DOCS / "_ext"))

import pvtol_sym  # noqa: E402

project = "pvtol-sym"
author = "pvtol-sym developers"
copyright = "pvtol-sym developers (MIT licence)"
release = version = pvtol_sym.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # copies MathJax 3 into _static/mathjax and points mathjax_path there
    "numpydoc",
    "pvtol_execute",  # the tutorial's code runs when the site is built
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "_ext", "Thumbs.db", ".DS_Store"]

# MyST: $...$ and $$...$$ (generated/equations.md, generated/claims.md), amsmath environments, ::: fences.
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 3
myst_dmath_double_inline = True

# MathJax from the site's own _static (set again here so the choice is visible in this file).
mathjax_path = "mathjax/tex-chtml.js"

autodoc_member_order = "bysource"
autodoc_typehints = "none"  # numpydoc puts the types in the Parameters sections
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False

html_theme = "alabaster"
html_static_path = ["_static"]
html_css_files = ["pvtol.css"]
html_title = f"pvtol-sym {release}"
html_theme_options = {"description": "The paper 'PVTOL Exact Linearization Control', re-derived and checked",
                      "fixed_sidebar": True, "page_width": "1280px", "sidebar_width": "240px"}
