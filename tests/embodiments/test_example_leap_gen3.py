"""The worked example ``examples/leap_gen3``: a LEAP hand on a Kinova Gen3 by YAML alone, from
the command line to a row of the simulation table, no Python written."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from . import EXAMPLES_DIR

CONF = EXAMPLES_DIR / "leap_gen3" / "conf"


def run(*argv: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", *argv], cwd=cwd, capture_output=True, text=True, timeout=900
    )


def test_a_yaml_hand_on_another_arm_runs_and_reaches_the_simulation_table(tmp_path: Path):
    results, tables = tmp_path / "results", tmp_path / "tables"
    job = run(
        "bench",
        "embodiment=leap_gen3",
        f"hydra.searchpath=[file://{CONF}]",
        "method=position",
        "budget=smoke",
        "scene.collision=hull",  # the suite's fast settings (no CoACD, a small data set)
        "data.synthetic.trajectories_per_object=4",
        f"results_dir={results}",
        f"hydra.run.dir={tmp_path / 'run'}",
        cwd=tmp_path,
    )
    assert job.returncode == 0, job.stderr[-2000:]
    rows = [line.split() for line in job.stdout.splitlines() if line.startswith("leap_gen3 ")]
    assert [row[:4] for row in rows] == [
        ["leap_gen3", "position", "test_seen", "2"],
        ["leap_gen3", "position", "test_unseen", "2"],
    ]
    made = run("bench.tables", "--results", str(results), "--out", str(tables), cwd=tmp_path)
    assert made.returncode == 0, made.stderr[-2000:]
    table = (tables / "table_simulation.tex").read_text()
    assert "leap\\_gen3" in table and "Position" in table
