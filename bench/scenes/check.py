"""The scene check: ``python -m bench.scenes [group=option ...] [key=value ...]`` (Hydra).

Config ``conf/scene_check.yaml`` with the groups ``embodiment`` (leap_ur5e, allegro_gen3,
shadow_ur10e), ``objects`` (seen, unseen, all) and ``scene`` (default, the fields of
:class:`~bench.scenes.table_top.SceneConfig`).

For the chosen embodiment and each object of the chosen set it builds the table-top scene, holds
the home pose for :data:`HOLD_SECONDS` of control steps and prints one row per
object (build time, control steps per second, object drift, finger contacts, status).
The exit status is 0 when every object passes, 1 when one fails and 2 for a bad
configuration (an unknown embodiment or object set, say).
"""

from __future__ import annotations

import logging
import random
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig
from tqdm import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm

from bench.config import dataclass_from_cfg
from bench.embodiments.config import embodiment_from_cfg
from bench.embodiments.menagerie import export_menagerie_root
from bench.errors import BenchError
from bench.objects import OBJECT_SETS
from bench.objects.config import object_set_from_cfg
from bench.paths import CONF_DIR
from bench.scenes.table_top import SceneConfig, make_scene

log = logging.getLogger(__name__)

#: Seconds of control steps the scene check holds the home pose.
HOLD_SECONDS = 2.0

#: The scene check fails an object whose centre of mass moves more than this (mm) while
#: the hand holds still above the table: it was hit, or it slides, rolls or sinks.
MAX_DRIFT_MM = 10.0


class SceneCheckFailed(BenchError, RuntimeError):
    """A multirun job's scene check failed (a single run exits with its status instead)."""


@dataclass(frozen=True, kw_only=True)
class CheckRow:
    """Scene-check result of one object.

    Attributes:
        object: YCB object name.
        build_s: Wall time of :func:`make_scene` (MJCF build, collision geometry, compile).
        steps_per_s: Control steps per second while holding the home pose.
        drift_mm: How far the object's centre of mass moved over the hold.
        contacts: Fingers touching the object at the end of the hold.
        n_fingers: Fingers of the hand.
        error: Why the object failed, or None when it passed.
    """

    object: str
    build_s: float | None = None
    steps_per_s: float | None = None
    drift_mm: float | None = None
    contacts: int | None = None
    n_fingers: int | None = None
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


def scene_config_from_cfg(node: DictConfig | dict[str, Any]) -> SceneConfig:
    """The :class:`SceneConfig` of a ``scene`` config node; ConfigError on bad keys or values."""
    return dataclass_from_cfg(SceneConfig, node, "scene")


def check_object(embodiment: str, object_name: str, config: SceneConfig) -> CheckRow:
    """Builds the scene of ``object_name``, holds the home pose for HOLD_SECONDS and measures it.

    Any exception (a missing asset, an unstable simulation) becomes a failed row.
    """
    try:
        start = time.perf_counter()
        scene = make_scene(embodiment, object_name, config=config)
        build_s = time.perf_counter() - start
        n_steps = max(1, round(HOLD_SECONDS / scene.dt))
        before, _ = scene.object_pose()
        start = time.perf_counter()
        for _ in range(n_steps):
            scene.step(scene.home)
        elapsed = time.perf_counter() - start
        after, _ = scene.object_pose()
        contacts = scene.finger_contacts()
    except Exception as exc:  # one broken object must not hide the others
        log.exception("scene check of %s with %s failed", object_name, embodiment)
        return CheckRow(object=object_name, error=f"{type(exc).__name__}: {exc}")
    drift_mm = float(np.linalg.norm(after - before)) * 1000.0
    error = None
    if not np.isfinite(drift_mm) or drift_mm > MAX_DRIFT_MM:
        error = (
            f"object drifted {drift_mm:.1f} mm (> {MAX_DRIFT_MM:g} mm) while the hand held still"
        )
    return CheckRow(
        object=object_name,
        build_s=build_s,
        steps_per_s=n_steps / elapsed,
        drift_mm=drift_mm,
        contacts=int(contacts.sum()),
        n_fingers=len(contacts),
        error=error,
    )


