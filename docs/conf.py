"""Sphinx configuration: the theory pages (MyST Markdown), the tutorials (sphinx-gallery, executed at build time),
the figures of the theory pages (matplotlib's plot directive, drawn at build time) and the API reference
(autosummary + numpydoc, a page per public object).

The build is offline: MathJax comes from the ``sphinx-mathjax-offline`` package (copied into ``_static``), and
nothing is fetched at build or view time.
"""

from pathlib import Path

import furutalab

ROOT = Path(__file__).resolve().parent.parent

project = "furutalab"
author = "the furutalab developers"
release = furutalab.__version__
extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax 3 served from _static/mathjax, no CDN
    "numpydoc",
    "sphinx_gallery.gen_gallery",
    "matplotlib.sphinxext.plot_directive",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "**.ipynb_checkpoints"]
templates_path = ["_templates"]
html_static_path = ["_static"]
html_css_files = ["furutalab.css"]
html_theme = "alabaster"
html_theme_options = {"page_width": "1100px", "sidebar_width": "230px", "fixed_sidebar": True}
html_sidebars = {"**": ["about.html", "navigation.html", "relations.html", "searchbox.html"]}

# MyST: $...$ and $$...$$ math, amsmath environments, and headings as link targets.
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 3
suppress_warnings = ["myst.header"]

# The API: autosummary writes a page per public object (docs/api/), numpydoc renders the docstrings.
autosummary_generate = True
autosummary_imported_members = False
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks: set[str] = set()
autodoc_member_order = "bysource"
autodoc_typehints = "none"
autodoc_default_options = {"members": True, "inherited-members": False}

# Tutorials: examples/tutorials/plot_*.py, run at build time; their figures and output go on the pages.
sphinx_gallery_conf = {
    "examples_dirs": [str(ROOT / "examples" / "tutorials")],
    "gallery_dirs": ["tutorials"],
    "filename_pattern": r"/plot_",
    "within_subsection_order": "FileNameSortKey",
    "abort_on_example_error": True,
    "download_all_examples": False,
    "remove_config_comments": True,
    "image_scrapers": ("matplotlib",),
    "matplotlib_animations": False,
    "doc_module": ("furutalab",),
    "backreferences_dir": "api/backreferences",
    "reference_url": {"furutalab": None},
    "show_memory": False,
    "min_reported_time": 1,
    # the timing pages load DataTables from a CDN: left out (each tutorial's page gives its own run time)
    "write_computation_times": False,
}

# Figures on the theory pages: ``.. plot::`` / ```{plot}``` blocks run at build time.
plot_include_source = False
plot_html_show_source_link = False
plot_html_show_formats = False
plot_formats = [("png", 110)]
plot_rcparams = {"figure.figsize": (7.0, 3.2), "figure.autolayout": True}
