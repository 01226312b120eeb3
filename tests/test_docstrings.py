"""Every public function and class of furutalab is documented in numpydoc (as python-control's docstring test).

For each public module (no underscore in its dotted name) and each public object defined there (the names in
``__all__``, or those without a leading underscore when there is no ``__all__``), numpydoc's validator must find:

* a docstring with a one-line summary, and no unknown section (a misspelt ``Return`` would hide the section);
* a Parameters section naming every parameter of the signature (a class: its constructor's; names with a
  leading underscore are private and exempt) and naming no parameter the signature does not have;
* a Returns section when the function returns a value, a Yields section when it is a generator.

The public methods a class defines are checked the same way; its properties need a docstring.

Compiled kernels are checked through their Python function (``py_func``).
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import importlib.util
import inspect
import pkgutil
import sys
import types
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

import furutalab

numpydoc_validate = pytest.importorskip("numpydoc.validate", reason="numpydoc is in the test extra")
from numpydoc.docscrape import get_doc_object  # noqa: E402

# Modules allowed to have undocumented public objects for a while (none now: every public module is checked). A
# module listed here must still have an undocumented object (test_pending_modules_still_have_gaps): once it
# passes, its entry must go.
PENDING: set[str] = set()

#: numpydoc's codes this test enforces (the parameter checks are done here, to exempt private fields)
CODES = {"GL08", "SS01", "GL06", "RT01", "YD01", "SS06"}

_HAS_GYM = importlib.util.find_spec("gymnasium") is not None
_HAS_SB3 = importlib.util.find_spec("stable_baselines3") is not None
_NEEDS_GYM = ("furutalab.envs", "furutalab.gym_env")


def _public_module_names() -> list[str]:
    names = ["furutalab"]
    for info in pkgutil.walk_packages(furutalab.__path__, "furutalab."):
        if any(part.startswith("_") for part in info.name.split(".")):
            continue
        if not _HAS_GYM and info.name.startswith(_NEEDS_GYM):
            continue
        if not _HAS_SB3 and info.name == "furutalab.envs.sb3":  # the [rl] extra (SB3 and torch)
            continue
        names.append(info.name)
    return sorted(names)


def public_objects(module: types.ModuleType) -> Iterator[tuple[str, Any]]:
    """The public functions and classes defined in ``module`` (compiled kernels as their Python function)."""
    names = getattr(module, "__all__", None)
    if names is None:
        names = [n for n in vars(module) if not n.startswith("_")]
    for name in names:
        obj = getattr(module, name)
        py = getattr(obj, "py_func", obj)  # a numba dispatcher
        if not (inspect.isfunction(py) or inspect.isclass(py)):
            continue
        if getattr(py, "__module__", None) != module.__name__:
            continue  # re-exported from where it is defined, and checked there
        yield name, py


def _names(params: Any) -> set[str]:
    return {p.replace("\\", "").lstrip("*") for p in params}


def object_problems(obj: Any) -> list[str]:
    """What the docstring of one function or class lacks (empty: fully documented)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        doc = get_doc_object(obj)
        result = numpydoc_validate.validate(doc)
        v = numpydoc_validate.Validator(doc)
        signature, documented = _names(v.signature_parameters), _names(v.doc_all_parameters)
    if dataclasses.is_dataclass(obj):  # a dataclass's fields are its constructor's parameters and its attributes
        documented |= _names(p.name for p in doc["Attributes"]) & signature
    out = [f"{code} {msg}" for code, msg in result["errors"] if code in CODES]
    out += [f"docstring: {w.message}" for w in caught if issubclass(w.category, UserWarning)]
    if not v.raw_doc:
        return out
    signature -= {"self", "cls"}
    missing = sorted(p for p in signature - documented if not p.startswith("_"))
    unknown = sorted(documented - signature)
    if missing:
        out.append(f"Parameters section does not name {missing}")
    if unknown:
        out.append(f"Parameters section names {unknown}, which the signature does not have")
    return out


def public_members(cls: type) -> Iterator[tuple[str, Any, bool]]:
    """The public methods and properties a class defines itself: ``(name, function, is_property)``."""
    for name, attr in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(attr, property):
            yield name, attr.fget, True
        elif isinstance(attr, functools.cached_property):
            yield name, attr.func, True
        elif isinstance(attr, (classmethod, staticmethod)):
            yield name, attr.__func__, False
        elif inspect.isfunction(attr):
            yield name, attr, False


def module_problems(module: types.ModuleType) -> list[str]:
    """One line per public object (or method, or property) of ``module`` whose docstring is incomplete.

    A property is documented like an attribute: it needs a docstring, no sections.
    """
    out = []
    for name, obj in public_objects(module):
        found = {name: object_problems(obj)}
        if inspect.isclass(obj):
            for m, func, is_property in public_members(obj):
                if is_property:
                    found[f"{name}.{m}"] = [] if inspect.getdoc(func) else ["GL08 The property has no docstring"]
                else:
                    found[f"{name}.{m}"] = object_problems(func)
        out += [f"{module.__name__}.{n}: {'; '.join(p)}" for n, p in found.items() if p]
    return out


