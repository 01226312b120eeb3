"""Sphinx configuration: the theory pages (MyST Markdown), the tutorials (sphinx-gallery, executed at build time),
the figures of the theory pages (matplotlib's plot directive, drawn at build time) and the API reference
(autosummary + numpydoc, a page per public object).

The build is offline: MathJax comes from the ``sphinx-mathjax-offline`` package (copied into ``_static``), and
nothing is fetched at build or view time.
"""

import importlib
import inspect
import re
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


# Docstrings are plain numpydoc text written for readers of the source, where ``|x|`` is an absolute value;
# in reST it would be a substitution reference. Escape it (outside inline literals and tables), and keep the
# ``..`` of an index range inside a literal from ending autosummary's one-line summary.
_LITERAL = re.compile(r"(``.+?``)")
_DOC = re.compile(r"(?<![\w/])docs/([a-z][a-z0-9_-]*)\.md\b")
_PAGES = {p.stem for p in Path(__file__).parent.glob("*.md")}
_BARS = re.compile(r"(?<![\\|\w])\|(?=[^\s|])([^|\n]*?[^\s|\\])\|(?![\w|_])")


def _escape_docstring(app, what, name, obj, options, lines):  # noqa: ARG001 (Sphinx's signature)
    for i, line in enumerate(lines):
        if line.lstrip().startswith(("|", "+")):
            continue
        parts = _LITERAL.split(line)
        for j in range(0, len(parts), 2):
            parts[j] = _BARS.sub(r"\\|\1\\|", parts[j])
            parts[j] = _DOC.sub(_doc_link, parts[j])
        for j in range(1, len(parts), 2):
            parts[j] = parts[j].replace(" .. ", " \u2025 ")
        lines[i] = "".join(parts)


def _doc_link(m):
    """``docs/ofsmc.md`` in a docstring, a link to that theory page here (the API's way back to the theory)."""
    return f":doc:`/{m.group(1)}`" if m.group(1) in _PAGES else m.group(0)


def _resolve(name):
    """The object a dotted name reaches by import and attribute access, or None."""
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


def _canonical_reference(app, env, node, contnode):
    """Resolve a reference through an alias (``furutalab.ofsmc.design``, ``furutalab.ident.tsp``, or a short
    name a module imports, ``PendulumParams``) to the page of the object where it is defined
    (``furutalab.control.ofsmc.design``)."""
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "")
    # a dotted furutalab name, or a short one as the docstring's module (or the top level) sees it
    here = node.get("py:module")
    tries = [target] if target.startswith("furutalab.") else [f"{here}.{target}", f"furutalab.{target}"]
    page = _resolve(node.get("refdoc", "").rsplit("/", 1)[-1])  # on an object's own page: the module defining it
    if not target.startswith("furutalab.") and getattr(page, "__module__", None):
        tries.insert(1, f"{page.__module__}.{target}")
    for name in tries:
        obj = _resolve(name)
        if obj is not None:
            break
    else:
        return None
    if inspect.ismodule(obj):
        canonical = obj.__name__
    elif hasattr(getattr(obj, "py_func", obj), "__qualname__"):
        obj = getattr(obj, "py_func", obj)  # a compiled kernel: its Python function
        canonical = f"{obj.__module__}.{obj.__qualname__}"
    else:  # a constant: documented where this name reached it
        canonical = name
    if not canonical.startswith("furutalab."):
        return None
    if canonical == target:
        return None
    new = node.deepcopy()
    new["reftarget"] = canonical
    return env.get_domain("py").resolve_xref(
        env, node["refdoc"], app.builder, node["reftype"], canonical, new, contnode
    )


def setup(app):
    app.connect("autodoc-process-docstring", _escape_docstring)
    app.connect("missing-reference", _canonical_reference)

# Optional dependencies the API pages document without needing them installed: the SB3 adapter
# (furutalab[rl], which pulls in torch) is documented from a mocked stable_baselines3.
autodoc_mock_imports = ["stable_baselines3"]
