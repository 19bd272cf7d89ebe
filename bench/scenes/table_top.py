"""The table-top scene: an embodiment beside a table with one YCB object resting on it.

Frames: table frame = world frame, z up, origin on the table top. Control runs at
``1 / control_dt`` Hz (10 Hz, the paper's rate): each :meth:`Scene.step` holds the
joint targets for ``control_dt / timestep`` physics substeps.
"""

from __future__ import annotations

import weakref
from collections import OrderedDict
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from typing import Any, Literal

import mujoco
import numpy as np
from dm_control import mjcf

from bench.config import require, without_left_out
from bench.embodiments import EMBODIMENTS
from bench.embodiments.compose import RobotIndex, build_robot, compile_with_gravcomp
from bench.embodiments.spec import EmbodimentSpec
from bench.errors import SimulationUnstableError
from bench.objects import (
    center_of_mass_offset,
    collision_parts,
    load_mesh,
    object_spec,
    rest_height,
    rest_orientation,
)


@dataclass(frozen=True, kw_only=True)
class SceneConfig:
    """Physics and layout of a scene. Defaults follow ../shared/research/physics.md §5, confirmed by our tests.

    Attributes:
        control_dt: Control period (s); 0.1 is the paper's 10 Hz.
        timestep: Physics step (s); 2 ms (5 ms broke every grasp in the feasibility study).
        impratio: Frictional-to-normal constraint impedance ratio (elliptic cones).
        object_scale: Scale of the object about its YCB frame; None = the embodiment's alpha.
        object_mass: ``real``: the YCB mass whatever the scale; ``scaled``: real mass x scale^3.
        collision: ``coacd`` (cached convex decomposition) or ``hull`` (fast, convex only).
        object_friction: Sliding, torsional, rolling friction of the object geoms.
        object_condim: Contact dimensionality on the object (4 adds torsional friction).
        table_center, table_half_size: Table box (top at z = 0).
        max_object_speed: Object speeds above this (m/s) count as unstable.
        max_joint_speed: Robot joint speeds above this (rad/s) count as unstable.
        workspace_bounds: Box ((x, y, z) min, max) the object must stay in; an object that
            falls off the table onto the floor (z = -0.75) stays inside it: a drop, not instability.
        keypoint_distance: The l of the object's six keypoints at +-l along its axes (m).
        setpoint_stages: The low-level controller moves each new target to the servos in this
            many equal steps over the control period, linearly from the previous target (as
            robot drivers interpolate setpoints); 1 applies it at once. A 0.17 rad step of
            the Gen3's targets, applied at once, rang its wrist servo up to 60 rad/s.
        jacobian: MuJoCo's constraint Jacobian: ``auto`` (dense below 60 DoFs, as for every
            scene here), ``dense`` or ``sparse``; the same constraints, other rounding.
    """

    control_dt: float = 0.1
    timestep: float = 0.002
    impratio: float = 10.0
    object_scale: float | None = None
    object_mass: Literal["real", "scaled"] = "real"
    collision: Literal["coacd", "hull"] = "coacd"
    object_friction: tuple[float, float, float] = (1.5, 0.005, 0.0001)
    object_condim: int = 4
    table_center: tuple[float, float] = (0.65, 0.0)
    table_half_size: tuple[float, float, float] = (0.45, 0.7, 0.02)
    max_object_speed: float = 5.0
    max_joint_speed: float = 60.0
    workspace_bounds: tuple[tuple[float, float, float], tuple[float, float, float]] = (
        (-1.5, -1.5, -0.8),
        (2.0, 1.5, 2.0),
    )
    keypoint_distance: float = 0.05
    setpoint_stages: int = 10
    jacobian: Literal["auto", "dense", "sparse"] = "auto"

    def __post_init__(self) -> None:
        require(self.control_dt > 0.0, "control_dt", self.control_dt, "a period > 0 s")
        require(self.timestep > 0.0, "timestep", self.timestep, "a physics step > 0 s")
        substeps = self.control_dt / self.timestep
        require(
            substeps >= 1.0 and abs(substeps - round(substeps)) < 1e-6,
            "timestep",
            self.timestep,
            f"a step that divides control_dt={self.control_dt} s into a whole number of substeps",
        )
        require(self.impratio >= 1.0, "impratio", self.impratio, "a ratio >= 1")
        require(
            self.object_scale is None or self.object_scale > 0.0,
            "object_scale",
            self.object_scale,
            "null (the embodiment's alpha) or a scale > 0",
        )
        require(
            self.object_condim in (1, 3, 4, 6), "object_condim", self.object_condim, "1, 3, 4 or 6"
        )
        require(
            self.setpoint_stages >= 1, "setpoint_stages", self.setpoint_stages, "an integer >= 1"
        )
        require(
            self.jacobian in ("auto", "dense", "sparse"),
            "jacobian",
            self.jacobian,
            "auto, dense or sparse",
        )


