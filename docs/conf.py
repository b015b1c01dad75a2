"""Sphinx configuration of the mrafsc documentation: the guides of ``docs/*.md`` and an API reference
generated from the package's numpydoc docstrings (``sphinx-build -W -b html docs docs/_build/html``)."""

from importlib.metadata import version as _version

project = "mrafsc"
author = "mrafsc developers"
copyright = "mrafsc developers"
release = _version("mrafsc")
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "README.md"]

# The API reference: one page per module of the package, written at build time into docs/api/generated.
autosummary_generate = True
autosummary_imported_members = False
# A package's page documents what its own modules define; what it re-exports is on their pages.
autodoc_default_options = {"members": True, "show-inheritance": True, "ignore-module-all": True}
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the numpydoc sections state the types, shapes and units
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False

# Headings of the Markdown guides become link targets ("page.md#a-heading").
myst_heading_anchors = 3

html_theme = "alabaster"
html_title = f"mrafsc {release}"
