"""The GeoRT retargeter (Yin et al. 2025): a learned human→robot fingertip map plus wrist tracking.

Per frame, the hand joints are one forward pass of the per-finger IK nets of a trained
:class:`~bench.retargeters.geort_training.GeoRTModel`,

    q_f = unnormalise(IK_f(x_f)),   x_f = s R_hᵀ (k_tip(f) − c(k)),

on the (α-scaled, s = α, unless ``training.alpha_scaled`` is false) human fingertips in the human
palm frame (no temporal filter, as GeoRT), and the arm joints come from
:class:`~bench.retargeters.wrist.WristTracker`, which puts the robot's palm-correspondence frame,
the origin of the robot side of the map, on the α-scaled human palm centre. Hand joints that no
finger chain contains (Shadow's wrist WRJ1/WRJ2) are held at their home value; Shadow's
little-finger metacarpal LFJ5 lies on the little finger's chain and is mapped with it.

The map is trained once per embodiment, training set and ``training.seed`` (:func:`train_geort`,
cached; in a cell the harness adds the cell's seed to it); pass a trained ``model`` or the
training keypoints (``human_keypoints``, e.g. every frame of the ``train`` split) to build the
retargeter.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bench.errors import DataFormatError
from bench.retargeters import RETARGETERS
from bench.retargeters.base import Retargeter, RetargeterConfig, RetargetingFailure
from bench.retargeters.geort_training import (
    GeoRTConfig,
    GeoRTModel,
    home_q,
    human_fingertips,
    human_scale,
    prepare_fk,
    train_geort,
)
from bench.retargeters.kinematics import RobotKinematics
from bench.retargeters.wrist import WristTracker


@dataclass(frozen=True, kw_only=True)
class GeoRTRetargeterConfig(RetargeterConfig):
    """Settings of :class:`GeoRTRetargeter`.

    Attributes:
        wrist_iterations: Palm-IK iterations per frame of the wrist tracker.
        training: Training settings, used when the retargeter trains (or loads) its own model.
    """

    wrist_iterations: int = 30
    training: GeoRTConfig = field(default_factory=GeoRTConfig)


class GeoRTRetargeter(Retargeter):
    """GeoRT hand map with the arm following the human wrist.

    Args:
        kinematics: FK of the embodiment.
        model: A trained map for this embodiment; if None it is trained (or loaded from the
            cache) from ``human_keypoints``.
        human_keypoints: (M, 21, 3) training keypoints, needed when ``model`` is None.
        progress: Show the training progress bars.
        **options: Fields of :class:`GeoRTRetargeterConfig`; ``training`` may be a mapping of
            :class:`GeoRTConfig` fields (as it comes from ``conf/retargeter/geort.yaml``).

    Raises:
        ValueError: neither a model nor training keypoints were given, or the model was
            trained for another embodiment.
    """

    name = "geort"
    config_class = GeoRTRetargeterConfig
    needs_training_data = True
    """The harness passes the train split's human keypoints as ``human_keypoints``."""

    def __init__(
        self,
        kinematics: RobotKinematics,
        *,
        model: GeoRTModel | None = None,
        human_keypoints: np.ndarray | None = None,
        progress: bool = True,
        **options: Any,
    ):
        training = training_config(options.pop("training", None))
        self.params = self.config_class(training=training, **options)
        super().__init__(kinematics, self.params)
        if model is None:
            if human_keypoints is None:
                raise ValueError(
                    "GeoRT needs a trained map: pass model=train_geort(kinematics, keypoints) or "
                    "human_keypoints=(M, 21, 3) training keypoints (e.g. the train split's "
                    "demonstration keypoints stacked); the map is trained once and cached."
                )
            model = train_geort(kinematics, human_keypoints, training, progress=progress)
        if model.embodiment != self.spec.name:
            raise ValueError(
                f"GeoRT model was trained for '{model.embodiment}', not '{self.spec.name}'"
            )
        self.model = model.eval()
        self.scale = human_scale(self.spec, training)
        self.wrist = WristTracker(
            kinematics, alpha=self.spec.alpha, iterations=self.params.wrist_iterations
        )
        self.num_arm = kinematics.index.num_arm
        self.home_hand = home_q(kinematics)[self.num_arm :]
        rows = [np.full(len(j), f) for f, j in enumerate(model.joints)]
        self._finger = np.concatenate(rows)
        self._slot = np.concatenate([np.arange(len(j)) for j in model.joints])
        self._column = np.concatenate(model.joints) - self.num_arm

    @classmethod
    def prepare_robot(cls, kinematics: RobotKinematics, **options: Any) -> None:
        """Fits and caches the neural FK (the robot-only half of the map), :func:`prepare_fk`."""
        progress = options.get("progress", True)
        prepare_fk(kinematics, training_config(options.get("training")), progress=progress)

    def retarget_batch(self, keypoints: np.ndarray) -> np.ndarray:
        """Hand joints (T, n_hand) for human keypoints (T, 21, 3), in one batched forward pass."""
        q_fingers = self.model.finger_q(
            human_fingertips(np.asarray(keypoints, float), self.spec, self.scale)
        )
        hand = np.tile(self.home_hand, (len(q_fingers), 1))
        hand[:, self._column] = q_fingers[:, self._finger, self._slot]
        return hand

    def solve(self, keypoints: np.ndarray, object_pos: np.ndarray) -> np.ndarray:
        assert self.q_prev is not None
        keypoints = np.asarray(keypoints, float)
        try:
            hand = self.retarget_batch(keypoints[None])[0]
            arm = self.wrist.arm_targets(keypoints, np.asarray(object_pos, float), self.q_prev)
        except DataFormatError as exc:
            raise RetargetingFailure(f"geort: {exc}") from exc
        return np.concatenate([arm, hand])


def training_config(training: GeoRTConfig | Mapping[str, Any] | None) -> GeoRTConfig:
    """The map's training settings from a retargeter option (a mapping from YAML, or None)."""
    if training is None:
        return GeoRTConfig()
    return GeoRTConfig(**training) if isinstance(training, Mapping) else training


RETARGETERS.register("geort", GeoRTRetargeter)