SETTINGS_LEFT_OUT = {"jacobian": "auto"}
"""Scene fields added after cells were stored, left out of keys at the value those cells
used, so that their keys stand."""


def scene_settings(config: SceneConfig) -> dict[str, Any]:
    """``config`` as the dict that enters cell and run keys (:data:`SETTINGS_LEFT_OUT` dropped
    at their values)."""
    return without_left_out(asdict(config), SETTINGS_LEFT_OUT)


def add_object(root: mjcf.RootElement, name: str, scale: float, config: SceneConfig) -> None:
    """Adds a free body ``object`` with explicit mass and hull-based inertia to ``root``."""
    spec = object_spec(name)
    mesh = load_mesh(name)
    hull = mesh.convex_hull
    mass = spec.mass if config.object_mass == "real" else spec.mass * scale**3
    hull_scaled = hull.copy()
    hull_scaled.apply_scale(scale)
    inertia = hull_scaled.moment_inertia * (mass / hull_scaled.mass)
    body = root.worldbody.add("body", name="object")
    body.add("freejoint", name="object_free")
    body.add(
        "inertial",
        pos=center_of_mass_offset(name, scale),
        mass=mass,
        fullinertia=[
            inertia[0, 0],
            inertia[1, 1],
            inertia[2, 2],
            inertia[0, 1],
            inertia[0, 2],
            inertia[1, 2],
        ],
    )
    for i, part in enumerate(collision_parts(name, config.collision)):
        root.asset.add(
            "mesh",
            name=f"object_part{i}",
            vertex=(part.vertices * scale).ravel(),
            face=part.faces.ravel(),
        )
        body.add(
            "geom",
            name=f"object_collision{i}",
            type="mesh",
            mesh=f"object_part{i}",
            friction=config.object_friction,
            condim=config.object_condim,
            group=2,  # rendered too: a separate 16k-triangle visual mesh cost 1.9 s of compile
            rgba=[0.85, 0.55, 0.25, 1],
        )


def build_scene_mjcf(
    spec: EmbodimentSpec, object_name: str, config: SceneConfig
) -> mjcf.RootElement:
    """Arena (floor, table, pedestal, lights) + robot at its base pose + the object."""
    arena = mjcf.RootElement(model="scene")
    arena.option.timestep = config.timestep
    arena.option.integrator = "implicitfast"
    arena.option.cone = "elliptic"
    arena.option.impratio = config.impratio
    arena.option.jacobian = config.jacobian
    arena.visual.__getattr__("global").offwidth = 960
    arena.visual.__getattr__("global").offheight = 720
    arena.asset.add(
        "texture",
        name="grid",
        type="2d",
        builtin="checker",
        rgb1=[0.2, 0.3, 0.4],
        rgb2=[0.1, 0.2, 0.3],
        width=300,
        height=300,
    )
    arena.asset.add("material", name="grid", texture="grid", texrepeat=[5, 5])
    arena.worldbody.add("light", pos=[0.5, 0, 2.5], dir=[0, 0, -1], directional=True)
    hx, hy, hz = config.table_half_size
    floor_z = -0.75
    arena.worldbody.add(
        "geom", name="floor", type="plane", size=[3, 3, 0.1], pos=[0, 0, floor_z], material="grid"
    )
    arena.worldbody.add(
        "geom",
        name="table",
        type="box",
        size=[hx, hy, hz],
        pos=[*config.table_center, -hz],
        rgba=[0.6, 0.5, 0.4, 1],
    )
    bx, by, bz = spec.base_pos
    arena.worldbody.add(
        "geom",
        name="pedestal",
        type="cylinder",
        size=[0.08, (bz - floor_z) / 2],
        pos=[bx, by, (bz + floor_z) / 2],
        rgba=[0.3, 0.3, 0.3, 1],
    )
    arena.worldbody.add(
        "camera", name="overview", pos=[1.5, -1.3, 1.2], xyaxes=[0.7, 0.71, 0, -0.4, 0.4, 0.82]
    )
    arena.worldbody.add(
        "camera", name="front", pos=[1.7, 0.0, 0.6], xyaxes=[0, 1, 0, -0.3, 0, 0.95]
    )
    arena.worldbody.add(
        "camera", name="side", pos=[0.55, -1.5, 0.5], xyaxes=[1, 0, 0, 0, 0.3, 0.95]
    )
    robot = build_robot(spec)
    arena.worldbody.attach(robot).set_attributes(pos=spec.base_pos, quat=spec.base_quat)
    scale = spec.alpha if config.object_scale is None else config.object_scale
    add_object(arena, object_name, scale, config)
    return arena


