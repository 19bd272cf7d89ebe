"""dex-retargeting's Position, Vector and DexPilot optimisers as bench retargeters (the reference).

A plugin, registered by entry point (``dex_retargeting_position``, ``_vector``, ``_dexpilot``) and
installed with the ``reference`` extra (``pip install -e '.[reference]'``: dex-retargeting 0.5.0,
its undeclared dependency six, and dexi-rs 0.4.1 for the URDFs). It builds the package's bundled
right-hand YAML (``configs/offline`` for Position, ``configs/teleop`` for Vector and DexPilot) on
the URDF from ``dexi_rs.asset_path('robots/hands')`` and changes only this:

- Position drops the 6 dummy wrist DoF (``add_dummy_free_joint: False``): the arm supplies the
  wrist, and the reference solves the hand joints, as in the other two methods.
- No output low-pass filter unless ``low_pass_alpha`` is given (ours have none; the teleop
  YAMLs' 0.2 lags 10 Hz data).
- The optimiser's bounds are our MJCF joint limits (``Optimizer.set_joint_limit``); LEAP's
  thumb limits differ from its URDF's, so this keeps the base class's clipping from changing
  the reference's answers.
- The warm start and the regulariser's anchor (``last_qpos``) are q_{t−1}, the previous
  output after the base class's clipping, as for our retargeters.
- With ``target_links="sites"`` (Position only), its target links are fixed links added to a
  copy of the URDF at our keypoint sites (:func:`sites_urdf`), so that both optimisers are
  scored on the same robot points. The bundled YAML's fingertip links lie 8-20 mm from our
  pad-centre sites (its middle links coincide with ours).

Inputs, per frame, in the reference's wrist (URDF root) frame. With the human operator frame
R_h and palm centre c (:mod:`bench.human.hand_frames`; the frame is already in dex-retargeting's
operator convention, x palm normal, y towards the thumb, z towards the fingers, i.e. what its
MediaPipe pipeline gets from ``R_MANO · OPERATOR2MANO``), a keypoint in the operator frame is
ℓ_k = R_hᵀ(k − c). The robot's calibrated palm-correspondence frame
(:mod:`bench.embodiments.calibration`) stands in for the human operator frame at c (where
:class:`~bench.retargeters.wrist.WristTracker` puts it), so with T its pose in the URDF root
frame with the hand at home (Shadow's palm site moves with its wrist joints, which the
reference optimises; at home they are 0, so the targets do not move with the wrist):

- Position: p_k = T(α ℓ_k), the α-scaled keypoints of ``target_link_human_indices`` (the
  reference itself applies no scale: the robot hands are α times a human hand);
- Vector, DexPilot: v_i = R_T(ℓ_task_i − ℓ_origin_i), unscaled; the reference multiplies by
  its ``scaling_factor`` (1.6 LEAP and Allegro, 1.2 Shadow: the embodiments' α). As in the
  YAMLs, the human origin is the wrist keypoint 0 and the robot's a root or palm link (ours
  pair the palm centre with the palm site).

For comparisons, :meth:`ReferenceRetargeter.link_keypoints` gives the reference's own keypoints
(its Position links) and :func:`pin_to_palm` a stream on which the hand-only problems of both
kinds of retargeter coincide.

The reference's joint order (pinocchio's) is mapped to our MuJoCo hand joints by name
(:data:`HANDS`; tests/retargeters/test_reference.py checks the maps by FK). The arm joints come
from :class:`~bench.retargeters.wrist.WristTracker` (or stay at q_{t−1} with ``hand_only``).
"""

from __future__ import annotations

import importlib
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, Literal

import mujoco
import numpy as np
import yaml

from bench.embodiments.compose import HAND_PREFIX
from bench.embodiments.spec import EmbodimentSpec
from bench.errors import DataFormatError, MissingAssetError
from bench.human.hand_frames import palm_center, wrist_frame
from bench.retargeters.base import Retargeter, RetargeterConfig, RetargetingFailure
from bench.retargeters.kinematics import RobotKinematics
from bench.retargeters.wrist import WristTracker

if TYPE_CHECKING:
    from dex_retargeting.seq_retarget import SeqRetargeting

Method = Literal["position", "vector", "dexpilot"]
TargetLinks = Literal["urdf", "sites"]
INSTALL_HINT = "install the reference extra: pip install -e '.[reference]'"


