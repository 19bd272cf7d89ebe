"""The paper's six methods: their registry names, display names and kinds, in the order of its tables.

The one place these names are spelled: the method sets of the command line
(:data:`bench.harness.methods.METHOD_SETS`) and the tables' rows (:mod:`bench.results.tables`)
read them from here. It imports nothing of bench, so the tables stay light.
"""

from __future__ import annotations

from typing import Final

KINEMATIC_METHODS: Final = ("position", "vector", "dexpilot", "geort")
"""The kinematic retargeters, rolled out open loop."""
RL_METHODS: Final = ("vividex_sp", "dexh2r")
"""The RL methods, closed-loop policies."""
DISPLAY_NAMES: Final = {
    "position": "Position",
    "vector": "Vector",
    "dexpilot": "DexPilot",
    "geort": "GeoRT",
    "vividex_sp": "ViViDex-SP",
    "dexh2r": "DexH2R",
}
"""Registry name → display name, in table order (other methods follow under their own name)."""
