"""``brhl_baselines`` has no import cycle: its modules' import graph, read from their source, is acyclic.

The graph counts every import statement, at module level or inside a function, so that an import
deferred into a function cannot hide a cycle.
"""

from __future__ import annotations

import ast
from pathlib import Path

import brhl_baselines

PACKAGE = brhl_baselines.__name__


def _modules() -> dict[str, Path]:
    """Module name -> source file of every module of the package (sub-packages included)."""
    root = Path(brhl_baselines.__file__).parent
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = path.relative_to(root).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join((PACKAGE, *parts))] = path
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The package's modules that ``name`` imports (a ``from a import b`` names ``a.b`` if it is a module)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{anchor}.{base}" if base else anchor
            found.add(base)
            found |= {f"{base}.{alias.name}" for alias in node.names}
    return {m for m in found if m in modules and m != name}


def import_graph() -> dict[str, set[str]]:
    """Module -> the package's modules it imports."""
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as a path that returns to its start, or None (depth-first search)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (cycle := visit(nxt)) is not None:
                return cycle
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)) is not None:
            return cycle
    return None


def test_find_cycle_finds_a_cycle_and_accepts_a_dag() -> None:
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_the_graph_reads_imports_inside_functions(tmp_path) -> None:
    source = tmp_path / "m.py"
    source.write_text("def f():\n    from brhl_baselines.lifted import identify\n")
    assert _imports("brhl_baselines.m", source, _modules()) == {"brhl_baselines.lifted"}


def test_brhl_baselines_has_no_import_cycle() -> None:
    graph = import_graph()
    print("\nimport graph of brhl_baselines:")
    for name in sorted(graph):
        print(f"  {name} -> {', '.join(sorted(graph[name])) or '(none)'}")
    assert f"{PACKAGE}.lifted" in graph and f"{PACKAGE}.ilc_config" in graph
    cycle = find_cycle(graph)
    assert cycle is None, f"import cycle: {' -> '.join(cycle)}"


def test_ilc_config_imports_no_environment() -> None:
    """The configuration of the law imports neither the simulator nor PyBullet, directly or transitively."""
    graph = import_graph()
    reached, todo = set(), [f"{PACKAGE}.ilc_config"]
    while todo:
        name = todo.pop()
        if name not in reached:
            reached.add(name)
            todo += graph[name]
    third_party = set()
    for name in reached:
        tree = ast.parse(_modules()[name].read_text())
        third_party |= {alias.name for n in ast.walk(tree) if isinstance(n, ast.Import) for alias in n.names}
        third_party |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    assert not {m for m in third_party if m.partition(".")[0] == "pybullet" or m.startswith("brhl_gym.envs")
                or m == "brhl_gym.sim" or m == "gymnasium"}, third_party
