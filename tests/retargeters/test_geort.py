"""GeoRT: frames, finger chains, losses, the trained map's limits, smoothness and direction, caching."""

from __future__ import annotations

import contextlib
from dataclasses import asdict, replace
from functools import cache
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from scipy.spatial.transform import Rotation

from bench.embodiments import EMBODIMENTS
from bench.errors import PluginError
from bench.human.hand_frames import palm_center, wrist_frame
from bench.human.synthetic.hand_model import JOINT_LOWER, JOINT_UPPER, HandModel, couple_dip
from bench.retargeters import RETARGETERS, make_retargeter
from bench.retargeters import geort_training as training
from bench.retargeters.geort import GeoRTRetargeter, GeoRTRetargeterConfig
from bench.retargeters.geort_training import (
    FingerMLP,
    GeoRTConfig,
    GeoRTModel,
    chamfer,
    finger_joints,
    human_fingertips,
    robot_fingertips,
    train_geort,
)
from bench.retargeters.kinematics import RobotKinematics

from . import kinematics, object_position, scene

TINY = GeoRTConfig(
    fk_samples=10_000,
    fk_epochs=5,
    fk_batch_size=500,
    epochs=8,
    batch_size=512,
    cloud_size=4096,
    lr=2e-3,
)
"""About 7 s of training per hand (a 20x faster rate than GeoRT's 1e-4 makes up for the few steps)."""
STEP = 0.005
"""Length of the human fingertip perturbations of the smoothness and direction checks (m)."""
MAX_GAIN = 200.0
"""Bound on the secant gain ‖q_f(x + δ) − q_f(x)‖ / ‖δ‖ (rad/m), i.e. 1 rad per 5 mm of fingertip motion.

Measured on LEAP (held-out hands, |δ| = 5 mm): TINY median 15, max 66; the default config median
34, p99 111, max 306 (at the edges of the human workspace)."""


def human_keypoints(frames: int, seed: int, center: np.ndarray | None = None) -> np.ndarray:
    """(frames, 21, 3) random synthetic right hands: joints, size, wrist pose (within 5 cm of ``center``)."""
    rng = np.random.default_rng(seed)
    joints = couple_dip(rng.uniform(JOINT_LOWER, JOINT_UPPER, size=(frames, 20)))
    rotations = Rotation.random(frames, random_state=seed).as_matrix()
    positions = (np.zeros(3) if center is None else center) + rng.uniform(-0.05, 0.05, (frames, 3))
    sizes = rng.choice([0.9, 1.0, 1.1], size=frames)
    out = np.empty((frames, 21, 3))
    for size in np.unique(sizes):
        rows = sizes == size
        out[rows] = HandModel(size=size).keypoints(joints[rows], positions[rows], rotations[rows])
    return out


@cache
def trained(embodiment: str, config: GeoRTConfig = TINY) -> GeoRTModel:
    return train_geort(kinematics(embodiment), human_keypoints(3000, 0), config, progress=False)


def small(seed: int = 0) -> GeoRTConfig:
    return GeoRTConfig(
        seed=seed,
        fk_samples=2048,
        fk_epochs=2,
        fk_batch_size=512,
        epochs=2,
        batch_size=512,
        cloud_size=1024,
    )


@pytest.fixture
def fresh_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("BENCH_CACHE_DIR", str(tmp_path))
    return tmp_path


# -- frames and chains ---------------------------------------------------------------------------


def test_human_fingertips_are_in_the_palm_centred_wrist_frame():
    """The synthetic hand's own wrist frame is the operator frame, so x_f = tip − palm centre there."""
    hand = HandModel(size=1.05)
    joints = couple_dip(np.full(20, 0.3))
    rotation = Rotation.from_rotvec([0.3, -1.2, 0.5]).as_matrix()
    world = hand.keypoints(joints, np.array([0.4, -0.1, 0.2]), rotation)
    local = hand.local_keypoints(joints)
    spec = EMBODIMENTS.get("shadow_ur10e")
    expected = local[[4, 8, 12, 16, 20]] - palm_center(local)
    np.testing.assert_allclose(human_fingertips(world, spec), expected, atol=1e-12)
    np.testing.assert_allclose(human_fingertips(world, spec, 1.2), 1.2 * expected, atol=1e-12)


