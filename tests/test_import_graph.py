"""The import graph of brhl_gym, brhl_baselines, brhl_benchmarks and the studies: no cycle, arrows one way.

Read from the source with ``ast``, every import statement counted, at module level or inside a
function, so that an import deferred into a function cannot hide a cycle. The layers are
studies -> brhl_benchmarks -> brhl_baselines -> brhl_gym: a module imports only its own layer and those
below it, and nothing imports the command line (``brhl_benchmarks.cli``) or a study.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import brhl_baselines
import brhl_benchmarks
import brhl_gym

pytestmark = pytest.mark.unit

REPO = Path(__file__).resolve().parents[1]
LAYERS = ("brhl_gym", "brhl_baselines", "brhl_benchmarks", "studies")
"""Bottom to top: a module may import its own layer and those below it."""


def _package_modules(package) -> dict[str, Path]:
    root = Path(package.__file__).parent
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = path.relative_to(root).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join((package.__name__, *parts))] = path
    return out


def modules() -> dict[str, Path]:
    """Module name -> source of every module of the three packages, and of the studies (``studies.<group>.<name>``;
    their shared helpers are ``common``, what the scripts import by that name)."""
    out = {}
    for package in (brhl_gym, brhl_baselines, brhl_benchmarks):
        out |= _package_modules(package)
    studies = REPO / "benchmarks" / "studies"
    for path in sorted(studies.rglob("*.py")):
        rel = path.relative_to(studies).with_suffix("").parts
        out["common" if rel == ("common",) else ".".join(("studies", *rel))] = path
    return out


def layer(name: str) -> int:
    """The layer of module ``name`` (:data:`LAYERS`; the studies' ``common`` is a study)."""
    top = "studies" if name == "common" else name.partition(".")[0]
    return LAYERS.index(top)


def imports_of(name: str, path: Path, known: dict[str, Path]) -> set[str]:
    """The known modules that ``name`` imports (``from a import b`` names ``a.b`` where that is a module)."""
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
    return {m for m in found if m in known and m != name}


def import_graph() -> dict[str, set[str]]:
    """Module -> the known modules it imports."""
    known = modules()
    return {name: imports_of(name, path, known) for name, path in known.items()}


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
    assert imports_of("brhl_baselines.m", source, modules()) == {"brhl_baselines.lifted"}


def test_the_three_packages_and_the_studies_have_no_import_cycle() -> None:
    graph = import_graph()
    print("\nimport graph (module -> what it imports):")
    for name in sorted(graph):
        print(f"  {name} -> {', '.join(sorted(graph[name])) or '-'}")
    assert {"brhl_gym.sim", "brhl_baselines.lifted", "brhl_benchmarks.cli", "studies.perf.step_cost"} <= set(graph)
    cycle = find_cycle(graph)
    assert cycle is None, f"import cycle: {' -> '.join(cycle)}"


def test_imports_point_down_the_layers_and_nothing_imports_the_cli_or_a_study() -> None:
    graph = import_graph()
    upward = [(a, b) for a, targets in graph.items() for b in targets if layer(b) > layer(a)]
    assert not upward, f"imports against the layers {LAYERS}: {upward}"
    cli = [a for a, targets in graph.items() if "brhl_benchmarks.cli" in targets]
    assert cli == ["brhl_benchmarks.__main__"], cli
    assert not [(a, b) for a, targets in graph.items() for b in targets if b.startswith("studies.")]


def test_ilc_config_imports_no_environment() -> None:
    """The configuration of the law imports neither the simulator nor PyBullet, directly or transitively."""
    graph, known = import_graph(), modules()
    reached, todo = set(), ["brhl_baselines.ilc_config"]
    while todo:
        name = todo.pop()
        if name not in reached:
            reached.add(name)
            todo += graph[name]
    third_party = set()
    for name in reached:
        tree = ast.parse(known[name].read_text())
        third_party |= {alias.name for n in ast.walk(tree) if isinstance(n, ast.Import) for alias in n.names}
        third_party |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    assert not {m for m in third_party if m.partition(".")[0] in ("pybullet", "gymnasium") or
                m.startswith("brhl_gym.envs") or m == "brhl_gym.sim"}, third_party
