"""Embodiments: a right dexterous hand on an arm. One registry, filled from the YAML configs of
``conf/embodiment/`` (one file per embodiment, :mod:`bench.embodiments.config`) and by the
``bench.embodiments`` entry points."""

from bench.embodiments.config import spec_from_file
from bench.embodiments.home import with_home
from bench.embodiments.spec import EmbodimentSpec, FingerSpec
from bench.paths import CONF_DIR
from bench.registry import Registry

EMBODIMENT_CONF_DIR = CONF_DIR / "embodiment"
"""Where the built-in embodiments' YAML configs live."""

EMBODIMENTS: Registry[EmbodimentSpec] = Registry("embodiment", "bench.embodiments")
for _path in sorted(EMBODIMENT_CONF_DIR.glob("*.yaml")):
    _spec = with_home(spec_from_file(_path))
    EMBODIMENTS.register(_spec.name, _spec)

__all__ = ["EMBODIMENTS", "EmbodimentSpec", "FingerSpec"]
