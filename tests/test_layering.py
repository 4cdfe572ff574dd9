"""The import graph of src/eventdc: no cycles (function-local imports included), and the layering
of docs/architecture.md (the commands sit on eventdc.runtime, none imports another's module)."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"


def _modules() -> dict[str, Path]:
    """Dotted name -> file, for every module and package of eventdc (a package is its __init__)."""
    out = {}
    for path in sorted((SRC / "eventdc").rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imported(node: ast.AST, module: str, is_package: bool, modules: dict[str, Path]) -> list[str]:
    """The eventdc modules one import statement names (``from pkg import sub`` names ``pkg.sub``)."""
    if isinstance(node, ast.Import):
        targets = [alias.name for alias in node.names]
    elif isinstance(node, ast.ImportFrom):
        if node.level:  # relative: resolve against this module's package
            package = module.split(".") if is_package else module.split(".")[:-1]
            base = ".".join(package[:len(package) - node.level + 1] + ([node.module] if node.module else []))
        else:
            base = node.module or ""
        targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
    else:
        return []
    found = []
    for name in targets:
        while name and name not in modules:  # ``import eventdc.x.y`` of a name inside a module
            name = name.rpartition(".")[0]
        if name.startswith("eventdc") and name != module:
            found.append(name)
    return found


def import_graph() -> dict[str, dict[str, int]]:
    """module -> {imported module: line of the first such import}, every import in the file."""
    modules = _modules()
    graph: dict[str, dict[str, int]] = {}
    for name, path in modules.items():
        edges: dict[str, int] = {}
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            for target in _imported(node, name, path.name == "__init__.py", modules):
                edges.setdefault(target, node.lineno)
        graph[name] = edges
    return graph


def find_cycle(graph: dict[str, dict[str, int]]) -> list[str] | None:
    """One cycle as [a, b, ..., a], or None (iterative depth-first search)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    for root in sorted(graph):
        if root in state:
            continue
        path, stack = [root], [iter(sorted(graph[root]))]
        state[root] = 1
        while stack:
            nxt = next(stack[-1], None)
            if nxt is None:
                state[path.pop()] = 2
                stack.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            elif nxt not in state:
                state[nxt] = 1
                path.append(nxt)
                stack.append(iter(sorted(graph.get(nxt, {}))))
    return None


def _describe(cycle: list[str], graph) -> str:
    return " -> ".join(f"{a} (line {graph[a][b]})" for a, b in zip(cycle, cycle[1:])) + f" -> {cycle[-1]}"


def test_the_cycle_finder_finds_cycles_and_only_cycles():
    assert find_cycle({"a": {"b": 1}, "b": {"c": 1}, "c": {}}) is None
    assert find_cycle({"a": {"b": 1, "c": 1}, "b": {"c": 1}, "c": {}}) is None  # a diamond
    assert find_cycle({"a": {"b": 1}, "b": {"c": 1}, "c": {"a": 1}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b": 1}, "b": {"b2": 1}, "b2": {"b": 1}}) == ["b", "b2", "b"]


def test_the_graph_sees_every_kind_of_import():
    graph = import_graph()
    assert "eventdc.errors" in graph["eventdc.io"]  # module level
    assert "eventdc.datasets.layout" in graph["eventdc.synth.dataset"]  # ``from a.b import name``
    assert "eventdc.models.registry" in graph["eventdc.models"]  # in a package's __init__
    assert "eventdc.ops.deform_conv_numba" in graph["eventdc.ops.dispatch"]  # function-local


def test_no_import_cycles():
    graph = import_graph()
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + _describe(cycle, graph)


# The commands' modules: each sits on eventdc.runtime (and the layers below it), and none imports
# another's (eventdc.cli loads them by name, only when their command runs).
COMMANDS = ("eventdc.train", "eventdc.evaluate", "eventdc.infer", "eventdc.export", "eventdc.bench", "eventdc.demo")


def test_no_module_imports_a_command_module():
    graph = import_graph()
    offenders = [f"{m} imports {c} (line {line})" for m, edges in graph.items() for c, line in edges.items()
                 if c in COMMANDS]
    assert not offenders, "; ".join(offenders)


def test_the_runtime_layer_imports_no_command_and_nothing_above_it():
    graph = import_graph()
    above = set(COMMANDS) | {"eventdc", "eventdc.api", "eventdc.cli"}
    for module, edges in graph.items():
        if module.startswith("eventdc.runtime"):
            assert not above & set(edges), (module, sorted(above & set(edges)))


def _handlers(tree: ast.AST) -> set[str]:
    """Names passed as ``set_defaults(func=NAME)``: the functions a command runs."""
    return {kw.value.id for node in ast.walk(tree) if isinstance(node, ast.Call)
            and getattr(node.func, "attr", "") == "set_defaults"
            for kw in node.keywords if kw.arg == "func" and isinstance(kw.value, ast.Name)}


def test_every_command_handler_is_a_thin_wrapper():
    """At most 30 lines each: the work is in a public function that tests and users call."""
    long, seen = [], 0
    for path in sorted((SRC / "eventdc").rglob("*.py")):
        tree = ast.parse(path.read_text())
        names = _handlers(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef) and node.name in names:
                seen += 1
                if node.end_lineno - node.lineno + 1 > 30:
                    long.append(f"{path.relative_to(SRC)}:{node.lineno} {node.name} "
                                f"({node.end_lineno - node.lineno + 1} lines)")
    assert seen >= 20  # every command and subcommand is found
    assert not long, "; ".join(long)


def test_sources_and_docs_point_to_nothing_outside_the_repository():
    """The method is described in docs/model.md; nothing refers to a paper summary outside the repo."""
    root = SRC.parent
    files = [p for p in (SRC / "eventdc").rglob("*") if p.suffix in (".py", ".yaml")] + list((root / "docs").glob("*.md"))
    offenders = [str(p.relative_to(root)) for p in files if "PAPER.md" in p.read_text()]
    assert not offenders, offenders
