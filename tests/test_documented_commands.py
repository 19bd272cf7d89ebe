"""Every ``python -m bench ...`` command in the README, CONTRIBUTING.md and docs/ is valid.

Main-job commands (``python -m bench <overrides>``) are composed and planned exactly as the CLI
does before it runs a cell (:func:`bench.harness.job.plan_cells`, :func:`setup_from_cfg`): an
unknown name, key or value fails here as it would exit 2 there. A multirun's comma lists are
expanded into every combination. The other entry points (``python -m bench.<module>``) must
exist and answer ``--help`` with exit status 0. Running every command in full would take hours
(sweeps, trainings); this checks that none has gone stale.
"""

from __future__ import annotations

import itertools
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from bench.harness.job import compose_job, plan_cells, setup_from_cfg

ROOT = Path(__file__).parents[1]
DOCUMENTS = [ROOT / "README.md", ROOT / "CONTRIBUTING.md", *sorted((ROOT / "docs").glob("*.md"))]
PLUGIN_METHODS = {"my_scaled_position"}
"""Methods of the example plugin (examples/my_retargeter), registered only once it is installed."""


def documented_commands() -> list[tuple[str, list[str]]]:
    """(where, argv after ``python -m``) of every command in a bash block of the documents."""
    commands = []
    for document in DOCUMENTS:
        text = document.read_text()
        for block in re.findall(r"```(?:bash|sh)\n(.*?)```", text, re.S):
            for line in block.replace("\\\n", " ").splitlines():
                line = line.split(" #")[0].strip()
                if line.startswith("python -m bench"):
                    where = f"{document.relative_to(ROOT)}: {line}"
                    commands.append((where, shlex.split(line)[2:]))
    return commands


COMMANDS = documented_commands()
MAIN_JOBS = [(where, argv[1:]) for where, argv in COMMANDS if argv[0] == "bench"]
MODULES = sorted({argv[0] for _, argv in COMMANDS})


def test_the_documents_show_commands() -> None:
    assert len(MAIN_JOBS) >= 10 and {"bench", "bench.tables", "bench.verify"} <= set(MODULES)


def expanded(overrides: list[str]) -> list[list[str]]:
    """A multirun's overrides as the single jobs it launches (comma lists outside brackets)."""
    choices = []
    for override in overrides:
        key, _, value = override.partition("=")
        if value and "," in value and not value.startswith("["):
            choices.append([f"{key}={v}" for v in value.split(",")])
        else:
            choices.append([override])
    return [list(job) for job in itertools.product(*choices)]


@pytest.mark.parametrize(("where", "argv"), MAIN_JOBS, ids=[w for w, _ in MAIN_JOBS])
def test_a_documented_job_composes_and_plans(where: str, argv: list[str], monkeypatch) -> None:
    overrides = [a for a in argv if a not in ("-m", "--multirun")]
    if "--help" in overrides:
        pytest.skip("--help runs no job (the module check covers it)")
    if any(name in a for a in overrides for name in PLUGIN_METHODS):
        pytest.skip("names the example plugin (tests/retargeters/test_plugin_example.py runs it)")
    searchpath = any(a.startswith("hydra.searchpath=") for a in overrides)
    if searchpath and any(a.startswith("embodiment=") for a in overrides):
        # an example's YAML embodiment, whose first plan fits its calibration on the full data
        pytest.skip("names an example's embodiment (tests/embodiments/test_example_*.py runs it)")
    monkeypatch.chdir(ROOT)  # a relative search path is read from the current directory
    for job in expanded(overrides):
        cfg = compose_job(job)
        assert plan_cells(cfg), where
        setup_from_cfg(cfg)


@pytest.mark.slow
@pytest.mark.parametrize("module", MODULES)
def test_a_documented_entry_point_answers_help(module: str) -> None:
    run = subprocess.run(
        [sys.executable, "-m", module, "--help"], capture_output=True, text=True, cwd=ROOT
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stdout.strip()
