"""The signatures that ``docs/python.md`` shows are the code's.

A code block of ``docs/python.md`` whose first line is ``# signatures`` holds only signatures,
one statement each (``[result =] receiver.name(parameters)``, a trailing comment allowed). The
first line may bind receivers for the block (``# signatures: mech = sc.SliderCrank``); ``sc``
is the package and ``training`` its module of that name. Each documented signature must have the
parameters of the callable in the same order, of the same kind (positional or keyword-only) and
with the same defaults. The defaults of the extension's callables are read from ``_native.pyi``
(which ``mypy.stubtest`` checks against the built module in ``make test``).
"""

from __future__ import annotations

import ast
import functools
import importlib
import inspect
import re
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

import slidercrank as sc

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "python.md"
STUB = ROOT / "python" / "slidercrank" / "_native.pyi"
MARK = "# signatures"


def _blocks(text: str) -> Iterator[tuple[int, list[str]]]:
    """(first line number, lines) of every ```python block that starts with the mark."""
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        if lines[i].strip() == "```python" and lines[i + 1].startswith(MARK):
            j = i + 1
            while lines[j].strip() != "```":
                j += 1
            yield i + 2, lines[i + 1 : j]
            i = j
        i += 1


def _strip_comment(line: str) -> str:
    """The line without a trailing ``# ...`` comment outside string literals."""
    quote = ""
    for k, ch in enumerate(line):
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch == "#":
            return line[:k]
    return line


def _statements(lines: list[str]) -> Iterator[str]:
    """The block's statements, continuation lines joined (by open parentheses)."""
    buf, depth = "", 0
    for raw in lines:
        line = _strip_comment(raw).rstrip()
        if not line.strip() and depth == 0:
            continue
        buf += " " + line.strip()
        depth += line.count("(") + line.count("[") - line.count(")") - line.count("]")
        if depth == 0:
            yield buf.strip()
            buf = ""
    assert depth == 0, f"unbalanced parentheses in {buf!r}"


_CALL = re.compile(r"^(?:[\w., ]+=\s*)?(?P<name>[A-Za-z_][\w.]*)\((?P<params>.*)\)$", re.DOTALL)


def _documented(lineno: int, lines: list[str]) -> list[tuple[str, str, str]]:
    """(where, dotted name, parameter list) of each signature of a block."""
    out = []
    for stmt in _statements(lines[1:]):
        m = _CALL.match(stmt)
        assert m, f"docs/python.md:{lineno}: not a signature: {stmt!r}"
        out.append((f"docs/python.md:{lineno}", m["name"], m["params"]))
    return out


def _bindings(first: str) -> dict[str, str]:
    """``mech = sc.SliderCrank, res = sc.SimulationResult`` after the mark."""
    rest = first[len(MARK) :].lstrip(":").strip()
    if not rest:
        return {}
    pairs = (p.split("=") for p in rest.split(","))
    return {k.strip(): v.strip() for k, v in pairs}


def _resolve(dotted: str, bindings: dict[str, str]) -> tuple[Any, bool]:
    """The object a dotted name means, and whether it is reached through an instance (its
    ``self`` is then not among the documented parameters)."""
    head, *rest = dotted.split(".")
    through_instance = head in bindings
    if through_instance:
        head, *pre = bindings[head].split(".")
        rest = pre + rest
    roots: dict[str, Any] = {"sc": sc, "training": importlib.import_module("slidercrank.training")}
    obj = roots[head]
    for part in rest:
        obj = getattr(obj, part)
    return obj, through_instance


@functools.cache
def _stub_defaults() -> dict[str, dict[str, str]]:
    """``{qualified name: {parameter: default source}}`` of every function in the stub."""
    tree = ast.parse(STUB.read_text())
    out: dict[str, dict[str, str]] = {}

    def visit(body: list[ast.stmt], prefix: str) -> None:
        for node in body:
            if isinstance(node, ast.ClassDef):
                visit(node.body, prefix + node.name + ".")
            elif isinstance(node, ast.FunctionDef):
                a = node.args
                pos = a.posonlyargs + a.args
                d: dict[str, str] = {}
                for arg, default in zip(pos[len(pos) - len(a.defaults) :], a.defaults, strict=True):
                    d[arg.arg] = ast.unparse(default)
                for arg, kd in zip(a.kwonlyargs, a.kw_defaults, strict=True):
                    if kd is not None:
                        d[arg.arg] = ast.unparse(kd)
                out[prefix + node.name] = d

    visit(tree.body, "")
    return out