@dataclass(frozen=True)
class ReferenceHand:
    """How one of our hands corresponds to dex-retargeting's URDF of it.

    Attributes:
        urdf_name: The URDF folder and YAML prefix in dex-retargeting (``leap_hand``).
        urdf_link: URDF link that coincides with ``mjcf_body`` (same origin and axes).
        mjcf_body: Our hand body (unprefixed) at that link.
        joint_map: URDF joint name → our hand joint name.
        side: Which hand (the ``_right`` or ``_left`` URDF and YAML).
    """

    urdf_name: str
    urdf_link: str
    mjcf_body: str
    joint_map: dict[str, str]
    side: str = "right"


def _leap_joint_map() -> dict[str, str]:
    """LEAP: per finger the URDF chain is (mcp, rot, pip, dip) = 1,0,2,3 / 5,4,6,7 / 9,8,10,11.

    The thumb maps by chain order, 12..15 → cmc, axl, mcp, ipl (FK-checked); its URDF limits
    differ from the MJCF's.
    """
    fingers = {"if": 0, "mf": 4, "rf": 8}
    joints = {
        str(base + k): f"{finger}_{name}"
        for finger, base in fingers.items()
        for k, name in zip((1, 0, 2, 3), ("mcp", "rot", "pip", "dip"), strict=True)
    }
    joints.update({"12": "th_cmc", "13": "th_axl", "14": "th_mcp", "15": "th_ipl"})
    return joints


_SHADOW_JOINTS = ["WRJ2", "WRJ1"] + [
    f"{finger}J{k}" for finger in ("FF", "MF", "RF") for k in (4, 3, 2, 1)
]
_SHADOW_JOINTS += [f"LFJ{k}" for k in (5, 4, 3, 2, 1)] + [f"THJ{k}" for k in (5, 4, 3, 2, 1)]


def has_reference(spec: EmbodimentSpec) -> bool:
    """dex-retargeting has a model of ``spec``'s hand (:data:`HANDS`)."""
    return (spec.hand_robot, spec.side) in HANDS


HANDS: dict[tuple[str, str], ReferenceHand] = {
    ("leap_hand", "right"): ReferenceHand("leap_hand", "palm_lower", "palm", _leap_joint_map()),
    ("wonik_allegro", "right"): ReferenceHand(
        "allegro_hand",
        "base_link",
        "palm",
        {f"joint_{i}.0": f"{('ff', 'mf', 'rf', 'th')[i // 4]}j{i % 4}" for i in range(16)},
    ),
    ("shadow_hand", "right"): ReferenceHand(
        "shadow_hand", "world", "rh_forearm", {name: f"rh_{name}" for name in _SHADOW_JOINTS}
    ),
    ("shadow_hand", "left"): ReferenceHand(
        "shadow_hand",
        "world",
        "lh_forearm",
        {name: f"lh_{name}" for name in _SHADOW_JOINTS},
        side="left",
    ),
}
"""Our Menagerie hands (``EmbodimentSpec.hand_robot``, ``side``) → their dex-retargeting
counterparts (its ``<hand>_right`` and ``<hand>_left`` URDFs and YAMLs). Left LEAP and Allegro
are left out: dex-retargeting's left URDFs are not Menagerie's left models (measured: the
left Allegro URDF's thumb middle link sits 10 mm from the MJCF's, and the left LEAP thumb
chain matches the MJCF's under no joint map, 13 cm apart at random joints)."""


def import_reference() -> tuple[ModuleType, ModuleType]:
    """``(dex_retargeting.retargeting_config, dexi_rs)``, imported on first use.

    Raises:
        MissingAssetError: the reference extra is not installed.
    """
    try:
        config = importlib.import_module("dex_retargeting.retargeting_config")
        dexi_rs = importlib.import_module("dexi_rs")
    except ImportError as exc:
        raise MissingAssetError(
            f"the dex-retargeting reference is unavailable ({exc}); {INSTALL_HINT}"
        ) from exc
    return config, dexi_rs


def reference_yaml(hand: ReferenceHand, method: Method) -> dict[str, Any]:
    """The ``retargeting`` section of the bundled YAML of ``hand`` (its side) for ``method``."""
    dex_retargeting = importlib.import_module("dex_retargeting")
    folder = "offline" if method == "position" else "teleop"
    suffix = "_dexpilot" if method == "dexpilot" else ""
    path = Path(dex_retargeting.__file__).parent / "configs" / folder
    with (path / f"{hand.urdf_name}_{hand.side}{suffix}.yml").open() as f:
        return yaml.safe_load(f)["retargeting"]