def test_robot_fingertips_are_in_the_correspondence_frame():
    kin = kinematics("leap_ur5e")
    q = scene("leap_ur5e").home.copy()
    q[kin.index.num_arm :] += 0.2
    origin, rotation = kin.correspondence_pose(q)
    expected = (kin.keypoints(q)[: kin.spec.num_fingers] - origin) @ rotation
    np.testing.assert_allclose(robot_fingertips(kin, q[None])[0], expected, atol=1e-12)
    palm, _ = kin.palm_pose(q)
    assert np.linalg.norm(origin - palm) > 0.03  # the calibration moved it off the palm site


def test_finger_chains_are_the_joints_from_palm_to_tip():
    leap = finger_joints(kinematics("leap_ur5e"))
    names = kinematics("leap_ur5e").index.joint_names
    assert [names[i] for i in leap[0]] == [
        "th_cmc",
        "th_axl",
        "th_mcp",
        "th_ipl",
    ]
    assert all(len(chain) == 4 for chain in leap)
    shadow_kin = kinematics("shadow_ur10e")
    shadow = finger_joints(shadow_kin)
    names = shadow_kin.index.joint_names
    assert [len(c) for c in shadow] == [5, 4, 4, 4, 5]  # THJ1-5 and LFJ1-5 (the metacarpal) have 5
    covered = {names[i] for chain in shadow for i in chain}
    hand = set(names[shadow_kin.index.num_arm :])
    assert hand - covered == {"rh_WRJ1", "rh_WRJ2"}  # the wrist is held at home


# -- losses --------------------------------------------------------------------------------------


def test_chamfer_matches_the_distance_matrix_in_value_and_gradient():
    gen = torch.Generator().manual_seed(0)
    points = torch.randn(64, 3, 3, generator=gen, dtype=torch.float64, requires_grad=True)
    targets = torch.randn(
        50, 3, 3, generator=gen, dtype=torch.float64
    )  # float32 cdist is off by 2e-5
    squared = torch.cdist(points.transpose(0, 1), targets.transpose(0, 1)).square()
    reference = (squared.min(2).values.mean(1) + squared.min(1).values.mean(1)).sum()
    (grad_ref,) = torch.autograd.grad(reference, points)
    value = chamfer(points, targets)
    (grad,) = torch.autograd.grad(value, points)
    assert value.item() == pytest.approx(reference.item(), rel=1e-5)
    torch.testing.assert_close(grad, grad_ref, rtol=1e-4, atol=1e-6)


def test_pinch_and_collision_terms_fire_only_on_their_pairs():
    model = trained("leap_ur5e")
    x = torch.zeros(8, 4, 3) + torch.tensor([0.05, 0.0, 0.08])
    apart = x + torch.arange(4.0)[None, :, None] * torch.tensor([0.0, 0.04, 0.0])
    pinch = apart.clone()
    pinch[:, 1] = pinch[:, 0] + 0.005  # thumb and index 8.7 mm apart, the rest >= 4 cm
    targets = torch.zeros(8, 4, 3)
    config = GeoRTConfig(collision_distance=1.0)  # every robot pair is "too close"
    no_pinch = training.geort_losses(model, x, apart, apart, targets, config)
    with_pinch = training.geort_losses(model, x, pinch, apart, targets, config)
    assert no_pinch["pinch"].item() == 0.0
    tips = model.forward_kinematics(model.inverse_kinematics(pinch)).detach()
    expected = (tips[:, 0] - tips[:, 1]).square().sum(-1).mean()
    assert with_pinch["pinch"].item() == pytest.approx(expected.item(), rel=1e-5)  # eval-mode BN
    assert no_pinch["collision"].item() > 0.0
    together = training.geort_losses(model, x, apart, x, targets, config)
    assert together["collision"].item() == 0.0  # human tips coincide: not a collision to avoid


# -- the trained map ---------------------------------------------------------------------------


def test_neural_fk_fits_mujoco():
    kin, model = kinematics("leap_ur5e"), trained("leap_ur5e")
    q_hat, tips = training.sample_fk_dataset(kin, model, 2000, np.random.default_rng(7))
    with torch.no_grad():
        error = (model.forward_kinematics(q_hat) - tips).norm(dim=-1)
    assert error.mean().item() < 0.008  # TINY: 4.8 mm (the default fit: 1.8 mm)


