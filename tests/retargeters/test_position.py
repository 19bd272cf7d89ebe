"""The Position retargeter, and the contract all three Gauss-Newton retargeters share.

Shared contract (every retargeter × embodiment): joint limits and the per-frame step bound
hold over an erratic human trajectory, and already inside the QP (not only by the base
class's clipping); a QP solver returning None falls back to q_{t−1} and is counted; the Hydra
configs build the registered classes with the dataclass defaults.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from bench.embodiments import EMBODIMENTS
from bench.retargeters import RETARGETERS, make_retargeter
from bench.retargeters import qp as qp_module
from bench.retargeters.base import step_box
from bench.retargeters.position import PositionConfig, PositionRetargeter

from . import (
    OWNED,
    human_from_robot,
    human_trajectory,
    kinematics,
    object_position,
    scene,
    smooth_joint_trajectory,
)

CONF = Path(__file__).parents[2] / "conf" / "retargeter"
JUMP_FRAME = 10


def erratic_human(embodiment: str, frames: int = 20) -> np.ndarray:
    """(T, 21, 3): the home hand drifting rigidly, fingertips jittering, a 0.3 m jump at JUMP_FRAME."""
    kin, o = kinematics(embodiment), object_position(embodiment)
    home = human_from_robot(kin, scene(embodiment).home, o)
    rng = np.random.default_rng(1)
    drift = np.cumsum(rng.normal(0, 0.01, (frames, 1, 3)), axis=0)
    drift[JUMP_FRAME:] += np.array([0.0, 0.3, 0.1])
    jitter = np.zeros((frames, 21, 3))
    jitter[:, list(kin.spec.human_keypoint_indices)] = rng.normal(
        0, 0.02, (frames, kin.spec.num_keypoints, 3)
    )
    return home + drift + jitter


@pytest.mark.parametrize("embodiment", EMBODIMENTS.names())
@pytest.mark.parametrize("name", OWNED)
def test_limits_and_step_bound_hold(name: str, embodiment: str) -> None:
    kin, o = kinematics(embodiment), object_position(embodiment)
    retargeter = make_retargeter(name, kin)
    raw: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    solve = retargeter.solve

    def recording_solve(keypoints: np.ndarray, object_pos: np.ndarray) -> np.ndarray:
        box = step_box(retargeter.q_prev, retargeter.lower, retargeter.upper, retargeter.max_step)
        q = solve(keypoints, object_pos)
        raw.append((q, *box))
        return q

    retargeter.solve = recording_solve  # type: ignore[method-assign]
    retargeter.reset(scene(embodiment).home)
    previous = retargeter.q_prev.copy()
    moves = []
    for keypoints in erratic_human(embodiment):
        q, _ = retargeter.step(keypoints, o)
        assert np.all(q >= retargeter.lower) and np.all(q <= retargeter.upper)
        assert np.all(np.abs(q - previous) <= retargeter.max_step + 1e-12)
        moves.append(np.abs(q - previous) / retargeter.max_step)
        previous = q
    assert retargeter.failures == 0
    for q, lb, ub in raw:  # the QP box already enforces both, before any clipping
        assert np.all(q >= lb - 1e-9) and np.all(q <= ub + 1e-9)
    assert moves[JUMP_FRAME].max() > 0.99, "the jump should make the step bound active"


@pytest.mark.parametrize("embodiment", EMBODIMENTS.names())
def test_position_recovers_exact_keypoints(embodiment: str) -> None:
    kin, o = kinematics(embodiment), object_position(embodiment)
    q_true = smooth_joint_trajectory(embodiment, 25, move_arm=True)
    humans = human_trajectory(embodiment, q_true)
    retargeter = PositionRetargeter(kin, norm_delta=0.0)  # Eq. 3 as written: no lag
    retargeter.reset(scene(embodiment).home)
    errors = []
    for q_t, keypoints in zip(q_true, humans, strict=True):
        q, _ = retargeter.step(keypoints, o)
        errors.append(np.linalg.norm(kin.keypoints(q) - kin.keypoints(q_t), axis=1).mean())
    assert max(errors[3:]) < 5e-3, np.round(errors, 4)
    assert retargeter.failures == 0


def test_position_targets_are_scaled_about_the_object() -> None:
    """Eq. 3: a human keypoint moved by δ moves its robot target by αδ, whatever o is."""
    kin = kinematics("leap_ur5e")
    spec, o = kin.spec, object_position("leap_ur5e")
    retargeter = PositionRetargeter(kin, hand_only=True, iterations=20)
    q_home = scene("leap_ur5e").home
    human = human_from_robot(kin, q_home, o)
    delta = np.array([0.0, 0.0, 0.01])
    human[spec.fingers[1].human_tip] += delta  # index fingertip
    retargeter.reset(q_home)
    for _ in range(5):
        q, _ = retargeter.step(human, o)
    moved = kin.keypoints(q)[1] - kin.keypoints(q_home)[1]
    np.testing.assert_allclose(moved, spec.alpha * delta, atol=1.5e-3)


@pytest.mark.parametrize("embodiment", EMBODIMENTS.names())
@pytest.mark.parametrize("name", OWNED)
def test_qp_failure_falls_back_to_previous(
    name: str, embodiment: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    kin, o = kinematics(embodiment), object_position(embodiment)
    retargeter = make_retargeter(name, kin)
    q_true = smooth_joint_trajectory(embodiment, 3, move_arm=False)
    humans = human_trajectory(embodiment, q_true)
    retargeter.reset(scene(embodiment).home)
    q_ok, _ = retargeter.step(humans[0], o)
    assert retargeter.failures == 0 and not np.allclose(q_ok, scene(embodiment).home)
    monkeypatch.setattr(qp_module, "solve_qp", lambda *args, **kwargs: None)
    for frame, keypoints in enumerate(humans[1:], start=1):
        q, _ = retargeter.step(keypoints, o)
        np.testing.assert_array_equal(q, q_ok)
        assert retargeter.failures == frame


@pytest.mark.parametrize("name", OWNED)
def test_the_yaml_config_builds_the_registered_class_with_its_defaults(name: str) -> None:
    options = OmegaConf.to_container(OmegaConf.load(CONF / f"{name}.yaml"))
    kin = kinematics("allegro_gen3")
    retargeter = make_retargeter(name, kin, **options)
    assert type(retargeter) is RETARGETERS.get(name)
    assert retargeter.kinematics is kin
    defaults = {f.name: f.default for f in dataclasses.fields(retargeter.params)}
    assert options == defaults
    assert retargeter.params == type(retargeter.params)(**options)


def test_config_is_validated() -> None:
    with pytest.raises(ValueError, match="damping"):
        PositionConfig(damping=0.0)
    with pytest.raises(TypeError):
        PositionRetargeter(kinematics("leap_ur5e"), iteration=3)  # misspelt option
    assert PositionRetargeter(kinematics("leap_ur5e"), iterations=5).params.iterations == 5
