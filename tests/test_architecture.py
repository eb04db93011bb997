"""The import graph of the package, read from the source with `ast` (issue 16, DESIGN.md).

- no import cycle among flapjax's modules (package `__init__` files included), so no module
  reaches up into a package face that imports it;
- at most 3 function-level imports of flapjax modules, each with a comment saying why;
- function-level imports of other packages only for optional dependencies.
"""

from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "flapjax"
#: optional dependencies that may be imported lazily (with a comment).
OPTIONAL = {"matplotlib", "distributed", "dask", "netCDF4", "blackjax"}


def _modules() -> dict[str, Path]:
    out = {}
    for p in PKG.rglob("*.py"):
        rel = p.relative_to(PKG.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _is_package(name: str, mods: dict[str, Path]) -> bool:
    return mods[name].name == "__init__.py"


def _imports(name: str, path: Path, mods: dict[str, Path]):
    """(target module, function-level?, lineno, third-party root or None) for every import."""
    tree = ast.parse(path.read_text())
    base = name.split(".") if _is_package(name, mods) else name.split(".")[:-1]
    nested = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            for sub in ast.walk(node):
                if isinstance(sub, (ast.Import, ast.ImportFrom)):
                    nested.add(id(sub))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                root = a.name.split(".")[0]
                tgt = a.name if a.name in mods else None
                yield tgt, id(node) in nested, node.lineno, None if root == "flapjax" else root
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                mod = node.module or ""
                if mod.split(".")[0] != "flapjax":
                    yield None, id(node) in nested, node.lineno, mod.split(".")[0]
                    continue
            else:
                parent = base[: len(base) - (node.level - 1)]
                mod = ".".join(parent + ([node.module] if node.module else []))
            for a in node.names:
                sub = f"{mod}.{a.name}"
                yield (sub if sub in mods else mod), id(node) in nested, node.lineno, None


def _graph():
    mods = _modules()
    edges, lazy = {m: set() for m in mods}, []
    for name, path in mods.items():
        for tgt, is_nested, line, third in _imports(name, path, mods):
            if third is not None:
                if is_nested:
                    lazy.append((name, line, third))
                continue
            assert tgt in mods, f"{name}:{line} imports unknown module {tgt}"
            if is_nested:
                lazy.append((name, line, tgt))
            elif tgt != name:
                edges[name].add(tgt)
    return mods, edges, lazy


def test_no_import_cycle():
    _, edges, _ = _graph()
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for n in sorted(edges[m]):
            if state.get(n) == 1:
                cycle = stack[stack.index(n):] + [n]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if n not in state:
                visit(n)
        stack.pop()
        state[m] = 2

    for m in sorted(edges):
        if m not in state:
            visit(m)


def test_no_module_imports_a_face_above_it():
    """A module never imports the `__init__` of a package that contains it (that face
    imports the module: importing it back is the upward edge the issue forbids)."""
    mods, edges, _ = _graph()
    for m, targets in edges.items():
        for t in targets:
            if _is_package(t, mods) and t != m:
                assert not m.startswith(t + "."), f"{m} imports its own package face {t}"


#: the layers of DESIGN.md's data flow, lowest first: a module imports only from its own layer
#: or below (within a layer the no-cycle test rules). A package's face sits with its modules.
LAYERS = [
    ("flapjax.errors", "flapjax._version"),
    ("flapjax._checks", "flapjax._io", "flapjax.limits", "flapjax._cache", "flapjax._compile"),
    ("flapjax.params", "flapjax.signal", "flapjax.data"),
    ("flapjax.wing",),
    ("flapjax.modes",),
    ("flapjax.kinematics",),
    ("flapjax.aero",),
    ("flapjax.model",),
    ("flapjax.solve",),
    ("flapjax.loads", "flapjax.ringdown"),
    ("flapjax.outputs",),
    ("flapjax.config",),
    ("flapjax.presets", "flapjax.sweeps", "flapjax.calibration", "flapjax.study"),
    ("flapjax.posterior", "flapjax.manifest"),
    ("flapjax.design",),
    ("flapjax.plot",),
    ("flapjax.cli", "flapjax.__main__"),
    ("flapjax",),
]


def _layer(module: str) -> int:
    best = None
    for i, group in enumerate(LAYERS):
        for g in group:
            if (module == g or module.startswith(g + ".")) and (best is None
                                                               or len(g) > len(best[1])):
                best = (i, g)
    assert best is not None, f"{module} is in no layer of LAYERS: add it"
    return best[0]


def test_imports_point_down_the_layers():
    mods, edges, _ = _graph()
    for m in mods:
        _layer(m)
    up = [(m, t) for m, ts in edges.items() for t in ts if _layer(t) > _layer(m)]
    assert not up, "imports from a lower layer to a higher one: " + ", ".join(
        f"{m} -> {t}" for m, t in sorted(up))


def test_lazy_imports_are_few_and_explained():
    mods, _, lazy = _graph()
    package_lazy = [(m, line, t) for m, line, t in lazy if t in mods]
    assert len(package_lazy) <= 3, package_lazy
    for m, line, t in lazy:
        if t not in mods:
            assert t in OPTIONAL, f"{m}:{line}: lazy import of {t}, not an optional dependency"
        lines = mods[m].read_text().splitlines()
        here = lines[line - 1] + (lines[line - 2] if line >= 2 else "")
        assert "#" in here, f"{m}:{line}: lazy import of {t} without a comment saying why"


def test_graph_reader_sees_imports():
    """The reader itself: the model module imports the aero and kinematics modules."""
    _, edges, _ = _graph()
    assert {"flapjax.aero", "flapjax.kinematics", "flapjax.modes"} <= edges["flapjax.model"]
    assert "flapjax.config" in edges["flapjax.presets"]
