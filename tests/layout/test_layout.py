"""The package layout: no private name imported across modules, no import cycle, data flowing
one way (nothing imports the command line), every package exporting its names with __all__."""

import ast
import importlib
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src"


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(SRC.rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _module_level_imports(tree: ast.Module):
    """Import statements executed when the module is imported (not those inside functions)."""
    stack = list(tree.body)
    while stack:
        node = stack.pop()
        if isinstance(node, ast.Import | ast.ImportFrom):
            yield node
        elif isinstance(node, ast.If | ast.Try | ast.With):
            stack.extend(ast.iter_child_nodes(node))
        elif isinstance(node, ast.ExceptHandler):
            stack.extend(node.body)


def _edges(name: str, path: Path) -> set[str]:
    """The slewopt modules ``name`` imports at module level (a package's submodule when the
    name imported is one)."""
    out = set()
    for node in _module_level_imports(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name in MODULES}
        elif node.module and node.module.startswith("slewopt") and node.level == 0:
            for a in node.names:
                sub = f"{node.module}.{a.name}"
                out.add(sub if sub in MODULES else node.module)
    out.discard(name)
    return out


def _private_imports(path: Path) -> list[str]:
    bad = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and (
                node.module.startswith("slewopt") or node.level > 0):
            bad += [f"{node.module}.{a.name}" for a in node.names
                    if a.name.startswith("_") and not a.name.startswith("__")
                    and node.module != "slewopt._io"]
    return bad


def test_no_private_name_is_imported_across_modules():
    found = {name: _private_imports(p) for name, p in MODULES.items()}
    assert {k: v for k, v in found.items() if v} == {}


def test_the_private_import_scan_finds_one(tmp_path):
    """The scan itself: a module taking ``_helper`` from another is caught."""
    bad = tmp_path / "m.py"
    bad.write_text("from slewopt.loop.simulate import _hidden, visible\n"
                   "def f():\n    from slewopt.ocp.mesh import _lazy\n")
    assert _private_imports(bad) == ["slewopt.loop.simulate._hidden", "slewopt.ocp.mesh._lazy"]


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected component with more than one module (Tarjan)."""
    index, low, on, stack, out = {}, {}, set(), [], []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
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

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle():
    graph = {name: _edges(name, p) for name, p in MODULES.items()}
    assert _cycles(graph) == []
    # and the cycle finder finds one
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


LAYERS = ["problem", "model", "references", "ocp", "loop", "attitude", "design", "jobs",
          "cli"]


def test_data_flows_one_way():
    """Nothing below the command line imports it; the front door is imported only by it and
    by the sweeps (an interface above the jobs)."""
    for name, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                target = node.module
                if target.startswith("slewopt.cli"):
                    assert name.startswith("slewopt.cli"), f"{name} imports {target}"
                if target.startswith("slewopt.jobs"):
                    # the sweep runs the front door's jobs, as the command line does
                    assert name.startswith(("slewopt.cli", "slewopt.jobs", "slewopt.sweep")), (
                        f"{name} imports {target}")


PACKAGES = sorted(n for n, p in MODULES.items() if p.name == "__init__.py")


@pytest.mark.parametrize("package", PACKAGES)
def test_every_package_exports_its_names(package):
    mod = importlib.import_module(package)
    assert isinstance(getattr(mod, "__all__", None), list | tuple), f"{package}: no __all__"
    assert len(set(mod.__all__)) == len(mod.__all__)
    for name in mod.__all__:
        assert getattr(mod, name) is not None