MODULES = _public_module_names()


def test_modules_found_and_pending_names_are_modules() -> None:
    assert len(MODULES) > 40 and "furutalab.plant.model" in MODULES
    skipped = {n for n in PENDING if not _HAS_GYM and n.startswith(_NEEDS_GYM)}
    skipped |= set() if _HAS_SB3 else {"furutalab.envs.sb3"}
    stale = sorted(PENDING - set(MODULES) - skipped)
    assert not stale, f"PENDING names modules that do not exist: {stale}"


@pytest.mark.parametrize("name", [m for m in MODULES if m not in PENDING])
def test_public_objects_documented(name: str) -> None:
    problems = module_problems(importlib.import_module(name))
    assert not problems, "undocumented (numpydoc):\n" + "\n".join(problems)


def test_pending_modules_still_have_gaps() -> None:
    """A PENDING module that has become fully documented must leave PENDING (so that it stays documented)."""
    done = [m for m in sorted(PENDING & set(MODULES)) if not module_problems(importlib.import_module(m))]
    assert not done, f"fully documented now, remove from PENDING: {done}"


# ------------------------------------------------------------------------------------ the checker itself
SYNTHETIC = '''
"""A synthetic module."""
from furutalab.plant.model import linearize

__all__ = [
    "good", "no_doc", "no_param", "no_returns", "no_yields", "stale_param", "long_summary", "Good", "Bare", "Methods",
    "linearize",
]


def good(x, *args, _private=0, **options):
    """Double ``x``.

    Parameters
    ----------
    x : float
        A number.
    *args : float
        Ignored.
    **options : dict
        Ignored.

    Returns
    -------
    float
        ``2 x``.
    """
    def helper():
        return 1
    return 2 * x


def no_doc(x):
    return x


def no_param(x, y):
    """Add.

    Parameters
    ----------
    x : float
        A number.

    Returns
    -------
    float
        The sum.
    """
    return x + y


def no_returns(x):
    """Negate.

    Parameters
    ----------
    x : float
        A number.
    """
    return -x


def no_yields():
    """Count."""
    yield 1


def long_summary():
    """A summary that does not
    fit on one line."""


def stale_param():
    """Nothing.

    Parameters
    ----------
    gone : int
        Removed long ago.
    """


class Good:
    """A thing.

    Parameters
    ----------
    a : int
        Its size.
    """

    def __init__(self, a, _cache=None):
        self.a = a


class Bare:
    """A thing without its parameters."""

    def __init__(self, a):
        self.a = a


class Methods:
    """A thing with methods."""

    @property
    def size(self):
        """Its size."""
        return 1

    @property
    def bare(self):
        return 2

    def scaled(self, k):
        """Scale without saying by what, nor what comes back."""
        return k

    @classmethod
    def make(cls):
        return cls()

    def _hidden(self):
        return 3


def _private():
    pass
'''


@pytest.fixture
def synthetic(tmp_path: Path) -> types.ModuleType:
    path = tmp_path / "furutalab_synthetic_docs.py"
    path.write_text(SYNTHETIC)
    spec = importlib.util.spec_from_file_location("furutalab_synthetic_docs", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        del sys.modules[spec.name]


def test_checker_finds_each_kind_of_gap(synthetic: types.ModuleType) -> None:
    found = {line.split(":")[0].rsplit(".", 1)[1]: line for line in module_problems(synthetic)}
    expected = {"no_doc", "no_param", "no_returns", "no_yields", "stale_param", "long_summary", "Bare"}
    assert set(found) == expected | {"bare", "scaled", "make"}, found
    assert "GL08" in found["no_doc"]
    assert "['y']" in found["no_param"]
    assert "RT01" in found["no_returns"]
    assert "YD01" in found["no_yields"]
    assert "['gone']" in found["stale_param"]
    assert "SS06" in found["long_summary"]
    assert "['a']" in found["Bare"]
    assert "GL08" in found["bare"] and "GL08" in found["make"]
    assert "['k']" in found["scaled"] and "RT01" in found["scaled"]
    # good(): *args/**options by name, the private keyword exempt, a nested function's return ignored;
    # Good: the constructor's private parameter exempt; Methods.size: a property with a docstring;
    # linearize: re-exported, checked where it is defined


def test_new_undocumented_function_in_a_covered_module_fails(synthetic: types.ModuleType) -> None:
    """A covered module (not in PENDING) that gains an undocumented public function no longer passes."""
    from furutalab.sim import metrics

    assert "furutalab.sim.metrics" not in PENDING and not module_problems(metrics)
    grown = types.ModuleType(metrics.__name__)
    grown.__dict__.update(vars(metrics))
    added = synthetic.no_doc
    added_here = types.FunctionType(added.__code__, added.__globals__, "added")
    added_here.__module__ = metrics.__name__
    grown.__dict__["added"] = added_here
    grown.__all__ = [*metrics.__all__, "added"]
    problems = module_problems(grown)
    assert problems == [f"{metrics.__name__}.added: GL08 The object does not have a docstring"], problems
