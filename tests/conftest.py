"""Test-session environment: a throw-away bench cache and the shared Menagerie copy when present."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

SHARED_MENAGERIE = Path(__file__).parents[2] / "shared" / "menagerie"


@pytest.fixture(scope="session", autouse=True)
def _bench_test_environment(tmp_path_factory: pytest.TempPathFactory):
    names = ("BENCH_CACHE_DIR", "MENAGERIE_ROOT")
    saved = {name: os.environ.get(name) for name in names}
    os.environ["BENCH_CACHE_DIR"] = str(tmp_path_factory.mktemp("bench_cache"))
    if SHARED_MENAGERIE.is_dir():
        os.environ["MENAGERIE_ROOT"] = str(SHARED_MENAGERIE)
    yield
    for name, value in saved.items():
        if value is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = value


@pytest.fixture(autouse=True)
def _objects_registered_by_a_test_are_gone_after_it(monkeypatch: pytest.MonkeyPatch):
    """A job's ``objects=<set>`` registers its objects and set; no other test sees them (they
    would widen DexH2R's shape catalogue and re-key its runs)."""
    from bench.objects import OBJECT_SETS, OBJECTS

    monkeypatch.setattr(OBJECTS, "_entries", dict(OBJECTS._entries))
    monkeypatch.setattr(OBJECT_SETS, "_entries", dict(OBJECT_SETS._entries))