def _native_name(obj: Any) -> str | None:
    """The stub's name of an extension callable (``SliderCrank.kinematics``), or None."""
    if getattr(obj, "__module__", None) == "slidercrank._native" and isinstance(obj, type):
        return f"{obj.__name__}.__new__"
    owner = getattr(obj, "__objclass__", None) or getattr(obj, "__self__", None)
    if isinstance(owner, type) and owner.__module__ == "slidercrank._native":
        return f"{owner.__name__}.{obj.__name__}"
    if getattr(obj, "__module__", None) == "slidercrank._native":
        return str(obj.__name__)
    return None


def _evaluate(src: str) -> Any:
    """A default as written (a literal, ``None``, ``math.inf``...)."""
    env = {"math": importlib.import_module("math"), "inf": float("inf")}
    return eval(src, env)  # the doc's and the stub's own defaults, not user input


Param = tuple[str, str, str | None]


def _doc_params(params: str) -> list[Param]:
    """(name, kind, default source) of a documented parameter list."""
    fn = ast.parse(f"def f({params}): pass").body[0]
    assert isinstance(fn, ast.FunctionDef)
    a = fn.args
    out: list[Param] = []
    pos = a.posonlyargs + a.args
    first_default = len(pos) - len(a.defaults)
    for k, arg in enumerate(pos):
        src = ast.unparse(a.defaults[k - first_default]) if k >= first_default else None
        out.append((arg.arg, "positional", src))
    if a.vararg is not None:
        out.append((a.vararg.arg, "var_positional", None))
    for arg, kd in zip(a.kwonlyargs, a.kw_defaults, strict=True):
        out.append((arg.arg, "keyword", None if kd is None else ast.unparse(kd)))
    if a.kwarg is not None:
        out.append((a.kwarg.arg, "var_keyword", None))
    return out


_KIND = {
    inspect.Parameter.POSITIONAL_ONLY: "positional",
    inspect.Parameter.POSITIONAL_OR_KEYWORD: "positional",
    inspect.Parameter.VAR_POSITIONAL: "var_positional",
    inspect.Parameter.KEYWORD_ONLY: "keyword",
    inspect.Parameter.VAR_KEYWORD: "var_keyword",
}


def _code_params(obj: Callable[..., Any], drop_self: bool) -> list[tuple[str, str, Any]]:
    """(name, kind, default or inspect.Parameter.empty) of the callable; the extension's
    defaults are read from the stub."""
    sig = inspect.signature(obj)
    params = list(sig.parameters.values())
    if drop_self and params and params[0].name in ("self", "$self"):
        params = params[1:]
    stub = _stub_defaults().get(_native_name(obj) or "", {})
    out = []
    for p in params:
        default: Any = p.default
        if p.name in stub:
            default = _evaluate(stub[p.name])
        out.append((p.name, _KIND[p.kind], default))
    return out


def _signatures() -> list[tuple[str, str, str, dict[str, str]]]:
    found = []
    for lineno, lines in _blocks(DOC.read_text()):
        binds = _bindings(lines[0])
        for where, name, params in _documented(lineno, lines):
            found.append((where, name, params, binds))
    return found


SIGNATURES = _signatures()


def test_the_doc_has_signature_blocks() -> None:
    names = {name for _, name, _, _ in SIGNATURES}
    for must in ("sc.simulate", "sc.simulate_many", "sc.sweep", "sc.reproduce", "sc.open_loop"):
        assert must in names


@pytest.mark.parametrize(
    ("where", "name", "params", "binds"), SIGNATURES, ids=[s[1] for s in SIGNATURES]
)
def test_documented_signature_is_the_code_s(
    where: str, name: str, params: str, binds: dict[str, str]
) -> None:
    obj, through_instance = _resolve(name, binds)
    code = _code_params(obj, drop_self=through_instance or inspect.isclass(obj))
    doc = _doc_params(params)
    assert [(n, k) for n, k, _ in doc] == [(n, k) for n, k, _ in code], (
        f"{where}: {name}: parameters (name, kind) differ from the code's"
    )
    for (pname, _, dsrc), (_, _, cdef) in zip(doc, code, strict=True):
        if dsrc is None:
            assert cdef is inspect.Parameter.empty, f"{where}: {name}: {pname} has a default"
        else:
            assert cdef is not inspect.Parameter.empty, f"{where}: {name}: {pname} has none"
            assert _evaluate(dsrc) == cdef, f"{where}: {name}: {pname}={dsrc}, code {cdef!r}"


def test_a_wrong_default_is_caught() -> None:
    # The check itself can fail: a documented default that differs from the code's.
    obj, _ = _resolve("sc.simulate", {})
    code = dict((n, d) for n, _, d in _code_params(obj, drop_self=False))
    doc = dict((n, s) for n, _, s in _doc_params("controller='hybrid', t_final=5.0"))
    assert doc["t_final"] is not None and _evaluate(doc["t_final"]) != code["t_final"]
