"""Where a result comes from: the code's commit, the machine and the time.

Stored with every cell and training record (:mod:`bench.results.store`), next to the code
fingerprint (:mod:`bench.fingerprint`), which says what the code computes; the commit says
where to find it.
"""

from __future__ import annotations

import os
import platform
import subprocess
from datetime import UTC, datetime
from functools import cache

from bench.paths import REPO_ROOT

_OUTPUTS = (":(exclude)results", ":(exclude)paper_tables")
"""Pathspecs of the published outputs, which ``code_commit``'s dirty check ignores."""


@cache
def code_commit() -> str:
    """``git rev-parse HEAD`` of the checkout, ``+dirty`` if tracked files are modified.

    The published outputs (``results/``, ``paper_tables/``) do not count as modifications: a
    run that writes into the store must not mark its own later records dirty.
    """
    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=REPO_ROOT, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "--", ".", *_OUTPUTS],
            cwd=REPO_ROOT,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


@cache
def machine() -> str:
    """A short description of this machine: host, CPU count, OS, Python."""
    return (
        f"{platform.node()} ({os.cpu_count()} CPUs, {platform.system()} {platform.machine()}, "
        f"Python {platform.python_version()})"
    )


def now_utc() -> str:
    """The current UTC time, ISO 8601, seconds."""
    return datetime.now(UTC).isoformat(timespec="seconds")
