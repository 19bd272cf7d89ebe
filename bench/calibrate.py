"""``python -m bench.calibrate``: fit an embodiment's palm calibration on train demonstrations.

Runs :mod:`bench.eval.calibration` on the embodiment's train split (original demonstrations
only), prints the fitted frame and its residuals before and after, writes the calibration JSON
(by default where the embodiment reads it) and ``calibration_residuals.png`` into the Hydra run
folder. Exit status 2 for an invalid configuration.
"""

from __future__ import annotations

import sys
import warnings
from dataclasses import replace
from pathlib import Path

warnings.filterwarnings("ignore", message=r".*The DISPLAY environment variable is missing")

import hydra  # noqa: E402
import numpy as np  # noqa: E402
from hydra.core.hydra_config import HydraConfig  # noqa: E402
from omegaconf import DictConfig  # noqa: E402
from tqdm import tqdm  # noqa: E402

from bench.config import dataclass_from_cfg  # noqa: E402
from bench.embodiments.calibration import (  # noqa: E402
    PalmCorrespondence,
    calibration_path,
    save_calibration,
)
from bench.embodiments.config import embodiment_from_cfg  # noqa: E402
from bench.embodiments.menagerie import export_menagerie_root  # noqa: E402
from bench.errors import BenchError  # noqa: E402
from bench.eval.calibration import (  # noqa: E402
    PalmResiduals,
    angles,
    fit_calibration,
    rotation_mean,
    training_demonstrations,
)
from bench.human.pipeline import DataConfig, prepare_data  # noqa: E402
from bench.paths import CONF_DIR  # noqa: E402
from bench.provenance import code_commit, now_utc  # noqa: E402
from bench.scenes.table_top import SceneConfig  # noqa: E402


def residual_table(calibration: PalmCorrespondence) -> str:
    """The fit's residuals as a small table."""
    fit = calibration.fit
    pos, rot = fit["position_error_m"], fit["rotation_error_deg"]
    offset = ", ".join(f"{1000 * v:+.1f}" for v in fit["mean_offset_human_frame_m"])
    spread = ", ".join(f"{1000 * v:.1f}" for v in fit["offset_std_m"])
    return "\n".join(
        [
            f"palm calibration of {calibration.embodiment}: {fit['demos']} train demonstrations, "
            f"{fit['frames']} frames (contact to end)",
            f"palm site in the human frame (x palm normal, y thumb, z fingers): ({offset}) mm, "
            f"std ({spread}) mm",
            "",
            "                 uncalibrated  calibrated  calibrated p95",
            f"position (mm)    {1000 * pos['uncalibrated_median']:12.1f}  "
            f"{1000 * pos['calibrated_median']:10.1f}  {1000 * pos['calibrated_p95']:14.1f}",
            f"rotation (deg)   {rot['uncalibrated_median']:12.1f}  "
            f"{rot['calibrated_median']:10.1f}  {rot['calibrated_p95']:14.1f}",
            "",
            f"correspondence frame in the palm-site frame: position "
            f"({', '.join(f'{v:+.4f}' for v in calibration.position)}) m, quat (wxyz) "
            f"({', '.join(f'{v:+.4f}' for v in calibration.quat)})",
        ]
    )


def plot_residuals(residuals: PalmResiduals, name: str, path: Path) -> Path:
    """Histograms of the palm offset per axis and of the rotation error, before and after."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    mean = residuals.offsets.mean(axis=0)
    figure, axes = plt.subplots(1, 4, figsize=(14, 3.2))
    for axis, label, column in zip(
        axes[:3], ("x (palm normal)", "y (thumb)", "z (fingers)"), range(3), strict=True
    ):
        axis.hist(1000 * residuals.offsets[:, column], bins=40, alpha=0.6, label="uncalibrated")
        axis.hist(
            1000 * (residuals.offsets[:, column] - mean[column]),
            bins=40,
            alpha=0.6,
            label="calibrated",
        )
        axis.axvline(0.0, color="k", lw=0.8)
        axis.set_xlabel(f"palm offset {label}, mm")
    axes[0].legend(fontsize=8)
    axes[0].set_ylabel("frames")
    mean_rotation = rotation_mean(residuals.rotations)
    axes[3].hist(
        np.degrees(angles(residuals.rotations, np.eye(3))), bins=40, alpha=0.6, label="uncalibrated"
    )
    axes[3].hist(
        np.degrees(angles(residuals.rotations, mean_rotation)),
        bins=40,
        alpha=0.6,
        label="calibrated",
    )
    axes[3].set_xlabel("palm rotation error, deg")
    figure.suptitle(f"{name}: where Position puts the palm, relative to the tracked human palm")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def run(cfg: DictConfig) -> int:
    """Fits and writes the calibration described by ``cfg``; returns the exit status."""
    try:
        spec = embodiment_from_cfg(cfg.embodiment)
        export_menagerie_root(cfg.embodiment.get("menagerie_root"))
        data = replace(dataclass_from_cfg(DataConfig, cfg.data, "data"), augment=False)
        scene = dataclass_from_cfg(SceneConfig, cfg.scene, "scene")
        count = cfg.demos
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise BenchError(f"demos must be an integer >= 1, got {count!r}")
        prepared = prepare_data(spec.name, data)
        demos = len(training_demonstrations(prepared, count))
        bar = tqdm(total=demos, desc=f"calibrating {spec.name}", unit="demo", file=sys.stderr)
        calibration, residuals = fit_calibration(
            spec,
            prepared,
            scene,
            count,
            progress=lambda _: bar.update(),
            data_source=data.source,
            commit=code_commit(),
            created=now_utc(),
        )
        bar.close()
    except BenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    path = Path(cfg.out) if cfg.out else calibration_path(spec)
    save_calibration(calibration, path)
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    figure = plot_residuals(residuals, spec.name, out_dir / "calibration_residuals.png")
    print(residual_table(calibration))
    print(f"\nwritten: {path}, {figure}")
    return 0


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="calibrate")
def hydra_main(cfg: DictConfig) -> None:
    """Fits one calibration (Hydra's entry point)."""
    status = run(cfg)
    if status:
        sys.exit(status)


def main() -> None:
    """Entry point of ``python -m bench.calibrate``: exit status 2 where Hydra stops at the
    config (it exits with 1)."""
    try:
        hydra_main()
    except SystemExit as exit_:
        if exit_.code == 1:
            print(
                "error: bad configuration (Hydra's message above). Groups: embodiment, data, "
                "scene; keys: demos, out.",
                file=sys.stderr,
            )
            sys.exit(2)
        raise


if __name__ == "__main__":
    main()
