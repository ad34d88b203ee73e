"""A setting is named once: on the closed-loop path a setting travels (the simulator's runner
and schema, the bindings that read a scenario, the Python front), its name is spelled as a
string only in its schema table entry (beside its field, which is code, not a string), and on
the Python side only as a keyword (for a run setting, a parameter of ``simulate``).

This is the check behind issue 16's "``git grep`` finds each setting's name in at most two Rust
places (field, table entry) and its Python keyword", for every setting of the Rust schema (each
controller's, the observer's and the run's). The record a run returns has columns of the same
names (``dt``, ``load_torque``); they are the record's, and left out. The places where a name is
still spelled for a reason are listed in ``KNOWN``.
"""

from __future__ import annotations

import ast
import inspect
import re
from collections import Counter
from pathlib import Path

import slidercrank as sc
from slidercrank import _native

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = _native.closed_loop_schema()


def _tables() -> Counter[str]:
    """How many schema tables declare each setting name."""
    n: Counter[str] = Counter()
    for table in SCHEMA["controllers"].values():
        n.update({s["name"] for s in table})
    n.update(s["name"] for s in SCHEMA["observer"])
    n.update(s["name"] for s in SCHEMA["run"])
    return n


#: The closed-loop path a setting travels: the simulator's runner and schema, the bindings
#: that read a scenario, the Python front.
RUST_PATH = [
    "crates/slidercrank-sim/src/closed_loop.rs",
    *sorted(
        str(p.relative_to(ROOT))
        for p in (ROOT / "crates/slidercrank-sim/src/closed_loop").glob("*.rs")
        if p.name != "tests.rs"
    ),
    "crates/slidercrank-py/src/closed_loop.rs",
    "crates/slidercrank-py/src/scenario.rs",
    "crates/slidercrank-py/src/batch.rs",
    "crates/slidercrank-py/src/memory.rs",
]
PYTHON_PATH = ["simulate.py", "batch.py", "_checks.py", "__init__.py"]

#: Where a setting's name is still spelled outside its table on that path, each for a reason
#: (file: {name: count}). A new spelling fails the test; one fixed must leave this list.
KNOWN: dict[str, dict[str, int]] = {
    # ClosedLoopConfig::validate names the setting a cross-setting check refuses (the
    # number of samples t_final / dt, the tables' length, the delay's bound) and maps the
    # too-many-samples error to it.
    "crates/slidercrank-sim/src/closed_loop.rs": {
        "t_final": 2,
        "load_torque": 1,
        "disturbance_force": 1,
        "delay": 1,
    },
    # A preset's force limit replaced by the run's: a Rust caller that builds a Scenario
    # without the table gets the range error there.
    "crates/slidercrank-sim/src/closed_loop/presets.rs": {"force_limit": 1},
    # The cross-setting check dt <= t_final of a scenario.
    "crates/slidercrank-py/src/closed_loop.rs": {"dt": 1},
}


def _without(text: str, start: str) -> str:
    """``text`` without the item that starts at the line ``start`` (up to the next line
    ``}``), and without a ``#[cfg(test)] mod tests`` block at the end."""
    i = text.find(start)
    if i >= 0:
        j = text.index("\n}\n", i)
        text = text[:i] + text[j + 3 :]
    cut = re.search(r"^#\[cfg\(test\)\]\s*\nmod tests \{", text, re.M)
    return text[: cut.start()] if cut else text


def _rust_literals(path: str) -> Counter[str]:
    """The string literals of a Rust source of the path. The record a run returns is left out
    (``run_to_dict``: its columns are the record's names, not settings)."""
    text = _without((ROOT / path).read_text(), "pub(crate) fn run_to_dict")
    return Counter(re.findall(r'"([a-z_0-9.]+)"', text))


def _python_literals(name: str) -> Counter[str]:
    """The plain string constants (not docstrings) of a module of the package. The record of
    a run is left out (``_COLUMNS`` and ``_result``: its columns are the record's names)."""
    tree = ast.parse((ROOT / "python" / "slidercrank" / name).read_text())
    skip: set[int] = set()
    for node in ast.walk(tree):
        record = (isinstance(node, ast.FunctionDef) and node.name == "_result") or (
            isinstance(node, (ast.Assign, ast.AnnAssign))
            and "_COLUMNS" in ast.unparse(node).split("=")[0]
        )
        if record:
            skip |= {id(n) for n in ast.walk(node)}
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                skip.add(id(first.value))  # a docstring
    n: Counter[str] = Counter()
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Constant)
            and isinstance(node.value, str)
            and id(node) not in skip
            and re.fullmatch(r"[a-z_0-9.]+", node.value)
        ):
            n[node.value] += 1
    return n


def test_the_schema_has_settings() -> None:
    # The test below checks something: dozens of names, the run's among them.
    names = _tables()
    assert len(names) > 40 and {"t_final", "quant_rad", "kb", "wn"} <= set(names)


def test_each_setting_is_spelled_once_in_rust() -> None:
    tables = _tables()
    schema = "crates/slidercrank-sim/src/closed_loop/schema.rs"
    extra = {}
    for path in RUST_PATH:
        found = _rust_literals(path)
        allowed = KNOWN.get(path, {})
        for name, n_tables in tables.items():
            limit = (n_tables if path == schema else 0) + allowed.get(name, 0)
            if found[name] > limit:
                extra[f"{path}: {name}"] = (found[name], limit)
    assert not extra, f"setting names spelled outside their table entry (found, allowed): {extra}"


def test_the_known_spellings_are_still_there() -> None:
    # An entry of KNOWN that no longer occurs must go (the list only shrinks).
    stale = {
        f"{path}: {name}": (n, _rust_literals(path)[name])
        for path, names in KNOWN.items()
        for name, n in names.items()
        if _rust_literals(path)[name] < n
    }
    assert not stale, stale


def test_each_setting_is_spelled_nowhere_in_python() -> None:
    tables = _tables()
    spelled = {
        f"{module}: {name}": n
        for module in PYTHON_PATH
        for name, n in _python_literals(module).items()
        if name in tables
    }
    assert not spelled, f"setting names spelled as strings in python/slidercrank: {spelled}"


def test_each_run_setting_is_a_keyword_of_simulate() -> None:
    keywords = set(inspect.signature(sc.simulate).parameters)
    missing = [s["name"] for s in SCHEMA["run"] if s["name"] not in keywords]
    assert not missing, missing
