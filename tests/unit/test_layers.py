"""Layers without cycles (issue 14): every import of the twin, function-local ones included,
goes to the same package or to a lower layer, and the module graph has no cycle.

    core <- physics (hydraulics < actuators < sensors < controllers < safety; flight, mjcf, io)
         <- config <- engine <- experiments <- cosim <- api <- analysis, testing, campaign, viz,
         cli
"""

from __future__ import annotations

import ast
from pathlib import Path

TWIN = Path(__file__).resolve().parents[2] / "twin"

#: package -> layer; a module may import its own package and lower layers only
LAYERS: dict[str, float] = {
    "twin.core": 0,
    "twin.hydraulics": 1.0,
    "twin.mjcf": 1.0,
    "twin.io": 1.0,
    "twin.flight": 1.05,
    "twin.actuators": 1.1,
    "twin.sensors": 1.2,
    "twin.controllers": 1.3,
    "twin.safety": 1.4,
    "twin.config": 2,
    "twin.engine": 3,
    "twin.experiments": 4,
    "twin.cosim": 4.3,  # co-simulation: FMUs, pacing, packet I/O over the experiments
    "twin.analysis": 5,
    "twin.testing": 5.05,  # checks for users' tests (and the pytest plugin) beside analysis
    "twin.campaign": 5.1,
    "twin.viz": 5.2,
    "twin.api": 4.5,  # run(): config + engine + experiments, below what uses it
    "twin.cli": 5.4,
    "twin.__main__": 6,
    "twin": 6,  # the package's __init__ (it imports lazily, by name)
}


def _module(path: Path) -> str:
    rel = path.relative_to(TWIN.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _package(mod: str) -> str:
    for n in range(mod.count(".") + 1, 0, -1):
        head = ".".join(mod.split(".")[:n])
        if head in LAYERS:
            return head
    raise AssertionError(f"{mod}: in no layer of LAYERS (add its package)")


def _imports() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    known = {_module(p) for p in TWIN.rglob("*.py")}
    for path in TWIN.rglob("*.py"):
        mod = _module(path)
        deps = graph.setdefault(mod, set())
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                # "from pkg import mod" imports the module; "from mod import name" the module
                for a in node.names:
                    sub = f"{node.module}.{a.name}"
                    names.append(sub if sub in known else node.module)
            for name in names:
                if name.startswith("twin") and name in known and name != mod:
                    deps.add(name)
    return graph


def test_every_module_is_in_a_layer():
    for path in TWIN.rglob("*.py"):
        _package(_module(path))


def test_no_import_goes_up_a_layer():
    bad = []
    for mod, deps in _imports().items():
        pkg = _package(mod)
        for dep in deps:
            dpkg = _package(dep)
            if dpkg != pkg and LAYERS[dpkg] > LAYERS[pkg]:
                bad.append(f"{mod} -> {dep}")
    assert not bad, "imports up a layer:\n" + "\n".join(sorted(bad))


def test_the_module_graph_has_no_cycle():
    graph = _imports()
    # a package's __init__ re-exports its modules: an edge module -> package is an edge to
    # the modules it re-exports, not a cycle through the package
    state: dict[str, int] = {}
    stack: list[str] = []
    cycles = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for d in sorted(graph.get(m, ())):
            if state.get(d) == 1:
                cycles.append(" -> ".join([*stack[stack.index(d) :], d]))
            elif d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)
    assert not cycles, "import cycles:\n" + "\n".join(cycles)