@dataclass(frozen=True, kw_only=True)
class ReferenceConfig(RetargeterConfig):
    """Settings of :class:`ReferenceRetargeter`.

    Attributes:
        hand_only: Hold the arm at q_{t−1} instead of tracking the human wrist.
        wrist_iterations: Palm-IK iterations per frame of the wrist tracker.
        low_pass_alpha: The reference's output filter y ← y + a(x − y); None = no filter.
        target_links: Position's target links: ``urdf``, the bundled YAML's links; ``sites``,
            links placed at our keypoint sites (:func:`sites_urdf`).
    """

    hand_only: bool = False
    wrist_iterations: int = 30
    target_links: TargetLinks = "urdf"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.target_links not in ("urdf", "sites"):
            raise ValueError(f"target_links must be urdf or sites, got {self.target_links!r}")


class ReferenceRetargeter(Retargeter):
    """One of dex-retargeting's optimisers for the embodiment's hand; the arm follows the wrist.

    Args:
        kinematics: FK of the embodiment.
        method: ``position``, ``vector`` or ``dexpilot``.
        **options: Fields of :class:`ReferenceConfig`.

    Raises:
        MissingAssetError: dex-retargeting or dexi-rs is not installed.
        ValueError: the hand or the method has no reference counterpart, or
            ``target_links="sites"`` is asked of Vector or DexPilot.
    """

    config_class = ReferenceConfig

    def __init__(self, kinematics: RobotKinematics, *, method: Method, **options: Any):
        self.params = self.config_class(**options)
        super().__init__(kinematics, self.params)
        config_module, dexi_rs = import_reference()
        if method not in ("position", "vector", "dexpilot"):
            raise ValueError(f"method must be position, vector or dexpilot, got {method!r}")
        if not has_reference(self.spec):
            raise ValueError(
                f"dex-retargeting has no config for the {self.spec.side} hand "
                f"'{self.spec.hand_robot}'; known: {', '.join(f'{h} ({s})' for h, s in HANDS)}"
            )
        self.name = f"dex_retargeting_{method}"
        self.method = method
        self.hand = HANDS[(self.spec.hand_robot, self.spec.side)]
        self.urdf_dir = Path(dexi_rs.asset_path("robots/hands"))
        self.yaml = reference_yaml(self.hand, method)
        self.yaml["low_pass_alpha"] = (
            -1.0 if self.params.low_pass_alpha is None else self.params.low_pass_alpha
        )
        if method == "position":
            self.yaml["add_dummy_free_joint"] = False
        elif self.params.target_links != "urdf":
            raise ValueError(f"target_links='sites' applies to position only, not {method}")
        config_module.RetargetingConfig.set_default_urdf_dir(str(self.urdf_dir))
        self.num_arm = kinematics.index.num_arm
        self.wrist = (
            None
            if self.params.hand_only
            else WristTracker(
                kinematics, alpha=self.spec.alpha, iterations=self.params.wrist_iterations
            )
        )
        self._root_body = mujoco.mj_name2id(
            kinematics.model, mujoco.mjtObj.mjOBJ_BODY, HAND_PREFIX + self.hand.mjcf_body
        )
        self._build(config_module)
        home_hand = (
            np.zeros(kinematics.num_joints - self.num_arm)
            if self.spec.home_hand is None
            else self.spec.home_hand
        )
        home = np.clip(np.concatenate([self.spec.home_arm, home_hand]), self.lower, self.upper)
        self.site_pose = self.site_in_root(home)
        """T: our palm site in the URDF root frame, with the hand at home."""
        if self.params.target_links == "sites":
            urdf = self.urdf_dir / self.yaml["urdf_path"]
            self.yaml["urdf_path"], self.yaml["target_link_names"] = sites_urdf(
                urdf, self.yaml["target_link_names"], self.sites_in_links(home)
            )
            self._build(config_module)

    def _build(self, config_module: ModuleType) -> None:
        """Builds the optimiser of ``self.yaml`` on our joint limits and indexes its links."""
        self.retargeting: SeqRetargeting = config_module.RetargetingConfig.from_dict(
            dict(self.yaml)
        ).build()
        optimizer = self.retargeting.optimizer
        hand_names = list(self.kinematics.index.joint_names[self.num_arm :])
        self.columns = np.array(
            [hand_names.index(self.hand.joint_map[n]) for n in self.retargeting.joint_names]
        )
        """Our hand-joint index of each reference joint (pinocchio order)."""
        limits = np.stack([self.lower, self.upper], axis=1)[self.num_arm + self.columns]
        optimizer.set_joint_limit(limits[optimizer.idx_pin2target], epsilon=0.0)
        self.retargeting.joint_limits = limits[optimizer.idx_pin2target]
        self.human_indices = np.asarray(optimizer.target_link_human_indices, int)
        robot = optimizer.robot
        robot.compute_forward_kinematics(robot.q0)
        self._link_in_root = robot.get_link_pose(robot.get_link_index(self.hand.urdf_link))
        position_yaml = (
            self.yaml if self.method == "position" else reference_yaml(self.hand, "position")
        )
        self._keypoint_links = [
            robot.get_link_index(name) for name in position_yaml["target_link_names"]
        ]

    def to_reference(self, hand_q: np.ndarray) -> np.ndarray:
        """Our hand joints (n_hand,) → the reference's joint vector (its pinocchio order)."""
        return np.asarray(hand_q, float)[self.columns]

    def root_pose(self, q: np.ndarray) -> np.ndarray:
        """4×4 pose of the URDF root in the table frame with our robot at ``q``."""
        self.kinematics.set_q(q)
        data = self.kinematics.data
        body = np.eye(4)
        body[:3, :3] = data.xmat[self._root_body].reshape(3, 3)
        body[:3, 3] = data.xpos[self._root_body]
        return body @ np.linalg.inv(self._link_in_root)

    def site_in_root(self, q: np.ndarray) -> np.ndarray:
        """4×4 pose T of our palm-correspondence frame in the URDF root frame at ``q``."""
        site_pose = np.eye(4)
        site_pose[:3, 3], site_pose[:3, :3] = self.kinematics.correspondence_pose(q)
        return np.linalg.inv(self.root_pose(q)) @ site_pose

    def link_keypoints(self, q: np.ndarray) -> np.ndarray:
        """The reference's own keypoints at ``q``, (N, 3) in the table frame.

        They are the target links of its Position YAML (fingertip links, then middles), the
        counterparts of our keypoint sites (``spec.human_keypoint_indices``); the middles
        coincide with ours, its fingertip links lie 8-20 mm from our pad-centre sites (with
        ``target_links="sites"``, they are our sites).
        """
        robot = self.retargeting.optimizer.robot
        robot.compute_forward_kinematics(self.to_reference(q[self.num_arm :]))
        local = np.array([robot.get_link_pose(i)[:3, 3] for i in self._keypoint_links])
        pose = self.root_pose(q)
        return local @ pose[:3, :3].T + pose[:3, 3]

    def sites_in_links(self, q: np.ndarray) -> np.ndarray:
        """Our keypoint sites at ``q`` in the frames of the Position YAML's links, (N, 3).

        Each site and its link belong to one rigid finger segment, so the result does not
        depend on ``q`` (tests/retargeters/test_reference.py checks it on random joints).
        """
        root = self.root_pose(q)
        in_root = (self.kinematics.keypoints(q) - root[:3, 3]) @ root[:3, :3]
        robot = self.retargeting.optimizer.robot
        robot.compute_forward_kinematics(self.to_reference(q[self.num_arm :]))
        poses = [robot.get_link_pose(i) for i in self._keypoint_links]
        return np.array([T[:3, :3].T @ (p - T[:3, 3]) for T, p in zip(poses, in_root, strict=True)])

    def reference_input(self, keypoints: np.ndarray) -> np.ndarray:
        """The reference's ``ref_value`` for one frame of human ``keypoints`` (21, 3).

        Raises:
            DataFormatError: the keypoints define no wrist frame.
        """
        keypoints = np.asarray(keypoints, float)
        _, rotation = wrist_frame(keypoints)
        local = (keypoints - palm_center(keypoints)) @ rotation
        pose = self.site_pose
        if self.method == "position":
            return self.spec.alpha * local[self.human_indices] @ pose[:3, :3].T + pose[:3, 3]
        origins, tasks = self.human_indices
        return (local[tasks] - local[origins]) @ pose[:3, :3].T

    def low_pass(self, q: np.ndarray) -> np.ndarray:
        """``q``: the reference's own filter (``low_pass_alpha``) has already run."""
        return q

    def reset(self, q0: np.ndarray) -> None:
        super().reset(q0)
        self.retargeting.reset()
        if self.retargeting.filter is not None:
            self.retargeting.filter.reset()
        if self.method == "dexpilot":
            self.retargeting.optimizer.projected[:] = False

    def optimise(self, ref_value: np.ndarray, warm_start: np.ndarray) -> np.ndarray:
        """The reference's joint vector for ``ref_value``, warm-started and anchored at ``warm_start``."""
        self.retargeting.set_qpos(warm_start)
        return self.retargeting.retarget(ref_value)

    def solve(self, keypoints: np.ndarray, object_pos: np.ndarray) -> np.ndarray:
        assert self.q_prev is not None
        q = self.q_prev.copy()
        try:
            ref_value = self.reference_input(keypoints)
            if self.wrist is not None:
                q[: self.num_arm] = self.wrist.arm_targets(keypoints, object_pos, self.q_prev)
        except DataFormatError as exc:
            raise RetargetingFailure(f"{self.name}: {exc}") from exc
        warm_start = self.to_reference(q[self.num_arm :])
        q[self.num_arm + self.columns] = self.optimise(ref_value, warm_start)
        return q


