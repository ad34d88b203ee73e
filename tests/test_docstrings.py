"""The docstrings: their examples run, and the public API documents what it promises.

The examples of the pure-Python modules run through ``pytest --doctest-modules
python/slidercrank`` (``make test``); those of the extension module (Rust doc comments turned
into docstrings) are not collected by pytest, so they run here.
"""

from __future__ import annotations

import doctest
import inspect

import pytest

import slidercrank as sc
from slidercrank import _native, cli, mechanism, network


def test_the_extension_modules_examples_run() -> None:
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    tests = [t for t in finder.find(_native, "slidercrank._native") if t.examples]
    assert len(tests) >= 5, [t.name for t in tests]
    for t in tests:
        runner.run(t)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, result


def _public_callables() -> list[tuple[str, object]]:
    out: list[tuple[str, object]] = []
    for mod in (mechanism, network, cli):
        for name in mod.__all__:
            obj = getattr(mod, name)
            if inspect.isclass(obj) or inspect.isfunction(obj):
                out.append((f"{mod.__name__}.{name}", obj))
    out.append(("slidercrank.SliderCrank", sc.SliderCrank))
    return out


@pytest.mark.parametrize(("name", "obj"), _public_callables(), ids=lambda v: str(v))
def test_public_items_have_numpy_sections(name: str, obj: object) -> None:
    doc = inspect.getdoc(obj) or ""
    assert "Examples\n--------" in doc, f"{name}: no Examples section"
    if inspect.isfunction(obj) and inspect.signature(obj).parameters:
        assert "Parameters\n----------" in doc, f"{name}: no Parameters section"
    if inspect.isfunction(obj):
        assert "Returns\n-------" in doc, f"{name}: no Returns section"


def _public_methods() -> list[tuple[str, object]]:
    out: list[tuple[str, object]] = []
    for cls in (sc.SliderCrank, sc.SRWNN, sc.OpenLoopResult):
        for name in sorted(vars(cls)):
            static = inspect.getattr_static(cls, name)
            if name.startswith("_") or inspect.isdatadescriptor(static):
                continue  # private, or a property / getter (a one-line docstring suffices)
            member = getattr(cls, name)
            if callable(member):
                out.append((f"{cls.__name__}.{name}", member))
    return out


@pytest.mark.parametrize(("name", "obj"), _public_methods(), ids=lambda v: str(v))
def test_public_methods_have_examples(name: str, obj: object) -> None:
    doc = inspect.getdoc(obj) or ""
    assert "Examples\n--------" in doc, f"{name}: no Examples section"
