"""The layer map of CONTRIBUTING.md: every import of a ``bench`` module runs down the layers,
and ``bench``'s packages import each other without a cycle.
"""

from __future__ import annotations

import ast
from pathlib import Path

import bench

LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "foundations",
        (
            "bench",
            "bench.errors",
            "bench.registry",
            "bench.config",
            "bench.paths",
            "bench.fingerprint",
            "bench.provenance",
            "bench.keypoints",
        ),
    ),
    ("assets", ("bench.objects", "bench.embodiments")),
    ("scenes", ("bench.scenes",)),
    ("human data", ("bench.human",)),
    ("retargeters", ("bench.retargeters",)),
    ("protocol", ("bench.eval",)),
    ("methods", ("bench.policies",)),
    ("harness", ("bench.harness", "bench.results")),
    (
        "commands",
        (
            "bench.cli",
            "bench.__main__",
            "bench.tables",
            "bench.calibrate",
            "bench.verify",
            "bench.replay",
            "bench.gallery",
        ),
    ),
)
"""(layer, module prefixes), bottom first; a module belongs to its longest matching prefix."""

ORDER = {name: rank for rank, name in enumerate(dict.fromkeys(name for name, _ in LAYERS))}


def layer_of(module: str) -> str:
    """The layer of ``module`` (its longest matching prefix in :data:`LAYERS`)."""
    matches = [
        (len(prefix), name)
        for name, prefixes in LAYERS
        for prefix in prefixes
        if module == prefix or module.startswith(prefix + ".")
    ]
    assert matches, f"{module} is in no layer of tests/test_layers.py"
    return max(matches)[1]


def bench_imports() -> set[tuple[str, str]]:
    """(importer, imported) for every absolute import of a ``bench`` module in the package."""
    root = Path(bench.__file__).parent
    pairs = set()
    for path in sorted(root.rglob("*.py")):
        module = ".".join(("bench", *path.relative_to(root).with_suffix("").parts))
        module = module.removesuffix(".__init__")
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            else:
                continue
            pairs |= {(module, name) for name in names if name.split(".")[0] == "bench"}
    return pairs


def test_every_module_is_in_a_layer():
    for importer, imported in bench_imports():
        layer_of(importer), layer_of(imported)


def test_imports_run_down_the_layers():
    upward = {
        (importer, imported)
        for importer, imported in bench_imports()
        if ORDER[layer_of(imported)] > ORDER[layer_of(importer)]
    }
    assert upward == set(), "imports up the layer map (CONTRIBUTING.md)"


def test_an_upward_import_is_caught():
    assert ORDER[layer_of("bench.harness.cells")] > ORDER[layer_of("bench.retargeters.position")]
    assert ORDER[layer_of("bench.eval.rollout")] < ORDER[layer_of("bench.harness.cells")]


def package_of(module: str) -> str:
    """``bench.X`` for a module of the package or subpackage X (``bench`` for ``bench`` itself)."""
    return ".".join(module.split(".")[:2])


def package_cycles(pairs: set[tuple[str, str]]) -> list[list[str]]:
    """Cycles of the package graph of ``pairs`` (importer, imported), one per package on one."""
    graph: dict[str, set[str]] = {}
    for importer, imported in pairs:
        a, b = package_of(importer), package_of(imported)
        if a != b:
            graph.setdefault(a, set()).add(b)
    cycles, done = [], set()

    def visit(node: str, path: list[str]) -> None:
        if node in path:
            cycles.append([*path[path.index(node) :], node])
            return
        if node in done:
            return
        for nxt in sorted(graph.get(node, ())):
            visit(nxt, [*path, node])
        done.add(node)

    for node in sorted(graph):
        visit(node, [])
    return cycles


def test_no_import_cycle_among_the_packages():
    assert package_cycles(bench_imports()) == []


def test_a_package_cycle_is_caught():
    pairs = {
        ("bench.eval.cells", "bench.policies.dexh2r"),
        ("bench.policies.dexh2r.env", "bench.eval.task"),
    }
    assert package_cycles(pairs) == [["bench.eval", "bench.policies", "bench.eval"]]