def test_joints_stay_within_limits_even_far_from_the_data():
    kin = kinematics("leap_ur5e")
    retargeter = GeoRTRetargeter(kin, model=trained("leap_ur5e"))
    keypoints = human_keypoints(200, 1)
    keypoints[:100] *= 3.0  # hands three times too large
    hand = retargeter.retarget_batch(keypoints)
    lower, upper = kin.index.lower[kin.index.num_arm :], kin.index.upper[kin.index.num_arm :]
    assert np.all(hand >= lower - 1e-6) and np.all(hand <= upper + 1e-6)


def _perturbed(
    keypoints: np.ndarray, spec, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Keypoints with each fingertip moved by δ_f (palm frame, |δ| = STEP), and the (T, F, 3) δ."""
    delta = rng.normal(size=(len(keypoints), spec.num_fingers, 3))
    delta *= STEP / np.linalg.norm(delta, axis=-1, keepdims=True)
    _, rotations = wrist_frame(keypoints)
    moved = keypoints.copy()
    tips = [f.human_tip for f in spec.fingers]
    moved[:, tips] += np.einsum("tij,tfj->tfi", rotations, delta)
    return moved, delta


def test_map_is_smooth_and_preserves_direction_on_held_out_hands():
    """Held-out hands: joint gain ‖Δq_f‖/‖δ‖ is bounded and MuJoCo fingertips move along δ."""
    kin = kinematics("leap_ur5e")
    retargeter = GeoRTRetargeter(kin, model=trained("leap_ur5e"))
    keypoints = human_keypoints(300, 2)
    moved, delta = _perturbed(keypoints, kin.spec, np.random.default_rng(3))
    hand, hand_moved = retargeter.retarget_batch(keypoints), retargeter.retarget_batch(moved)
    num_arm = kin.index.num_arm
    gains = np.stack(
        [
            np.linalg.norm(hand_moved[:, j - num_arm] - hand[:, j - num_arm], axis=1) / STEP
            for j in finger_joints(kin)
        ],
        axis=1,
    )
    assert gains.max() < MAX_GAIN
    q = np.tile(scene("leap_ur5e").home, (len(hand), 1))
    tips = robot_fingertips(kin, np.concatenate([q[:, :num_arm], hand], axis=1))
    tips_moved = robot_fingertips(kin, np.concatenate([q[:, :num_arm], hand_moved], axis=1))
    motion = tips_moved - tips
    cosine = np.sum(motion * delta, -1) / (np.linalg.norm(motion, axis=-1) * STEP + 1e-12)
    assert cosine.mean() > 0.5


# -- caching and determinism -----------------------------------------------------------------------


def test_second_call_loads_from_the_cache(fresh_cache: Path, monkeypatch: pytest.MonkeyPatch):
    kin, data = kinematics("allegro_gen3"), human_keypoints(500, 4)
    first = train_geort(kin, data, small(), progress=False)
    path = training.model_path(kin, data, small())
    assert path.is_file() and path.parent == fresh_cache / "geort" / "allegro_gen3"
    assert len(path.stem) == 16

    def fail(*args, **kwargs):
        raise AssertionError("trained again instead of loading the cache")

    monkeypatch.setattr(training, "_train_fk", fail)
    monkeypatch.setattr(training, "_train_ik", fail)
    second = train_geort(kin, data, small(), progress=False)
    for key, value in first.state_dict().items():
        torch.testing.assert_close(second.state_dict()[key], value, rtol=0, atol=0)
    with pytest.raises(AssertionError, match="trained again"):  # new data: a new key
        train_geort(kin, data[:400], small(), progress=False)


def test_new_data_reuses_the_cached_neural_fk(fresh_cache: Path, monkeypatch: pytest.MonkeyPatch):
    kin = kinematics("allegro_gen3")
    train_geort(kin, human_keypoints(500, 4), small(), progress=False)

    def fail(*args, **kwargs):
        raise AssertionError("neural FK trained again")

    monkeypatch.setattr(training, "_train_fk", fail)
    train_geort(kin, human_keypoints(500, 5), small(), progress=False)


def test_training_is_deterministic_per_seed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    kin, data = kinematics("allegro_gen3"), human_keypoints(500, 4)
    states, threads = [], torch.get_num_threads()
    for run, (seed, workers) in enumerate(((0, 1), (0, 2), (1, 1))):
        monkeypatch.setenv("BENCH_CACHE_DIR", str(tmp_path / str(run)))
        model = train_geort(kin, data, small(seed), progress=False, finger_workers=workers)
        states.append(model.state_dict())
    for key, value in states[0].items():  # the same seed on 1 and 2 finger threads
        torch.testing.assert_close(states[1][key], value, rtol=0, atol=0)
    assert not torch.equal(states[0]["ik.0.weight"], states[2]["ik.0.weight"])
    assert torch.get_num_threads() == threads  # training ran on one thread, then restored


def test_per_finger_layers_give_the_bits_of_one_batched_matmul_on_finger_major_rows():
    """The batch-major layout (one GEMM per finger, no transposed copies) changed no number:
    forward and gradients equal, bit for bit, the finger-major form it replaced."""
    torch.manual_seed(0)
    net = FingerMLP(4, 3, 5, 128, squash=True).train()
    x = torch.randn(2048, 4, 3, requires_grad=True)

    def finger_major(rows: torch.Tensor) -> torch.Tensor:
        h = rows.transpose(0, 1)
        for layer in net:
            if isinstance(layer, training.FingerLinear):
                h = torch.baddbmm(layer.bias, h, layer.weight)
            elif isinstance(layer, training.FingerBatchNorm):
                rows = h.shape[1]
                flat = torch.nn.BatchNorm1d.forward(layer, h.transpose(0, 1).reshape(rows, -1))
                h = flat.reshape(rows, 4, 128).transpose(0, 1)
            else:
                h = layer(h)
        return h.transpose(0, 1)

    outputs, grads = [], []
    for forward, workers in ((finger_major, 1), (net, 1), (net, 2), (net, 3)):
        with training.finger_threads(workers):
            out = forward(x)
            outputs.append(out)
            grads.append(torch.autograd.grad(out.square().sum(), [x, *net.parameters()]))
    for out, grad in zip(outputs[1:], grads[1:], strict=True):
        assert torch.equal(out, outputs[0])
        assert all(torch.equal(a, b) for a, b in zip(grad, grads[0], strict=True))
    net.eval()  # a retargeter's steps, outside autograd: a few rows, where per-finger GEMMs
    with torch.no_grad():  # round otherwise
        for rows in (1, 2, 3, 7, 64):
            tips = torch.randn(rows, 4, 3)
            assert torch.equal(net(tips), finger_major(tips))


def test_finger_threads_must_be_at_least_one():
    with (
        pytest.raises(ValueError, match="finger threads must be >= 1, got 0"),
        training.finger_threads(0),
    ):
        pass


def test_keeping_freed_memory_changes_no_number(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    kin, data = kinematics("leap_ur5e"), human_keypoints(300, 2)
    monkeypatch.setenv("BENCH_CACHE_DIR", str(tmp_path / "kept"))
    kept = train_geort(kin, data, small(0), progress=False).state_dict()
    monkeypatch.setattr(training, "freed_memory_kept", contextlib.nullcontext)
    monkeypatch.setenv("BENCH_CACHE_DIR", str(tmp_path / "plain"))
    plain = train_geort(kin, data, small(0), progress=False).state_dict()
    assert all(torch.equal(kept[k], plain[k]) for k in kept)


def test_a_neural_fk_prepared_first_gives_the_map_trained_at_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
):
    """``prepare_robot`` (the gallery calls it before the data exist) fills the FK cache alone;
    the map trained after it is the one trained in one go, bit for bit."""
    kin, data, config = kinematics("leap_ur5e"), human_keypoints(300, 3), small(0)
    monkeypatch.setenv("BENCH_CACHE_DIR", str(tmp_path / "once"))
    once = train_geort(kin, data, config, progress=False).state_dict()
    monkeypatch.setenv("BENCH_CACHE_DIR", str(tmp_path / "staged"))
    GeoRTRetargeter.prepare_robot(kin, training=asdict(config), progress=False)
    assert training.fk_path(kin, config).is_file()
    assert not training.model_path(kin, data, config).is_file()
    staged = train_geort(kin, data, config, progress=False).state_dict()
    assert all(torch.equal(once[k], staged[k]) for k in once)


# -- registry, config and the retargeter ---------------------------------------------------------


def test_registered_and_needs_training_data():
    assert "geort" in RETARGETERS
    with pytest.raises(PluginError, match="human_keypoints"):
        make_retargeter("geort", kinematics("leap_ur5e"))


def test_yaml_config_matches_the_defaults():
    path = Path(__file__).parents[2] / "conf" / "retargeter" / "geort.yaml"
    conf = yaml.safe_load(path.read_text())
    defaults = asdict(GeoRTRetargeterConfig())
    defaults["training"]["direction_step"] = list(defaults["training"]["direction_step"])
    assert conf == defaults


def test_model_of_another_embodiment_is_refused():
    with pytest.raises(ValueError, match="trained for 'leap_ur5e'"):
        GeoRTRetargeter(kinematics("allegro_gen3"), model=trained("leap_ur5e"))


@pytest.mark.parametrize("embodiment", EMBODIMENTS.names())
def test_retargeter_runs_on_every_embodiment(embodiment: str):
    kin = kinematics(embodiment)
    retargeter = make_retargeter(
        "geort",
        kin,
        human_keypoints=human_keypoints(500, 6),
        training=asdict(small()),
        progress=False,
    )
    home = scene(embodiment).home
    keypoints = human_keypoints(4, 7, object_position(embodiment) + np.array([0.0, 0.0, 0.1]))
    retargeter.reset(home)
    for frame in keypoints:
        q, _ = retargeter.step(frame, object_position(embodiment))
        assert q.shape == home.shape and np.isfinite(q).all()
        assert np.all(q >= kin.index.lower) and np.all(q <= kin.index.upper)
    assert retargeter.failures == 0
    solved = retargeter.solve(keypoints[-1], object_position(embodiment))
    np.testing.assert_allclose(
        solved[kin.index.num_arm :], retargeter.retarget_batch(keypoints[-1:])[0], atol=1e-6
    )
    uncovered = np.setdiff1d(
        np.arange(kin.index.num_arm, len(home)), np.concatenate(finger_joints(kin))
    )
    np.testing.assert_allclose(solved[uncovered], home[uncovered])


def test_the_cache_key_covers_the_palm_frame_and_the_scale(monkeypatch: pytest.MonkeyPatch):
    """A moved palm site, another calibration or another α gives another map (a new key)."""
    kin, data = kinematics("leap_ur5e"), human_keypoints(50, 4)
    base = training.model_path(kin, data, small())
    moved = RobotKinematics(kin.model, kin.index, replace(kin.spec, palm_offset=(0.0, 0.0, 0.0)))
    rescaled = RobotKinematics(kin.model, kin.index, replace(kin.spec, alpha=1.5))
    recalibrated = RobotKinematics(kin.model, kin.index, kin.spec)
    monkeypatch.setattr(
        recalibrated,
        "_correspondence",
        replace(kin.correspondence, position=(0.0, 0.0, 0.01)),
    )
    paths = {
        base,
        *(training.model_path(k, data, small()) for k in (moved, rescaled, recalibrated)),
    }
    assert len(paths) == 4
    assert training.model_path(kin, data, small()) == base  # and it is stable


def test_alpha_scaled_fingertips_anchor_the_map_to_the_scaled_hand():
    """GeoRT as shipped maps the α-scaled human fingertips (this benchmark's departure)."""
    spec = kinematics("leap_ur5e").spec
    assert training.human_scale(spec, GeoRTConfig()) == spec.alpha
    assert training.human_scale(spec, GeoRTConfig(alpha_scaled=False)) == 1.0
    x = torch.zeros(3, 4, 3)
    model = trained("leap_ur5e")
    terms = training.geort_losses(model, x, x[:0], x[:0], torch.zeros(8, 4, 3), small())
    y0 = model.forward_kinematics(model.inverse_kinematics(x))
    assert terms["anchor"].item() == pytest.approx(y0.square().sum(-1).mean(0).sum().item())
