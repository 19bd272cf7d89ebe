"""Tests of bench.embodiments, and the examples' YAML embodiments they also cover."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import yaml

from bench.embodiments import EMBODIMENTS, EmbodimentSpec
from bench.embodiments.config import embodiment_from_cfg

EXAMPLES_DIR = Path(__file__).resolve().parents[2] / "examples"


def example_embodiments() -> list[Path]:
    """The examples' embodiment YAMLs (``examples/*/conf/embodiment/*.yaml``)."""
    return sorted(EXAMPLES_DIR.glob("*/conf/embodiment/*.yaml"))


@contextmanager
def registered(path: Path | None) -> Iterator[EmbodimentSpec | None]:
    """The embodiment of YAML ``path`` registered while the block runs, as a job would register
    it (``embodiment_from_cfg``); None registers nothing."""
    if path is None:
        yield None
        return
    spec = embodiment_from_cfg(yaml.safe_load(path.read_text()))
    try:
        yield spec
    finally:
        EMBODIMENTS._entries.pop(spec.name, None)
