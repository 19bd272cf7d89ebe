"""Where bench finds its inputs and keeps its caches."""

from __future__ import annotations

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent


def cache_dir() -> Path:
    """Root of bench's on-disk caches: ``$BENCH_CACHE_DIR`` or ``~/.cache/bench``."""
    root = Path(os.environ.get("BENCH_CACHE_DIR", Path.home() / ".cache" / "bench"))
    root.mkdir(parents=True, exist_ok=True)
    return root
