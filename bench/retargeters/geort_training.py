"""GeoRT (Yin et al. 2025): a learned per-finger map from human to robot fingertip positions.

Frames. Each side's fingertips are expressed in its palm frame, which share one convention
(x palm normal, y towards the thumb, z wrist to fingers) and one origin, the palm centre:

    human  x_f = s R_hᵀ (k_tip(f) − c(k)),   R_h = wrist_frame(k) rotation, c = palm_center(k),
    robot  y_f = R_pᵀ (p_tip(f)(q) − p_p),   (p_p, R_p) = palm-correspondence pose,

so the human palm centre and the robot's calibrated palm-correspondence frame
(:mod:`bench.embodiments.calibration`), which :mod:`bench.retargeters.wrist` puts on top of
each other, are the two origins. Departure from GeoRT (``alpha_scaled``, the default): the human
fingertips are scaled by s = α, the embodiment's robot/human scale that every other method and
the α-scaled objects use, and an anchoring term ties each mapped fingertip to its scaled human
target; GeoRT itself uses s = 1 and lets the chamfer term alone align the two workspaces, which
leaves the robot's grasp aperture at the unscaled human's (``alpha_scaled: false`` and
``anchor_weight: 0`` give that original).

Networks, one per finger f with joints q_f (the joints on the kinematic chain from the palm
body to the fingertip), joints normalised as q̂ = 2(q − lo)/(hi − lo) − 1 ∈ [−1, 1]:

    FK_f : q̂_f ↦ y_f     Linear(n_f,128)→LeakyReLU→BN→Linear(128,128)→LeakyReLU→BN→Linear(128,3)
    IK_f : x_f ↦ q̂_f     Linear(3,128)→LeakyReLU→BN→Linear(128,128)→LeakyReLU→BN→Linear(128,n_f)→Tanh

FK_f is fitted by MSE to MuJoCo fingertips at uniformly random joints and then frozen; with
g = FK ∘ IK, the IK nets minimise (B rows of per-finger fingertip clouds x, F fingers)

    L = w_dir L_dir + w_ch L_ch + w_curv L_curv + w_pinch L_pinch + w_col L_col + w_an L_an,

    L_dir   = −mean_{b,f} cos(δ, g(x + δ) − g(x)),   δ = u · (0.001 + 0.01 U(0, 1)), u unit
    L_ch    = Σ_f [mean_b min_j ‖g_f(x_b) − t_j‖² + mean_j min_b ‖g_f(x_b) − t_j‖²]
              (t: B robot fingertip samples of finger f from the FK data set)
    L_curv  = mean ((g(x + ε) + g(x − ε) − 2 g(x))²),   ε = 0.002 u (mean over coordinates)
    L_pinch = Σ_{i<j} Σ_b m_bij ‖g_i − g_j‖² / (Σ_b m_bij + 1e-7),   m_bij = [‖x_bi − x_bj‖ < 0.015]
    L_col   = Σ_{i<j} mean_b [‖x_bi − x_bj‖ > c] · max(0, d − ‖g_i − g_j‖)²
    L_an    = Σ_f mean_b ‖g_f(x_b) − x_bf‖²    (the anchoring term; not in GeoRT)

with GeoRT's weights (1, 80, 0.1, 1) and w_col = 0 (GeoRT left collision out; L_col is this
benchmark's optional fingertip-proximity proxy for it). As in GeoRT the clouds of different
fingers are shuffled independently (a row mixes frames), so L_dir, L_ch and L_curv see each
finger's own distribution; L_pinch and L_col need whole frames and are evaluated on extra rows
of real frames (pinch rows drawn from the frames where some pair pinches, collision rows from
all frames). All rows go through the IK nets in one pass, so they share batch-norm statistics.

The per-finger nets are stored as one module whose layers carry a leading finger axis
(:class:`FingerLinear`), which is F independent MLPs evaluated side by side; fingers
with fewer joints than the largest are zero-padded (padded FK inputs are held at 0 and padded
IK outputs are ignored).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import hashlib
import math
import os
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import torch
from scipy.spatial import cKDTree
from torch import nn
from tqdm import tqdm

from bench.embodiments.spec import EmbodimentSpec
from bench.fingerprint import code_fingerprint
from bench.human.hand_frames import palm_center, wrist_frame
from bench.paths import cache_dir, content_key, file_lock
from bench.retargeters.kinematics import RobotKinematics

CACHE_VERSION = 2
"""Bumped whenever the training procedure changes, so stale caches are not reused."""


@dataclass(frozen=True, kw_only=True)
class GeoRTConfig:
    """Training settings; the defaults follow GeoRT except where noted.

    The defaults train a hand in about 3 minutes on a 2-core CPU (measured from a cold cache:
    LEAP 174 s, Allegro 193 s, Shadow 229 s, most of it the IK stage), FK data and fit included.

    Attributes:
        seed: Seeds FK sampling, initialisation and batching (training is deterministic per seed).
            In a cell the harness adds the cell's seed, so each seed trains its own map.
        hidden: Width of both hidden layers.
        fk_samples: Uniform joint samples of the neural-FK data set (GeoRT: 100k).
        fk_epochs, fk_batch_size, fk_lr: Neural-FK training, Adam on MSE (GeoRT: 200 epochs
            of batch 256 at 5e-4; fewer, larger batches with a cosine-decayed rate fit as well
            in a fraction of the time).
        epochs: IK epochs over the fingertip clouds (GeoRT README: stop at 30–50).
        batch_size: IK rows per step, also the robot samples per chamfer term.
        lr, weight_decay: AdamW on the IK nets.
        cloud_size: Points per finger after voxel downsampling and resampling (GeoRT: 50k).
        voxel_size: Voxel edge of the fingertip-cloud downsampling (m).
        direction_weight, chamfer_weight, curvature_weight, pinch_weight, collision_weight:
            Loss weights.
        direction_step: (min, range) of the direction-loss perturbation length (m).
        curvature_step: Length of the curvature-loss perturbation (m).
        pinch_distance: Human fingertip pairs closer than this are pinching (m).
        pair_batch_size: Rows of real frames per step for L_pinch and for L_col.
        collision_distance: d of L_col, robot fingertip pairs closer than this are penalised (m).
        collision_clearance: c of L_col, only human pairs at least this far apart count (m).
        alpha_scaled: Scale the human fingertips by the embodiment's α (this benchmark's
            departure from GeoRT, consistent with the α-scaled objects); False: GeoRT's s = 1.
        anchor_weight: w_an of L_an, which ties mapped fingertips to the (scaled) human ones
            (0: GeoRT's loss).
    """

    seed: int = 0
    hidden: int = 128
    fk_samples: int = 100_000
    fk_epochs: int = 10
    fk_batch_size: int = 1024
    fk_lr: float = 3e-3
    epochs: int = 30
    batch_size: int = 2048
    lr: float = 1e-4
    weight_decay: float = 1e-2
    cloud_size: int = 50_000
    voxel_size: float = 0.001
    direction_weight: float = 1.0
    chamfer_weight: float = 80.0
    curvature_weight: float = 0.1
    pinch_weight: float = 1.0
    collision_weight: float = 0.0
    direction_step: tuple[float, float] = (0.001, 0.01)
    curvature_step: float = 0.002
    pinch_distance: float = 0.015
    pair_batch_size: int = 256
    collision_distance: float = 0.02
    collision_clearance: float = 0.03
    alpha_scaled: bool = True
    anchor_weight: float = 80.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "direction_step", tuple(self.direction_step))  # YAML gives a list
        for name in ("hidden", "fk_samples", "fk_epochs", "fk_batch_size", "epochs", "batch_size"):
            if getattr(self, name) < 1:
                raise ValueError(f"GeoRTConfig.{name} must be >= 1, got {getattr(self, name)}")
        if self.cloud_size < self.batch_size:
            raise ValueError(
                f"GeoRTConfig.cloud_size ({self.cloud_size}) must be >= batch_size ({self.batch_size})"
            )
        if self.fk_samples < self.fk_batch_size:
            raise ValueError(
                f"GeoRTConfig.fk_samples ({self.fk_samples}) must be >= fk_batch_size ({self.fk_batch_size})"
            )

    def fk_fields(self) -> dict[str, Any]:
        """The fields the neural FK depends on (its cache key)."""
        return {
            k: v
            for k, v in asdict(self).items()
            if k == "seed" or k == "hidden" or k.startswith("fk_")
        }


def finger_joints(kinematics: RobotKinematics) -> tuple[np.ndarray, ...]:
    """Per finger (thumb first), the indices into q of the joints from the palm body to its tip."""
    model, index = kinematics.model, kinematics.index
    column = {int(adr): i for i, adr in enumerate(index.qpos_adr)}
    palm_body = model.site_bodyid[index.palm_site]
    chains = []
    for site in index.keypoint_sites[: kinematics.spec.num_fingers]:
        body, joints = model.site_bodyid[site], []
        while body != palm_body:
            if body == 0:
                raise ValueError(
                    f"fingertip site {model.site(site).name} is not below the palm body"
                )
            start, count = model.body_jntadr[body], model.body_jntnum[body]
            joints = [
                column[int(model.jnt_qposadr[j])] for j in range(start, start + count)
            ] + joints
            body = model.body_parentid[body]
        chains.append(np.array(joints, dtype=int))
    return tuple(chains)


def home_q(kinematics: RobotKinematics) -> np.ndarray:
    """The home joint angles (arm, then the open hand; zeros where the spec gives none)."""
    spec, index = kinematics.spec, kinematics.index
    hand_count = index.num_joints - index.num_arm
    hand = np.zeros(hand_count) if spec.home_hand is None else np.asarray(spec.home_hand, float)
    return np.clip(
        np.concatenate([np.asarray(spec.home_arm, float), hand]), index.lower, index.upper
    )


def human_fingertips(keypoints: np.ndarray, spec: EmbodimentSpec, scale: float = 1.0) -> np.ndarray:
    """x_f = s R_hᵀ (k_tip(f) − c(k)): (..., F, 3) human fingertips in the human palm frame."""
    kp = np.asarray(keypoints, float)
    _, rotation = wrist_frame(kp)
    tips = kp[..., [f.human_tip for f in spec.fingers], :] - palm_center(kp)[..., None, :]
    return scale * np.einsum("...ji,...fj->...fi", rotation, tips)


def human_scale(spec: EmbodimentSpec, config: GeoRTConfig) -> float:
    """s: the embodiment's α with ``config.alpha_scaled``, else 1 (GeoRT's)."""
    return spec.alpha if config.alpha_scaled else 1.0


def robot_fingertips(kinematics: RobotKinematics, q: np.ndarray) -> np.ndarray:
    """y_f = R_pᵀ (p_tip(f)(q) − p_p): (N, F, 3) robot fingertips in the palm-correspondence
    frame (the palm site composed with the calibration C = (t, R_c)).

    Uses its own MjData, so ``kinematics.data`` is left untouched.
    """
    model, index = kinematics.model, kinematics.index
    data = mujoco.MjData(model)
    tips_sites = index.keypoint_sites[: kinematics.spec.num_fingers]
    offset, turn = (
        np.asarray(kinematics.correspondence.position),
        kinematics.correspondence.rotation,
    )
    q = np.atleast_2d(q)
    out = np.empty((len(q), len(tips_sites), 3))
    for n, row in enumerate(q):
        data.qpos[index.qpos_adr] = row
        mujoco.mj_kinematics(model, data)
        site = data.site_xmat[index.palm_site].reshape(3, 3)
        origin = data.site_xpos[index.palm_site] + site @ offset
        out[n] = (data.site_xpos[tips_sites] - origin) @ (site @ turn)
    return out


def voxel_downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    """One point (the first) per occupied voxel of edge ``voxel``; (P, 3) → (P', 3)."""
    _, first = np.unique(np.floor(points / voxel).astype(np.int64), axis=0, return_index=True)
    return points[np.sort(first)]


def data_digest(human_keypoints: np.ndarray) -> str:
    """SHA-256 of the training keypoints (shape and float64 values)."""
    kp = np.ascontiguousarray(human_keypoints, dtype=np.float64)
    return hashlib.sha256(repr(kp.shape).encode() + kp.tobytes()).hexdigest()


_finger_pool: ThreadPoolExecutor | None = None
"""Threads that run the fingers' GEMMs side by side while :func:`finger_threads` is active."""


@contextmanager
def finger_threads(count: int) -> Iterator[None]:
    """Runs each finger's GEMMs (forward and backward) on one of ``count`` threads meanwhile.

    Every GEMM still runs whole on one thread, as it would alone, so the numbers do not depend
    on ``count``; torch ops release the GIL, so the fingers' products overlap on the cores.
    """
    global _finger_pool
    if count < 1:
        raise ValueError(f"finger threads must be >= 1, got {count}")
    previous, pool = _finger_pool, ThreadPoolExecutor(count) if count > 1 else None
    _finger_pool = pool
    try:
        yield
    finally:
        _finger_pool = previous
        if pool is not None:
            pool.shutdown()


def _each_finger(work: Callable[[int], Any], fingers: int) -> list[Any]:
    """``work(f)`` for every finger, outside autograd (grad mode is per thread)."""

    def untracked(f: int) -> Any:
        with torch.no_grad():
            return work(f)

    pool = _finger_pool
    return (
        list(pool.map(untracked, range(fingers)))
        if pool
        else [untracked(f) for f in range(fingers)]
    )


class _FingerAffine(torch.autograd.Function):
    """y[:, f] = x[:, f] W_f + b_f, each finger one GEMM; the backward's per-finger products
    (∂b_f = Σ_rows g_f, ∂x_f = g_f W_fᵀ, ∂W_f = x_fᵀ g_f) give the bits of autograd's for the
    batched GEMM on finger-major rows."""

    @staticmethod
    def forward(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
        # a batch of one per finger: the batched GEMM's bits at training sizes (``addmm``
        # rounds otherwise for one row of 3 inputs)
        def affine(f: int) -> torch.Tensor:
            return torch.baddbmm(bias[f : f + 1], x[None, :, f], weight[f : f + 1])[0]

        return torch.stack(_each_finger(affine, x.shape[1]), dim=1)

    @staticmethod
    def setup_context(ctx: Any, inputs: tuple[torch.Tensor, ...], output: torch.Tensor) -> None:
        ctx.save_for_backward(*inputs[:2])

    @staticmethod
    def backward(ctx: Any, grad: torch.Tensor) -> tuple[torch.Tensor | None, ...]:
        x, weight = ctx.saved_tensors
        want_x, want_weight, want_bias = ctx.needs_input_grad
        fingers = weight.shape[0]
        g, rows = grad.unbind(1), x.unbind(1)

        def finger_grads(f: int) -> tuple[torch.Tensor | None, ...]:
            return (
                g[f].mm(weight[f].t()) if want_x else None,
                rows[f].t().mm(g[f]) if want_weight else None,
                g[f].sum(0, keepdim=True) if want_bias else None,
            )

        per_finger = list(zip(*_each_finger(finger_grads, fingers), strict=True))
        grad_x, grad_weight, grad_bias = (
            torch.stack(grads, dim=dim) if grads[0] is not None else None
            for grads, dim in zip(per_finger, (1, 0, 0), strict=True)
        )
        return grad_x, grad_weight, grad_bias


class FingerLinear(nn.Module):
    """F independent affine maps y_f = W_f x_f + b_f on rows (B, F, d_in) → (B, F, d_out).

    Under autograd (training), one GEMM per finger on the strided (B, d_in) slice, stacked
    batch-major, so the batch norms that follow see their (B, F·H) layout without a transposed
    copy; under :func:`finger_threads` the fingers' GEMMs run on several threads. At training
    sizes that gives the bits of one batched GEMM on finger-major rows (tested), but not at
    every small row count (MKL's batched kernel rounds a few rows by the batch's shape), so
    outside autograd (a retargeter's steps) the map runs the batched GEMM itself, as every
    GeoRT number was computed.
    """

    def __init__(self, fingers: int, d_in: int, d_out: int):
        super().__init__()
        bound = 1.0 / math.sqrt(d_in)  # nn.Linear's default initialisation
        self.weight = nn.Parameter(torch.empty(fingers, d_in, d_out).uniform_(-bound, bound))
        self.bias = nn.Parameter(torch.empty(fingers, 1, d_out).uniform_(-bound, bound))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if torch.is_grad_enabled():
            return _FingerAffine.apply(x, self.weight, self.bias)
        return torch.baddbmm(self.bias, x.transpose(0, 1), self.weight).transpose(0, 1)


class FingerBatchNorm(nn.BatchNorm1d):
    """Batch norm of rows (B, F, H), one set of statistics per finger and channel."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        rows, fingers, hidden = x.shape
        return super().forward(x.reshape(rows, fingers * hidden)).reshape(rows, fingers, hidden)


class FingerMLP(nn.Sequential):
    """GeoRT's per-finger MLP, F at once: (B, F, d_in) → (B, F, d_out).

    Linear→LeakyReLU→BN→Linear→LeakyReLU→BN→Linear(→Tanh).
    """

    def __init__(self, fingers: int, d_in: int, d_out: int, hidden: int, *, squash: bool):
        layers: list[nn.Module] = [
            FingerLinear(fingers, d_in, hidden),
            nn.LeakyReLU(inplace=True),
            FingerBatchNorm(fingers * hidden),
            FingerLinear(fingers, hidden, hidden),
            nn.LeakyReLU(inplace=True),
            FingerBatchNorm(fingers * hidden),
            FingerLinear(fingers, hidden, d_out),
        ]
        super().__init__(*layers, *([nn.Tanh()] if squash else []))


class GeoRTModel(nn.Module):
    """The trained map: per-finger IK nets and the frozen neural FK they were trained through.

    Args:
        embodiment: Name of the embodiment it was trained for.
        joints: Per finger, the indices into q of its joints (:func:`finger_joints`).
        lower, upper: (n,) joint limits of the whole robot.
        hidden: Hidden width of the nets.

    Buffers ``lo``, ``hi`` (F, J) hold each finger's limits (padding: −1, 1), ``mask`` (F, J)
    marks the real joints, and ``fk_mean``, ``fk_scale`` (F, 3) standardise the FK outputs.
    """

    def __init__(
        self,
        *,
        embodiment: str,
        joints: tuple[np.ndarray, ...],
        lower: np.ndarray,
        upper: np.ndarray,
        hidden: int,
    ):
        super().__init__()
        self.embodiment = embodiment
        self.joints = tuple(np.asarray(j, dtype=int) for j in joints)
        self.hidden = hidden
        fingers, width = len(joints), max(len(j) for j in joints)
        lo, hi, mask = (
            -torch.ones(fingers, width),
            torch.ones(fingers, width),
            torch.zeros(fingers, width),
        )
        for f, cols in enumerate(self.joints):
            lo[f, : len(cols)] = torch.as_tensor(lower[cols], dtype=torch.float32)
            hi[f, : len(cols)] = torch.as_tensor(upper[cols], dtype=torch.float32)
            mask[f, : len(cols)] = 1.0
        self.register_buffer("lo", lo)
        self.register_buffer("hi", hi)
        self.register_buffer("mask", mask)
        self.register_buffer("fk_mean", torch.zeros(fingers, 3))
        self.register_buffer("fk_scale", torch.ones(fingers, 3))
        self.fk = FingerMLP(fingers, width, 3, hidden, squash=False)
        self.ik = FingerMLP(fingers, 3, width, hidden, squash=True)

    @property
    def num_fingers(self) -> int:
        return len(self.joints)

    def normalise(self, q: torch.Tensor) -> torch.Tensor:
        """q̂ = 2(q − lo)/(hi − lo) − 1, padding at 0; (B, F, J)."""
        return (2.0 * (q - self.lo) / (self.hi - self.lo) - 1.0) * self.mask

    def unnormalise(self, q_hat: torch.Tensor) -> torch.Tensor:
        """q = lo + (q̂ + 1)(hi − lo)/2; (B, F, J)."""
        return self.lo + 0.5 * (q_hat + 1.0) * (self.hi - self.lo)

    def forward_kinematics(self, q_hat: torch.Tensor) -> torch.Tensor:
        """Neural FK: normalised joints (B, F, J) → fingertips in the palm frame (B, F, 3), metres."""
        return self.fk(q_hat * self.mask) * self.fk_scale + self.fk_mean

    def inverse_kinematics(self, tips: torch.Tensor) -> torch.Tensor:
        """IK nets: human fingertips in the palm frame (B, F, 3) → normalised joints (B, F, J)."""
        return self.ik(tips) * self.mask

    @torch.no_grad()
    def finger_q(self, tips: np.ndarray) -> np.ndarray:
        """Joint angles (B, F, J) for human fingertips (B, F, 3), in eval mode (padding: 0)."""
        was_training = self.training
        self.eval()
        q = self.unnormalise(self.inverse_kinematics(torch.as_tensor(tips, dtype=torch.float32)))
        self.train(was_training)
        return (q * self.mask).numpy().astype(float)

    def metadata(self) -> dict[str, Any]:
        """What :meth:`load` needs besides the state dict."""
        return {
            "embodiment": self.embodiment,
            "joints": [j.tolist() for j in self.joints],
            "hidden": self.hidden,
        }

    def save(self, path: Path) -> None:
        """Writes the state dict and metadata to ``path`` (atomically)."""
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        blob = {"metadata": self.metadata(), "state": self.state_dict()}
        torch.save({**blob, "fingerprint": code_fingerprint()}, tmp)  # provenance, not a key
        tmp.replace(path)

    @classmethod
    def load(cls, path: Path, kinematics: RobotKinematics) -> GeoRTModel:
        """A model saved by :meth:`save`, for the robot of ``kinematics``, in eval mode."""
        blob = torch.load(path, weights_only=True)
        meta = blob["metadata"]
        model = cls(
            embodiment=meta["embodiment"],
            joints=tuple(np.array(j, dtype=int) for j in meta["joints"]),
            lower=kinematics.index.lower,
            upper=kinematics.index.upper,
            hidden=meta["hidden"],
        )
        model.load_state_dict(blob["state"])
        return model.eval()


def _cache_key(kinematics: RobotKinematics, fields: dict[str, Any], digest: str) -> str:
    index = kinematics.index
    return content_key(
        {
            "version": CACHE_VERSION,
            "embodiment": kinematics.spec.name,
            # the keypoint sites, palm site and scale the map is trained on, and the
            # correspondence frame its robot side is expressed in
            "spec": repr(kinematics.spec),
            "calibration": kinematics.correspondence.key(),
            "joints": list(index.joint_names),
            "lower": np.round(index.lower, 9).tolist(),
            "upper": np.round(index.upper, 9).tolist(),
            "config": fields,
            "data": digest,
        }
    )


def model_path(
    kinematics: RobotKinematics, human_keypoints: np.ndarray, config: GeoRTConfig
) -> Path:
    """``cache_dir()/geort/<embodiment>/<16 hex of sha256(config, robot, data digest)>.pt``."""
    key = _cache_key(kinematics, asdict(config), data_digest(human_keypoints))
    return cache_dir() / "geort" / kinematics.spec.name / f"{key}.pt"


def fk_path(kinematics: RobotKinematics, config: GeoRTConfig) -> Path:
    """Cache of the neural FK alone (it does not depend on the human data)."""
    key = _cache_key(kinematics, config.fk_fields(), "")
    return cache_dir() / "geort" / kinematics.spec.name / f"fk-{key}.pt"


def sample_fk_dataset(
    kinematics: RobotKinematics, model: GeoRTModel, count: int, rng: np.random.Generator
) -> tuple[torch.Tensor, torch.Tensor]:
    """``count`` uniform joint samples: normalised joints (N, F, J) and MuJoCo fingertips (N, F, 3)."""
    index = kinematics.index
    q = np.tile(home_q(kinematics), (count, 1))
    for cols in model.joints:
        q[:, cols] = rng.uniform(index.lower[cols], index.upper[cols], size=(count, len(cols)))
    tips = robot_fingertips(kinematics, q)
    width = model.mask.shape[1]
    per_finger = np.zeros((count, model.num_fingers, width))
    for f, cols in enumerate(model.joints):
        per_finger[:, f, : len(cols)] = q[:, cols]
    q_hat = model.normalise(torch.as_tensor(per_finger, dtype=torch.float32))
    return q_hat, torch.as_tensor(tips, dtype=torch.float32)


def _train_fk(
    model: GeoRTModel, q_hat: torch.Tensor, tips: torch.Tensor, config: GeoRTConfig, progress: bool
) -> None:
    """Fits the neural FK by MSE on standardised fingertips (Adam, cosine-decayed rate); freezes it."""
    model.fk_mean.copy_(tips.mean(0))
    model.fk_scale.copy_(tips.std(0).clamp_min(1e-4))
    target = (tips - model.fk_mean) / model.fk_scale
    steps_per_epoch = len(q_hat) // config.fk_batch_size
    optimiser = torch.optim.Adam(model.fk.parameters(), lr=config.fk_lr)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(
        optimiser, config.fk_epochs * steps_per_epoch
    )
    model.fk.train()
    bar = tqdm(range(config.fk_epochs), desc=f"GeoRT FK {model.embodiment}", disable=not progress)
    for _ in bar:
        order = torch.randperm(len(q_hat))
        for step in range(steps_per_epoch):
            rows = order[step * config.fk_batch_size : (step + 1) * config.fk_batch_size]
            loss = nn.functional.mse_loss(model.fk(q_hat[rows] * model.mask), target[rows])
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            schedule.step()
        bar.set_postfix(mse=f"{loss.item():.2e}")
    model.fk.eval().requires_grad_(False)


def fingertip_clouds(tips: np.ndarray, config: GeoRTConfig, rng: np.random.Generator) -> np.ndarray:
    """Per finger, voxel-downsampled and resampled human fingertips: (cloud_size, F, 3).

    Fingers are resampled independently, so a row mixes frames (as in GeoRT).
    """
    clouds = []
    for f in range(tips.shape[1]):
        points = voxel_downsample(tips[:, f], config.voxel_size)
        clouds.append(points[rng.integers(0, len(points), config.cloud_size)])
    return np.stack(clouds, axis=1)


def _pairs(fingers: int) -> tuple[torch.Tensor, torch.Tensor]:
    first, second = np.triu_indices(fingers, k=1)
    return torch.as_tensor(first), torch.as_tensor(second)


def _unit(shape: tuple[int, ...]) -> torch.Tensor:
    return nn.functional.normalize(torch.randn(shape), dim=-1)


def _nearest(queries: np.ndarray, points: np.ndarray) -> torch.Tensor:
    """Index of the nearest of ``points`` (P, 3) to each of ``queries`` (Q, 3), by KD-tree."""
    return torch.as_tensor(cKDTree(points).query(queries)[1])


def chamfer(points: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """Σ_f of the squared-distance chamfer between ``points`` (B, F, 3) and ``targets`` (T, F, 3).

    ``mean_b min_t ‖a_b − t‖² + mean_t min_b ‖a_b − t‖²`` per finger. The nearest neighbours are
    found outside autograd (KD-trees, several times faster than the (F, B, T) distance matrix
    on a CPU) and the loss is evaluated on those pairs, which gives the same value and gradient.
    """
    a, b = points.detach().numpy(), targets.numpy()
    total = points.new_zeros(())
    for f in range(points.shape[1]):
        to_target = _nearest(a[:, f], b[:, f])
        to_point = _nearest(b[:, f], a[:, f])
        total = total + (points[:, f] - targets[to_target, f]).square().sum(-1).mean()
        total = total + (points[to_point, f] - targets[:, f]).square().sum(-1).mean()
    return total


def geort_losses(
    model: GeoRTModel,
    x: torch.Tensor,
    pinch_rows: torch.Tensor,
    collision_rows: torch.Tensor,
    targets: torch.Tensor,
    config: GeoRTConfig,
) -> dict[str, torch.Tensor]:
    """The five GeoRT terms (module docstring) for one step; rows are human fingertips (·, F, 3)."""
    rows = x.shape[0]
    low, span = config.direction_step
    delta = _unit(x.shape) * (low + span * torch.rand(rows, 1, 1))
    eps = _unit(x.shape) * config.curvature_step
    inputs = torch.cat([x, x + delta, x + eps, x - eps, pinch_rows, collision_rows])
    y = model.forward_kinematics(model.inverse_kinematics(inputs))
    y0, y_delta, y_plus, y_minus = y[: 4 * rows].split(rows)
    y_pinch, y_collide = y[4 * rows :].split([len(pinch_rows), len(collision_rows)])
    cosine = nn.functional.cosine_similarity(delta, y_delta - y0, dim=-1, eps=1e-8)
    first, second = _pairs(model.num_fingers)

    def pair_distances(points: torch.Tensor) -> torch.Tensor:
        return (points[:, first] - points[:, second]).norm(dim=-1)

    pinch_mask = (pair_distances(pinch_rows) < config.pinch_distance).float()
    pinch_sq = (y_pinch[:, first] - y_pinch[:, second]).square().sum(-1)
    apart = (pair_distances(collision_rows) > config.collision_clearance).float()
    closeness = (config.collision_distance - pair_distances(y_collide)).clamp_min(0.0)
    return {
        "direction": -cosine.mean(),
        "chamfer": chamfer(y0, targets),
        "curvature": (y_plus + y_minus - 2.0 * y0).square().mean(),
        "pinch": ((pinch_mask * pinch_sq).sum(0) / (pinch_mask.sum(0) + 1e-7)).sum(),
        "collision": (apart * closeness.square()).mean(0).sum()
        if len(collision_rows)
        else y.new_zeros(()),
        "anchor": (y0 - x).square().sum(-1).mean(0).sum(),
    }


def _train_ik(
    model: GeoRTModel,
    human_tips: np.ndarray,
    robot_tips: torch.Tensor,
    config: GeoRTConfig,
    rng: np.random.Generator,
    progress: bool,
) -> None:
    """Trains the IK nets through the frozen FK with AdamW on the weighted GeoRT loss."""
    clouds = torch.as_tensor(fingertip_clouds(human_tips, config, rng), dtype=torch.float32)
    frames = torch.as_tensor(human_tips, dtype=torch.float32)
    first, second = _pairs(model.num_fingers)
    pinching = (frames[:, first] - frames[:, second]).norm(dim=-1).lt(config.pinch_distance).any(1)
    pinch_frames = frames[pinching]
    weights = {
        "direction": config.direction_weight,
        "chamfer": config.chamfer_weight,
        "curvature": config.curvature_weight,
        "pinch": config.pinch_weight if len(pinch_frames) else 0.0,
        "collision": config.collision_weight,
        "anchor": config.anchor_weight,
    }
    pair_rows = config.pair_batch_size
    optimiser = torch.optim.AdamW(
        model.ik.parameters(), lr=config.lr, weight_decay=config.weight_decay
    )
    fingers = torch.arange(model.num_fingers)
    steps_per_epoch = config.cloud_size // config.batch_size
    model.ik.train()
    bar = tqdm(range(config.epochs), desc=f"GeoRT IK {model.embodiment}", disable=not progress)
    for _ in bar:
        order = torch.argsort(torch.rand(config.cloud_size, model.num_fingers), dim=0)
        for step in range(steps_per_epoch):
            rows = order[step * config.batch_size : (step + 1) * config.batch_size]
            x = clouds[rows, fingers]
            samples = torch.randint(0, len(robot_tips), (config.batch_size,))
            pinch_rows = (
                pinch_frames[torch.randint(0, len(pinch_frames), (pair_rows,))]
                if weights["pinch"]
                else frames[:0]
            )
            collision_rows = (
                frames[torch.randint(0, len(frames), (pair_rows,))]
                if weights["collision"]
                else frames[:0]
            )
            terms = geort_losses(model, x, pinch_rows, collision_rows, robot_tips[samples], config)
            loss = sum(weights[name] * value for name, value in terms.items())
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
        bar.set_postfix(
            loss=f"{loss.item():.4f}", **{k: f"{v.item():.2e}" for k, v in terms.items()}
        )
    model.eval()


def _new_model(kinematics: RobotKinematics, config: GeoRTConfig) -> GeoRTModel:
    return GeoRTModel(
        embodiment=kinematics.spec.name,
        joints=finger_joints(kinematics),
        lower=kinematics.index.lower,
        upper=kinematics.index.upper,
        hidden=config.hidden,
    )


def _fk_stage(
    kinematics: RobotKinematics, config: GeoRTConfig, progress: bool
) -> tuple[GeoRTModel, torch.Tensor]:
    """A new model with its neural FK (from its cache, or fitted and cached now), and the
    MuJoCo fingertips (N, F, 3) of the FK samples (the chamfer's robot targets)."""
    torch.manual_seed(config.seed)
    model = _new_model(kinematics, config)
    rng = np.random.default_rng([config.seed, 0])
    q_hat, robot_tips = sample_fk_dataset(kinematics, model, config.fk_samples, rng)
    cached_fk = fk_path(kinematics, config)
    with file_lock(cached_fk.with_suffix(".lock")):
        if cached_fk.is_file():
            fk = GeoRTModel.load(cached_fk, kinematics)
            model.fk.load_state_dict(fk.fk.state_dict())
            model.fk_mean.copy_(fk.fk_mean)
            model.fk_scale.copy_(fk.fk_scale)
            model.fk.eval().requires_grad_(False)
        else:
            _train_fk(model, q_hat, robot_tips, config, progress)
            model.save(cached_fk)  # the whole model; only its FK is read back
    return model, robot_tips


def _fit(
    kinematics: RobotKinematics, human_keypoints: np.ndarray, config: GeoRTConfig, progress: bool
) -> GeoRTModel:
    """Neural FK (from its cache or fitted now), then the IK nets; each stage seeded on its own."""
    model, robot_tips = _fk_stage(kinematics, config, progress)
    torch.manual_seed(config.seed + 1)  # the IK stage draws the same numbers, FK cached or not
    rng = np.random.default_rng([config.seed, 1])
    scale = human_scale(kinematics.spec, config)
    tips = human_fingertips(human_keypoints, kinematics.spec, scale)
    # the human pair thresholds are human distances: scale them with the fingertips
    ik_config = replace(
        config,
        pinch_distance=config.pinch_distance * scale,
        collision_clearance=config.collision_clearance * scale,
    )
    _train_ik(model, tips, robot_tips, ik_config, rng, progress)
    return model


@contextmanager
def _training_process(threads: int, finger_workers: int | None) -> Iterator[None]:
    """The state a training runs in: its own torch RNG stream (the caller's is left as it
    was), ``threads`` intra-op threads, the fingers' GEMMs on ``finger_workers`` threads (None:
    up to 2, the CPUs there are) and freed memory kept; all restored afterwards."""
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    workers = min(2, os.cpu_count() or 1) if finger_workers is None else finger_workers
    try:
        with torch.random.fork_rng(), freed_memory_kept(), finger_threads(workers):
            yield
    finally:
        torch.set_num_threads(previous)


def prepare_fk(
    kinematics: RobotKinematics,
    config: GeoRTConfig | None = None,
    *,
    progress: bool = True,
    threads: int = 1,
    finger_workers: int | None = None,
) -> None:
    """Fits and caches the neural FK alone, as :func:`train_geort` would (the same bits).

    The FK depends on the robot, not on human data, so it can be fitted while the data are
    still being made; :func:`train_geort` then loads it and starts at its IK stage.
    """
    with _training_process(threads, finger_workers):
        _fk_stage(kinematics, config or GeoRTConfig(), progress)


@contextmanager
def freed_memory_kept(threshold: int = 1 << 30) -> Iterator[None]:
    """Keeps freed blocks up to ``threshold`` bytes in the process heap while the block runs.

    glibc hands a freed block over its mmap threshold, and the heap's free top over its trim
    threshold, back to the kernel (both 128 KiB at start). A GeoRT step allocates and frees
    activations of several MB each, so every step page-faulted them in again (about 9.5 M
    minor faults and 37 s of system time in one LEAP training). Raising both thresholds keeps
    the pages for reuse; afterwards both are set back to 128 KiB (glibc's start values; its
    own later raising of the mmap threshold stays off) and the heap is trimmed. Numbers are
    unchanged (it only moves where memory comes from). A no-op without glibc.
    """
    name = ctypes.util.find_library("c")
    libc = ctypes.CDLL(name) if name else None
    if libc is None or not hasattr(libc, "mallopt") or not hasattr(libc, "malloc_trim"):
        yield
        return
    trim, mmap = -1, -3  # M_TRIM_THRESHOLD, M_MMAP_THRESHOLD (malloc.h)
    libc.mallopt(mmap, min(threshold, 1 << 25))  # 32 MiB: its documented limit on 64 bits
    libc.mallopt(trim, threshold)
    try:
        yield
    finally:
        libc.mallopt(mmap, 128 << 10)
        libc.mallopt(trim, 128 << 10)
        libc.malloc_trim(0)


def train_geort(
    kinematics: RobotKinematics,
    human_keypoints: np.ndarray,
    config: GeoRTConfig | None = None,
    *,
    progress: bool = True,
    threads: int = 1,
    finger_workers: int | None = None,
) -> GeoRTModel:
    """The GeoRT map for this embodiment and training data, from the cache or trained now.

    The neural FK is cached on its own (``fk-<key>.pt``, reused across human data sets) and the
    full model at :func:`model_path`. Training is deterministic per ``config.seed`` and thread
    count: it runs under :func:`torch.random.fork_rng` (the caller's global torch RNG is left as
    it was) on ``threads`` intra-op threads (restored afterwards). One thread is the default:
    the 128-wide nets gain little from more, and on a busy 2-core machine two threads ran the
    whole training 3x slower than one. The fingers' GEMMs run side by side on
    ``finger_workers`` threads (:func:`finger_threads`), which changes no number.

    Args:
        kinematics: The embodiment.
        human_keypoints: (M, 21, 3) human hand keypoints (any frame: only the palm-frame
            fingertips are used), e.g. every frame of the ``train`` split's demonstrations.
        config: Training settings.
        progress: Show tqdm bars with the losses.
        threads: torch intra-op threads while training.
        finger_workers: Threads for the fingers' GEMMs (None: up to 2, the CPUs there are).

    Returns:
        The trained model, in eval mode.
    """
    config = config or GeoRTConfig()
    human_keypoints = np.asarray(human_keypoints, float)
    if (
        human_keypoints.ndim != 3
        or human_keypoints.shape[1:] != (21, 3)
        or len(human_keypoints) == 0
    ):
        raise ValueError(
            f"human_keypoints must have shape (M, 21, 3), M >= 1, got {human_keypoints.shape}"
        )
    path = model_path(kinematics, human_keypoints, config)
    with file_lock(path.with_suffix(".lock")):  # parallel cells train it once
        if path.is_file():
            return GeoRTModel.load(path, kinematics)
        with _training_process(threads, finger_workers):
            model = _fit(kinematics, human_keypoints, config, progress)
        model.save(path)
    return model
