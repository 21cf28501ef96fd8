"""The public API's docstrings: numpydoc sections, and their examples run as doctests.

The public API is read from the package, never from a list kept here: ``tripart.__all__``,
``tripart.io.__all__``, ``tripart.shapes.__all__``, ``tripart.geometry.__all__``,
``tripart.plot.__all__``, and the public names that ``tripart.quality`` and
``tripart.examples`` define themselves; of each class, the public methods and
properties it defines (and ``__call__``).

Every public function and method must have a docstring that numpydoc parses without a
warning, with a ``Parameters`` section naming every argument (but ``self``) when it has
any, and a ``Returns`` section when it returns something (a return annotation other than
``None``, or, unannotated, a ``return`` with a value in its body). A class documents its
constructor's arguments in its own ``Parameters`` section; a property needs a docstring.
"""

from __future__ import annotations

import ast
import doctest
import importlib
import inspect
import tempfile
import textwrap
import warnings
from functools import cached_property
from typing import Any

import pytest
from numpydoc import docscrape


def _own_names(module) -> list[str]:
    """Public names a module defines itself (for modules without ``__all__``)."""
    return [
        n for n, o in vars(module).items()
        if not n.startswith("_") and getattr(o, "__module__", None) == module.__name__
    ]  # fmt: skip


def _modules() -> list[tuple[str, Any, list[str]]]:
    """``(public name, module, names)`` of every public module of the API."""
    out: list[tuple[str, Any, list[str]]] = []
    for name in ("tripart", "tripart.io", "tripart.quality", "tripart.shapes",
                 "tripart.geometry", "tripart.examples", "tripart.plot"):  # fmt: skip
        module = importlib.import_module(name)
        names = getattr(module, "__all__", None)
        out.append((name, module, list(names) if names is not None else _own_names(module)))
    return out


def _resolve(module, name: str):
    """``module.name``, as the package resolves it (``tripart.io`` defers its names to
    the modules of :mod:`tripart.io` through its ``__getattr__``)."""
    lazy = vars(module).get("__getattr__")
    if lazy is not None and name in getattr(module, "PUBLIC", ()):
        return lazy(name)
    return getattr(module, name)


def _members(cls) -> list[tuple[str, object]]:
    """Public methods and properties a class defines itself, and ``__call__``."""
    out: list[tuple[str, object]] = []
    for name, attr in vars(cls).items():
        if name.startswith("_") and name != "__call__":
            continue
        if isinstance(attr, (property, cached_property)):
            out.append((name, attr))
        elif isinstance(attr, (staticmethod, classmethod)) or inspect.isfunction(attr):
            fn = attr.__func__ if isinstance(attr, (staticmethod, classmethod)) else attr
            if getattr(fn, "__module__", None) == cls.__module__:  # not dataclass-generated
                out.append((name, attr))
    return out


def _api() -> dict[str, object]:
    """Qualified name -> object, for every public function, class, method and property."""
    found: dict[str, object] = {}
    seen: set[int] = set()
    for mod_name, module, names in _modules():
        for name in names:
            obj = _resolve(module, name)
            if not (inspect.isclass(obj) or inspect.isroutine(obj)) or id(obj) in seen:
                continue  # constants, and callable instances (their class is checked)
            seen.add(id(obj))
            found[f"{mod_name}.{name}"] = obj
            if inspect.isclass(obj):
                for member, attr in _members(obj):
                    found[f"{mod_name}.{name}.{member}"] = attr
    return found


API = _api()
ROUTINES = {k: v for k, v in API.items() if not isinstance(v, (property, cached_property))}


def _function(obj):
    """The function behind a method object (static, class or plain)."""
    return obj.__func__ if isinstance(obj, (staticmethod, classmethod)) else obj


def _arguments(obj) -> list[str]:
    """Argument names a caller gives (a class: its constructor's), without ``self`` or
    ``cls``; ``*args`` and ``**kwargs`` by their bare names."""
    params = list(inspect.signature(obj if inspect.isclass(obj) else _function(obj)).parameters)
    if (
        not inspect.isclass(obj)
        and not isinstance(obj, staticmethod)
        and params[:1] in (["self"], ["cls"])
    ):
        params = params[1:]
    return params


def _returns_value(fn) -> bool:
    """Whether ``fn`` returns something: by its annotation, else by its body."""
    ann = inspect.signature(fn).return_annotation
    if ann is not inspect.Signature.empty:
        return ann not in (None, "None")
    tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
    body = tree.body[0]

    def walk(node):  # returns of nested functions do not count
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                continue
            if isinstance(child, ast.Return) and child.value is not None:
                return True
            if walk(child):
                return True
        return False

    return walk(body)


def _parsed(obj) -> docscrape.NumpyDocString:
    doc = inspect.getdoc(_function(obj))
    assert doc, "no docstring"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpydoc warns about unknown or malformed sections
        return docscrape.NumpyDocString(doc)


def _documented(section: list) -> set[str]:
    """Names in a ``Parameters`` section (``a, b : float`` names both; ``**kw`` as ``kw``)."""
    return {part.strip().lstrip("*") for p in section for part in p.name.split(",")}


def test_the_api_is_found():
    """The walk finds the package's main names and some members (not an empty list)."""
    for name in ("tripart.refine", "tripart.TriMesh", "tripart.TriMesh.refined",
                 "tripart.io.read", "tripart.io.read_pieces", "tripart.quality.summary",
                 "tripart.shapes.chain", "tripart.examples.example", "tripart.plot.draw_mesh",
                 "tripart.AdaptiveMesh.refine", "tripart.TriMesh.edges"):  # fmt: skip
        assert name in API, name
    assert inspect.isfunction(API["tripart.io.formats"])


@pytest.mark.parametrize("name", sorted(API))
def test_public_docstring(name):
    obj = API[name]
    if isinstance(obj, (property, cached_property)):
        doc = inspect.getdoc(obj.fget if isinstance(obj, property) else obj.func)
        assert doc and doc.strip(), f"{name}: a property without a docstring"
        return
    parsed = _parsed(obj)
    assert parsed["Summary"], f"{name}: no one-line summary"
    args = _arguments(obj)
    if args:
        assert parsed["Parameters"], f"{name}: no Parameters section for {args}"
        missing = set(args) - _documented(parsed["Parameters"])
        assert not missing, f"{name}: Parameters does not name {sorted(missing)}"
    if not inspect.isclass(obj) and _returns_value(_function(obj)):
        assert parsed["Returns"] or parsed["Yields"], f"{name}: no Returns section"


def _doctest_modules() -> list[str]:
    """The public modules and the modules that define the public API (where its examples
    are)."""
    defining = {_function(o).__module__ for o in ROUTINES.values()}
    return sorted(defining | {module.__name__ for _, module, _ in _modules()})


@pytest.mark.parametrize("module", _doctest_modules())
def test_doctests(module, tmp_path, monkeypatch):
    """Every example in the docstrings of the API's modules runs and gives what it shows
    (files they write go to a temporary folder)."""
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    mod = importlib.import_module(module)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    for test in finder.find(mod, module):
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed"
