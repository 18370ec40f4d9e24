"""The layout's rules, checked on the source: no import cycle among the project's modules
(function-level imports included), imports go one way between the top-level packages, and
the math is free of sockets, clocks and pymavlink.

An edge A -> B is an ``import B`` / ``from B import x`` anywhere in A; ``from pkg import sub``
is an edge to the submodule ``pkg.sub`` when that is a module, else to ``pkg``. Importing
a package's parent implicitly (Python runs ``pkg/__init__`` first) is not counted, as in
import-linter and pydeps.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("autopilot", "sim", "gcs_tools", "experiments")

ALLOWED = {
    "autopilot": {"autopilot"},
    "sim": {"sim", "autopilot"},
    "experiments": {"experiments", "sim", "autopilot"},
    "gcs_tools": {"gcs_tools", "experiments", "sim", "autopilot"},
}
"""Top-level package -> the project packages it may import (README, "What is here")."""

PURE = ("autopilot.model", "autopilot.control", "autopilot.guidance", "autopilot.navigation",
        "sim.truth")
"""Math packages: no sockets, clocks, threads or pymavlink."""
IMPURE = ("pymavlink", "socket", "time", "select", "threading", "asyncio", "selectors")


def _modules() -> dict[str, Path]:
    mods = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts.pop()
            mods[".".join(parts)] = path
    return mods


MODULES = _modules()


def _resolve(current: str, is_pkg: bool, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = current.split(".")
    base = base if is_pkg else base[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(name: str, path: Path) -> set[str]:
    """Every module ``name`` imports (all of them, project or not)."""
    is_pkg = path.name == "__init__.py"
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            mod = _resolve(name, is_pkg, node)
            subs = [f"{mod}.{a.name}" for a in node.names if f"{mod}.{a.name}" in MODULES]
            out.update(subs)
            if len(subs) < len(node.names):
                out.add(mod)
    return out


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _project_edges(name: str) -> set[str]:
    return {m for m in GRAPH[name] if m in MODULES and m != name}


def _cycles() -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(_project_edges(v)):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(MODULES):
        if v not in index:
            visit(v)
    return out


def test_the_scan_sees_the_project():
    # guards against a test that passes because it looked at nothing
    assert len(MODULES) > 60
    assert "autopilot.control.laws" in _project_edges("autopilot.control.controller")


def test_no_import_cycle():
    assert _cycles() == []


def test_the_cycle_finder_finds_a_cycle():
    # a two-module cycle added for a moment (restored below) must be reported
    GRAPH["autopilot.geo"].add("autopilot.model.vehicle")
    GRAPH["autopilot.model.vehicle"].add("autopilot.geo")
    try:
        assert any({"autopilot.geo", "autopilot.model.vehicle"} <= set(c) for c in _cycles())
    finally:
        GRAPH["autopilot.geo"].discard("autopilot.model.vehicle")
        GRAPH["autopilot.model.vehicle"].discard("autopilot.geo")


@pytest.mark.parametrize("name", sorted(MODULES))
def test_imports_go_one_way(name):
    top = name.split(".")[0]
    bad = {m for m in _project_edges(name) if m.split(".")[0] not in ALLOWED[top]}
    assert not bad, f"{name} may import only {sorted(ALLOWED[top])}, imports {sorted(bad)}"


def test_control_does_not_import_guidance():
    for name in MODULES:
        if name.startswith("autopilot.control"):
            assert not {m for m in _project_edges(name) if m.startswith("autopilot.guidance")}


@pytest.mark.parametrize("name", sorted(n for n in MODULES if n.startswith(PURE)))
def test_math_is_free_of_io(name):
    bad = {m for m in GRAPH[name] if m.split(".")[0] in IMPURE}
    assert not bad, f"{name} imports {sorted(bad)}"


PLANNER_MODULES = ("autopilot.guidance.planner", "autopilot.guidance.planner_geometry",
                   "autopilot.guidance.retiming", "autopilot.guidance.mission_reference")
"""The mission planner's modules, held to the size and signature rules of the guide."""


def _arguments(node: ast.FunctionDef | ast.AsyncFunctionDef) -> list[str]:
    """The parameter names of a function, without a method's self / cls."""
    a = node.args
    names = [x.arg for x in (*a.posonlyargs, *a.args, *a.kwonlyargs)]
    names += [x.arg for x in (a.vararg, a.kwarg) if x is not None]
    return names[1:] if names[:1] in (["self"], ["cls"]) else names


def test_the_signature_count_sees_arguments():
    tree = ast.parse("def f(a, b, /, c, *d, e, **f): pass\nclass K:\n    def m(self, x): pass")
    f, k = tree.body
    assert sorted(_arguments(f)) == ["a", "b", "c", "d", "e", "f"]
    assert _arguments(k.body[0]) == ["x"]


@pytest.mark.parametrize("name", PLANNER_MODULES)
def test_planner_modules_are_small_and_take_few_arguments(name):
    path = MODULES[name]
    text = path.read_text()
    assert len(text.splitlines()) <= 600, f"{path.name}: {len(text.splitlines())} lines"
    wide = [f"{node.name} ({len(_arguments(node))})" for node in ast.walk(ast.parse(text))
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
            and len(_arguments(node)) > 6]
    assert not wide, f"{path.name}: functions of more than 6 arguments: {wide}"