_BAD_STATE_WARNING_ENUMS = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
)
_BAD_STATE_WARNINGS = np.array([int(w) for w in _BAD_STATE_WARNING_ENUMS])


def scale_hand_gains(model: mujoco.MjModel, index: RobotIndex, scale: float) -> None:
    """Scales the hand servos' stiffness and damping by ``scale`` in place: kp → s·kp on the
    actuators' gain and bias, and the hand joints' damping → s·damping (arm untouched)."""
    if scale == 1.0:
        return
    hand_acts = [a for a in index.actuator_ids if model.actuator(a).name.startswith("arm/hand/")]
    model.actuator_gainprm[hand_acts, 0] *= scale
    model.actuator_biasprm[hand_acts, 1:3] *= scale
    model.dof_damping[index.dof_adr[index.num_arm :]] *= scale


class Scene:
    """A compiled scene with its state. Create with :func:`make_scene`.

    Attributes:
        model, data: The MuJoCo model and data.
        spec: The embodiment spec.
        index: Robot joint, actuator, site and geom addresses.
        object_name, object_scale: The object and its scale.
        dt: Control period in seconds.

    Args:
        spec, object_name, object_pose, config: As for :func:`make_scene`.
        model: The compiled model of another scene of the same spec, object and config, to
            share instead of compiling one (its hand gains are already scaled).
    """

    def __init__(
        self,
        spec: EmbodimentSpec,
        object_name: str,
        object_pose: np.ndarray | None = None,
        config: SceneConfig | None = None,
        *,
        model: mujoco.MjModel | None = None,
    ):
        self.config = config or SceneConfig()
        self.spec = spec
        self.object_name = object_name
        self.object_scale = (
            spec.alpha if self.config.object_scale is None else self.config.object_scale
        )
        compiled = model is None
        if model is None:
            model = compile_with_gravcomp(build_scene_mjcf(spec, object_name, self.config))
        self.model = model
        self.index = RobotIndex.from_model(model, spec)
        if compiled:  # a shared model has its gains scaled already
            scale_hand_gains(model, self.index, spec.hand_kp_scale)
        self.data = mujoco.MjData(self.model)
        self._nsub = round(self.config.control_dt / self.config.timestep)
        self._object_body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "object")
        free = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, "object_free")
        self._object_qpos = int(self.model.jnt_qposadr[free])
        self._object_dof = int(self.model.jnt_dofadr[free])
        self._object_geoms = np.array(
            [
                g
                for g in range(self.model.ngeom)
                if self.model.geom_bodyid[g] == self._object_body and self.model.geom_contype[g]
            ]
        )
        self._finger_masks = [
            np.isin(np.arange(self.model.ngeom), list(g)) for g in self.index.finger_geoms
        ]
        self._object_mask = np.isin(np.arange(self.model.ngeom), self._object_geoms)
        self._robot_mask = np.isin(np.arange(self.model.ngeom), list(self.index.robot_geoms))
        self.home = self._home_qpos()
        self.initial_object_pose = self._resolve_object_pose(object_pose)
        self.reset()

    @property
    def dt(self) -> float:
        """Control period (s)."""
        return self.config.control_dt

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return self._nsub

    def _home_qpos(self) -> np.ndarray:
        hand = (
            np.zeros(self.index.num_joints - self.index.num_arm)
            if self.spec.home_hand is None
            else np.asarray(self.spec.home_hand)
        )
        return np.clip(
            np.concatenate([np.asarray(self.spec.home_arm, float), hand]),
            self.index.lower,
            self.index.upper,
        )

    def _resolve_object_pose(self, pose: np.ndarray | None) -> np.ndarray:
        """(x, y, yaw): centre of mass at (x, y), resting upright; or a full (x, y, z, qw, qx, qy, qz) of the YCB frame."""
        if pose is None:
            pose = np.array([*self.spec.object_xy, 0.0])
        pose = np.asarray(pose, float)
        if pose.shape == (3,):  # (x, y) is where the centre of mass goes, as physics.md advises
            x, y, yaw = pose
            quat = np.zeros(4)
            mujoco.mju_mulQuat(
                quat,
                np.array([np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]),
                rest_orientation(self.object_name),
            )
            com = np.zeros(3)
            mujoco.mju_rotVecQuat(
                com, center_of_mass_offset(self.object_name, self.object_scale), quat
            )
            z = rest_height(self.object_name, self.object_scale) + 0.0005
            return np.array([x - com[0], y - com[1], z, *quat])
        if pose.shape == (7,):
            return np.concatenate([pose[:3], pose[3:] / np.linalg.norm(pose[3:])])
        raise ValueError(
            f"object_pose must be (x, y, yaw) or (x, y, z, qw, qx, qy, qz); got shape {pose.shape}"
        )

    def reset(self, object_pose: np.ndarray | None = None) -> None:
        """Robot at home (hand open), object at its initial (or the given) pose, at rest."""
        if object_pose is not None:
            self.initial_object_pose = self._resolve_object_pose(object_pose)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self.index.qpos_adr] = self.home
        self.data.qpos[self._object_qpos : self._object_qpos + 7] = self.initial_object_pose
        self.data.ctrl[self.index.actuator_ids] = self.index.ctrl_map @ self.home
        mujoco.mj_forward(self.model, self.data)

    def step(self, joint_targets: np.ndarray) -> None:
        """One control step: hold PD position targets (clipped to joint limits) for ``dt``.

        Raises:
            SimulationUnstableError: non-finite state, or object/joint speed or object
                position outside the bounds of :class:`SceneConfig`.
        """
        targets = np.clip(np.asarray(joint_targets, float), self.index.lower, self.index.upper)
        warnings_before = self.data.warning.number[_BAD_STATE_WARNINGS].copy()
        for ctrl, nstep in self.setpoints(self.index.ctrl_map @ targets):
            self.data.ctrl[self.index.actuator_ids] = ctrl
            mujoco.mj_step(self.model, self.data, nstep=nstep)
        self._check_stable(warnings_before)

    def setpoints(self, ctrl: np.ndarray) -> list[tuple[np.ndarray, int]]:
        """(ctrl, physics steps) stages moving the servos from their current targets to ``ctrl``.

        Stage k of K = ``setpoint_stages`` holds c_prev + (k / K)(c − c_prev) for ``substeps / K``
        physics steps (the remainder goes to the last stage).
        """
        stages = max(1, min(self.config.setpoint_stages, self._nsub))
        previous = self.data.ctrl[self.index.actuator_ids].copy()
        base, extra = divmod(self._nsub, stages)
        return [
            (
                previous + (ctrl - previous) * (k + 1) / stages,
                base + (extra if k == stages - 1 else 0),
            )
            for k in range(stages)
        ]

    def _check_stable(self, warnings_before: np.ndarray) -> None:
        d = self.data
        problem = None
        raised = d.warning.number[_BAD_STATE_WARNINGS] > warnings_before
        if raised.any():  # MuJoCo resets a NaN/huge state to qpos0 and goes on: catch that
            names = [w.name for w, hit in zip(_BAD_STATE_WARNING_ENUMS, raised, strict=True) if hit]
            problem = f"MuJoCo reported a bad state ({', '.join(names)}) and reset the simulation"
        elif not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
            problem = "non-finite qpos or qvel"
        else:
            speed = float(np.linalg.norm(d.qvel[self._object_dof : self._object_dof + 3]))
            joint_speed = float(np.abs(d.qvel[self.index.dof_adr]).max())
            pos = d.xipos[self._object_body]
            lo, hi = self.config.workspace_bounds
            if speed > self.config.max_object_speed:
                problem = f"object speed {speed:.2f} m/s > {self.config.max_object_speed}"
            elif joint_speed > self.config.max_joint_speed:
                problem = (
                    f"robot joint speed {joint_speed:.1f} rad/s > {self.config.max_joint_speed}"
                )
            elif np.any(pos < lo) or np.any(pos > hi):
                problem = (
                    f"object at {np.round(pos, 3).tolist()} left the workspace bounds {lo}..{hi}"
                )
        if problem:
            raise SimulationUnstableError(
                f"Simulation unstable at t={d.time:.3f} s ({self.spec.name}, {self.object_name}): {problem}"
            )

    def joint_positions(self) -> np.ndarray:
        """Robot joint angles, arm then hand, (n,)."""
        return self.data.qpos[self.index.qpos_adr].copy()

    def object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Object centre of mass (3,) and orientation, wxyz (4,), table frame."""
        return self.data.xipos[self._object_body].copy(), self.data.xquat[self._object_body].copy()

    def object_rotation(self) -> np.ndarray:
        """Object orientation as a row-major rotation matrix (9,), table frame."""
        return self.data.xmat[self._object_body].copy()

    def object_keypoints(self) -> np.ndarray:
        """The six points at +-l along the object's x, y and z axes about its centre of mass, (6, 3)."""
        center = self.data.xipos[self._object_body]
        axes = (
            self.data.xmat[self._object_body].reshape(3, 3).T
        )  # rows: world x, y, z axis of the object
        offsets = self.config.keypoint_distance * np.concatenate([axes, -axes])[[0, 3, 1, 4, 2, 5]]
        return center + offsets

    def robot_keypoints(self) -> np.ndarray:
        """Robot keypoints in the table frame, fingertips then middles, (N, 3)."""
        return self.data.site_xpos[self.index.keypoint_sites].copy()

    def palm_position(self) -> np.ndarray:
        """Palm-centre site position, (3,)."""
        return self.data.site_xpos[self.index.palm_site].copy()

    def _contact_pairs(self) -> np.ndarray:
        ncon = self.data.ncon
        return self.data.contact.geom[:ncon] if ncon else np.zeros((0, 2), int)

    def finger_contacts(self) -> np.ndarray:
        """One bool per finger (thumb first): the finger touches the object."""
        pairs = self._contact_pairs()
        on_object = self._object_mask[pairs]
        other = np.where(on_object[:, 0], pairs[:, 1], pairs[:, 0])[on_object.any(axis=1)]
        return np.array([mask[other].any() for mask in self._finger_masks])

    def robot_object_contact(self) -> bool:
        """Any robot geom touches the object."""
        pairs = self._contact_pairs()
        return bool(
            (
                (self._object_mask[pairs[:, 0]] & self._robot_mask[pairs[:, 1]])
                | (self._object_mask[pairs[:, 1]] & self._robot_mask[pairs[:, 0]])
            ).any()
        )