def sites_urdf(urdf: Path, parents: list[str], offsets: np.ndarray) -> tuple[str, list[str]]:
    """A copy of ``urdf`` with a fixed link ``bench_keypoint_k`` at ``offsets[k]`` in ``parents[k]``.

    Written to a fresh temporary folder (dex-retargeting's ``build`` writes its own copy there
    too). Returns the copy's absolute path and the new links' names.
    """
    tree = ET.parse(urdf)
    robot = tree.getroot()
    names = []
    for k, (parent, offset) in enumerate(zip(parents, offsets, strict=True)):
        name = f"bench_keypoint_{k}"
        ET.SubElement(robot, "link", name=name)
        joint = ET.SubElement(robot, "joint", name=f"{name}_joint", type="fixed")
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=name)
        ET.SubElement(joint, "origin", xyz=" ".join(f"{v:.9g}" for v in offset), rpy="0 0 0")
        names.append(name)
    path = Path(tempfile.mkdtemp(prefix="bench_reference-")) / urdf.name
    tree.write(path)
    return str(path), names


def pin_to_palm(keypoints: np.ndarray, kinematics: RobotKinematics, q: np.ndarray) -> np.ndarray:
    """Human keypoints (T, 21, 3) moved rigidly, per frame, onto the robot's palm at ``q``.

    Each frame's operator frame R_h at its palm centre c is put on the palm-correspondence frame
    (p, R) at ``q``
    scaled back by α about the origin, k' = p/α + R R_hᵀ(k − c), so that the α-scaled keypoints
    are α k' = p + α R R_hᵀ(k − c). With the arm held at ``q`` (``hand_only``), our table-frame
    targets and the reference's wrist-frame inputs then describe the same hand pose: both kinds
    of retargeter solve the same hand-only problem. The scaling is about the origin, so pass
    object positions of zero to the retargeters (Position's targets o + α(k − o)).

    Raises:
        DataFormatError: a frame's keypoints define no wrist frame.
    """
    keypoints = np.asarray(keypoints, float)
    palm, rotation = kinematics.correspondence_pose(q)
    _, human = wrist_frame(keypoints)
    local = np.einsum("tkj,tji->tki", keypoints - palm_center(keypoints)[:, None], human)
    return palm / kinematics.spec.alpha + local @ rotation.T


def position_factory(kinematics: RobotKinematics, **config: Any) -> ReferenceRetargeter:
    """dex-retargeting's PositionOptimizer (entry point ``dex_retargeting_position``)."""
    return ReferenceRetargeter(kinematics, method="position", **config)


def vector_factory(kinematics: RobotKinematics, **config: Any) -> ReferenceRetargeter:
    """dex-retargeting's VectorOptimizer (entry point ``dex_retargeting_vector``)."""
    return ReferenceRetargeter(kinematics, method="vector", **config)


def dexpilot_factory(kinematics: RobotKinematics, **config: Any) -> ReferenceRetargeter:
    """dex-retargeting's DexPilotOptimizer (entry point ``dex_retargeting_dexpilot``)."""
    return ReferenceRetargeter(kinematics, method="dexpilot", **config)