def format_table(rows: list[CheckRow]) -> str:
    """A fixed-width text table of scene-check rows."""
    header = ("object", "compile s", "steps/s", "drift mm", "contacts", "status")
    lines = []
    for r in rows:
        lines.append(
            (
                r.object,
                "-" if r.build_s is None else f"{r.build_s:.2f}",
                "-" if r.steps_per_s is None else f"{r.steps_per_s:.0f}",
                "-" if r.drift_mm is None else f"{r.drift_mm:.2f}",
                "-" if r.contacts is None else f"{r.contacts}/{r.n_fingers}",
                "OK" if r.ok else "FAIL",
            )
        )
    widths = [max(len(row[i]) for row in [header, *lines]) for i in range(len(header))]

    def fmt(row: tuple[str, ...]) -> str:
        cells = [row[0].ljust(widths[0])] + [
            c.rjust(w) for c, w in zip(row[1:], widths[1:], strict=True)
        ]
        return "  ".join(cells)

    rule = "  ".join("-" * w for w in widths)
    return "\n".join([fmt(header), rule, *map(fmt, lines)])


def run_scene_check(cfg: DictConfig) -> int:
    """Runs the scene check described by ``cfg``; returns the exit status (0, 1 or 2)."""
    try:
        spec = embodiment_from_cfg(cfg.embodiment)
        embodiment = spec.name
        set_name = object_set_from_cfg(cfg.objects)
        objects = OBJECT_SETS.get(set_name)
        scene_config = scene_config_from_cfg(cfg.scene)
        export_menagerie_root(cfg.embodiment.get("menagerie_root"))
    except BenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    random.seed(cfg.seed)
    np.random.seed(cfg.seed)

    print(
        f"Scene check: {embodiment} ({spec.arm_robot} + {spec.hand_robot}), object set "
        f"'{set_name}' ({len(objects)} objects), collision={scene_config.collision}, "
        f"hold home pose {HOLD_SECONDS:g} s"
    )
    rows = []
    with logging_redirect_tqdm():  # log lines (e.g. CoACD progress) print above the bar
        progress = tqdm(objects, desc=f"scene check {embodiment}", unit="object", file=sys.stderr)
        for name in progress:
            progress.set_postfix_str(name)
            rows.append(check_object(embodiment, name, scene_config))
        progress.close()

    failed = [r for r in rows if not r.ok]
    table = format_table(rows)
    summary = f"{len(rows) - len(failed)} OK, {len(failed)} FAIL"
    notes = [
        "compile s: make_scene wall time (MJCF build, collision geometry, MuJoCo compile)",
        f"steps/s: control steps of {scene_config.control_dt:g} s per second of wall time",
        f"drift mm: object centre-of-mass displacement over the hold (FAIL above {MAX_DRIFT_MM:g})",
        "contacts: fingers touching the object at the end of the hold",
    ]
    failures = [f"FAIL {r.object}: {r.error}" for r in failed]
    text = "\n".join([table, "", summary, *failures, "", *notes])
    print(text)
    try:
        out_dir = Path(HydraConfig.get().runtime.output_dir)
    except ValueError:  # called outside a Hydra job
        out_dir = None
    if out_dir is not None:
        (out_dir / "scene_check.txt").write_text(text + "\n")
        log.info("scene check written to %s", out_dir / "scene_check.txt")
    return 1 if failed else 0


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="scene_check")
def main(cfg: DictConfig) -> None:
    """Entry point of ``python -m bench.scenes``."""
    status = run_scene_check(cfg)
    if not status:
        return
    if HydraConfig.get().mode == RunMode.MULTIRUN:
        # sys.exit would end the whole sweep; an exception fails only this job, and Hydra
        # exits non-zero once every job has run.
        raise SceneCheckFailed(f"scene check failed with exit status {status}; see above")
    sys.exit(status)
