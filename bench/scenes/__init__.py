"""Table-top scenes composed from an embodiment, a table and a YCB object."""

from bench.scenes.table_top import Scene, SceneConfig, make_scene

__all__ = ["Scene", "SceneConfig", "make_scene"]
