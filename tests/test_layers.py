"""The layer map of CONTRIBUTING.md: every import of a ``bench`` module runs down the layers.

The imports that still run upward are listed in :data:`KNOWN_UPWARD` (issue #31 removes them):
a new upward import fails, and so does a listed one that is gone (take it off the list).
"""

from __future__ import annotations

import ast
from pathlib import Path

import bench

LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("foundations", ("bench", "bench.errors", "bench.registry", "bench.config", "bench.paths")),
    ("foundations", ("bench.fingerprint",)),
    ("assets", ("bench.objects", "bench.embodiments")),
    ("scenes", ("bench.scenes",)),
    ("human data", ("bench.human",)),
    ("retargeters", ("bench.retargeters",)),
    (
        "protocol",
        (
            "bench.eval",
            "bench.eval.task",
            "bench.eval.rollout",
            "bench.eval.metrics",
            "bench.eval.methods",
            "bench.eval.film",
            "bench.eval.calibration",
        ),
    ),
    ("methods", ("bench.policies",)),
    (
        "harness",
        ("bench.eval.cells", "bench.eval.job", "bench.eval.sweep", "bench.eval.logger"),
    ),
    ("harness", ("bench.results",)),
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

KNOWN_UPWARD = {
    ("bench.embodiments.spec", "bench.human.demonstration"),
    ("bench.eval.methods", "bench.policies"),
    ("bench.eval.methods", "bench.results.schema"),
    ("bench.eval.methods", "bench.results.store"),
    ("bench.policies.dexh2r", "bench.results.store"),
    ("bench.policies.training", "bench.results.stats"),
    ("bench.policies.training", "bench.results.store"),
    ("bench.policies.vividex_sp", "bench.eval.cells"),
}
"""(importer, imported) pairs that run up the layers today."""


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


def test_imports_run_down_the_layers_but_for_the_known_ones():
    upward = {
        (importer, imported)
        for importer, imported in bench_imports()
        if ORDER[layer_of(imported)] > ORDER[layer_of(importer)]
    }
    assert upward - KNOWN_UPWARD == set(), "new imports up the layer map (CONTRIBUTING.md)"
    assert KNOWN_UPWARD - upward == set(), "gone: take them off KNOWN_UPWARD"


def test_an_upward_import_is_caught():
    assert ORDER[layer_of("bench.eval.cells")] > ORDER[layer_of("bench.retargeters.position")]
    assert ORDER[layer_of("bench.eval.rollout")] < ORDER[layer_of("bench.eval.cells")]