_SHARED_MODELS: weakref.WeakValueDictionary[tuple[str, str, SceneConfig], mujoco.MjModel] = (
    weakref.WeakValueDictionary()
)
"""Compiled models of the live scenes made with ``share_model=True``, by (embodiment, object,
config); an entry goes when its last scene does. Forked workers inherit the parent's."""
_KEPT_MODELS: OrderedDict[tuple[str, str, SceneConfig], mujoco.MjModel] = OrderedDict()
_keep_count = 0


def keep_scene_models(count: int) -> None:
    """Keeps the compiled models of the last ``count`` shared scenes after their scenes go
    (0, the default: none), so that a process evaluating many cells of one embodiment compiles
    each scene once (``python -m bench.verify``). A model takes 20–74 MB."""
    global _keep_count
    _keep_count = count
    while len(_KEPT_MODELS) > count:
        _KEPT_MODELS.popitem(last=False)


@contextmanager
def scene_models_kept(count: int) -> Iterator[None]:
    """:func:`keep_scene_models` ``(count)`` for the ``with`` block, the previous count after."""
    previous = _keep_count
    keep_scene_models(count)
    try:
        yield
    finally:
        keep_scene_models(previous)


def make_scene(
    embodiment: str,
    object: str,
    object_pose: np.ndarray | None = None,
    config: SceneConfig | None = None,
    *,
    share_model: bool = False,
) -> Scene:
    """Builds the scene of ``embodiment`` with ``object`` resting on the table.

    Args:
        embodiment: Registered embodiment name (``leap_ur5e``, ``allegro_gen3``, ``shadow_ur10e``).
        object: One of the 20 YCB object names.
        object_pose: ``(x, y, yaw)`` resting on the table, or a full pose
            ``(x, y, z, qw, qx, qy, qz)`` of the YCB frame; None: the embodiment's default spot.
        config: Physics and layout; defaults to :class:`SceneConfig()`.
        share_model: Reuse the compiled model of a live scene made with ``share_model=True``
            for the same embodiment, object and config (in this process or, for a forked
            worker, in its parent before the fork), with data of its own. The numbers are the
            same; a model takes 20–74 MB (Allegro to LEAP, mostly visual meshes), so envs that
            keep a scene per object share them. Don't modify a shared ``scene.model``.
    """
    spec = EMBODIMENTS.get(embodiment)
    object_spec(object)
    config = config or SceneConfig()
    if not share_model:
        return Scene(spec, object, object_pose, config)
    key = (embodiment, object, config)
    scene = Scene(spec, object, object_pose, config, model=_SHARED_MODELS.get(key))
    _SHARED_MODELS[key] = scene.model
    if _keep_count:
        _KEPT_MODELS[key] = scene.model
        _KEPT_MODELS.move_to_end(key)
        keep_scene_models(_keep_count)
    return scene
