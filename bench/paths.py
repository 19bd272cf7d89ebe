"""Where bench finds its inputs and keeps its caches."""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

REPO_ROOT = Path(__file__).resolve().parent.parent

#: The Hydra config folder. Absolute on purpose: Hydra resolves a relative ``config_path`` of a
#: function defined in an imported module (``bench.cli``) as ``pkg://<module path>``, and
#: ``"../conf"`` then becomes the non-existent package ``pkg://conf``. The folder is found
#: from this file, so it needs a source checkout (``pip install -e .``).
CONF_DIR = REPO_ROOT / "conf"


def cache_dir() -> Path:
    """Root of bench's on-disk caches: ``$BENCH_CACHE_DIR`` or ``~/.cache/bench``."""
    root = Path(os.environ.get("BENCH_CACHE_DIR", Path.home() / ".cache" / "bench"))
    root.mkdir(parents=True, exist_ok=True)
    return root


def content_key(payload: Any, *chunks: bytes, digits: int = 16) -> str:
    """The address of what ``payload`` (and ``chunks``) determine: its first ``digits`` hex digits of

        sha256(json(payload) ‖ chunk₁ ‖ chunk₂ ‖ …),

    json with sorted keys and ``str(·)`` for what JSON cannot write. Every cache (data sets,
    prepared and augmented data, collision meshes, GeoRT maps, policies) and the results
    store's cell keys are addressed this way, so equal inputs find the same entry and any
    change of them a new one.
    """
    digest = hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode())
    for chunk in chunks:
        digest.update(chunk)
    return digest.hexdigest()[:digits]


@contextmanager
def file_lock(path: Path) -> Iterator[None]:
    """Holds an exclusive advisory lock on ``path`` (created if missing) for the block.

    Parallel sweep cells that need the same costly cache entry (prepared data, a trained
    map) take the lock, so one computes it while the others wait and then load it.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
