"""The home pose of an embodiment whose config leaves ``home_arm`` out: found by IK, cached.

The target is the pose every built-in embodiment's home has: the palm-centre site above the
object spot, ``HOME_SETBACK`` behind it (towards the arm base), the palm facing the table
(operator frame x = −z), thumb towards +y, fingers towards +x, at the height

    z_home = max(HOME_HEIGHT, α · h_max + HOME_CLEARANCE),

with h_max the tallest object of the catalogue resting on the table, so the open hand clears
every α-scaled object. The arm joints come from :class:`~bench.embodiments.ik.PalmIK` (mink)
on the robot alone (no table, no object), from ``HOME_STARTS`` starts; of the poses that reach
the target with no robot contact and every body above the table top, the one whose body origins
are highest on average (elbow up) is kept. The retargeters' arm IK starts from the home, so the
choice matters: on a YAML copy of ``leap_ur5e`` Position grasped in 28.6 % of the test_seen
episodes from the built-in home, 14.3 % from this one, and 0.0 % from the solution farthest from
the joint limits (docs/embodiments.md). Pin a home that you have checked with ``home_arm``. It is cached by the spec's content under
``<cache>/embodiments/``.
"""

from __future__ import annotations

import functools
import json
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
from dm_control import mjcf

from bench.config import ConfigError
from bench.embodiments.compose import RobotIndex, build_robot, compile_with_gravcomp
from bench.embodiments.ik import PalmIK
from bench.embodiments.spec import EmbodimentSpec, mirrored_frame
from bench.objects import YCB_NAMES, load_mesh, rest_orientation
from bench.paths import cache_dir, content_key, file_lock

HOME_VERSION = 1
"""Bumped whenever the search below changes, so cached homes are not reused."""
HOME_HEIGHT = 0.5
"""Lowest palm height of a computed home (m above the table top), the built-ins' height."""
HOME_CLEARANCE = 0.1
"""Palm height above the tallest α-scaled object (m)."""
HOME_SETBACK = 0.05
"""Palm-centre distance behind the object spot, towards the arm base (m)."""
HOME_STARTS = 16
"""IK starts: the zero arm pose and uniform draws in the arm's limits (seeded)."""
HOME_QUAT = (0.0, 0.70710678, 0.0, 0.70710678)
"""A right palm site's orientation at home (wxyz, table frame): z (fingers) along +x, the palm
facing the table; a left hand's is its mirror image (:func:`home_quat`)."""


@functools.cache
def tallest_object() -> float:
    """h_max: the height (m) of the tallest of the 20 YCB objects resting on the table (not of
    objects users register: a home must not depend on which were registered first)."""
    from scipy.spatial.transform import Rotation

    heights = []
    for name in YCB_NAMES:
        w, x, y, z = rest_orientation(name)
        vertices = Rotation.from_quat([x, y, z, w]).apply(load_mesh(name).vertices)
        heights.append(float(np.ptp(vertices[:, 2])))
    return max(heights)


def home_quat(spec: EmbodimentSpec) -> np.ndarray:
    """The palm-site orientation (wxyz, table frame) of the computed home: :data:`HOME_QUAT`
    for a right hand, its mirror image (:func:`~bench.embodiments.spec.mirrored_frame`) for a
    left one."""
    if spec.side == "right":
        return np.asarray(HOME_QUAT)
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, np.asarray(HOME_QUAT))
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, mirrored_frame(rotation.reshape(3, 3)).ravel())
    return quat


def home_target(spec: EmbodimentSpec) -> np.ndarray:
    """The palm-centre position (3,) of the computed home, in the table frame."""
    height = max(HOME_HEIGHT, spec.alpha * tallest_object() + HOME_CLEARANCE)
    x, y = spec.object_xy
    return np.array([x - HOME_SETBACK, y, height])


def with_home(spec: EmbodimentSpec, menagerie_root: str | None = None) -> EmbodimentSpec:
    """``spec`` with ``home_arm`` found by IK when it has none (from the cache if found before).

    Raises:
        ConfigError: IK finds no pose within 1 cm and 0.1 rad of the target, or the pose found
            is in collision; the message names ``embodiment.home_arm`` and the fix.
    """
    if spec.home_arm is not None:
        return spec
    key = content_key({"spec": repr(spec), "version": HOME_VERSION})
    path = cache_dir() / "embodiments" / f"home-{key}.json"
    with file_lock(path.with_suffix(".lock")):
        if not path.is_file():
            home = _solve_home(spec, menagerie_root)
            _write_json(path, {"embodiment": spec.name, "home_arm": home})
        home_arm = json.loads(path.read_text())["home_arm"]
    return replace(spec, home_arm=tuple(float(q) for q in home_arm))


def refuse_home_in_collision(spec: EmbodimentSpec, menagerie_root: str | None = None) -> None:
    """Checks a config's own ``home_arm``: no robot contact, every body above the table top.

    Raises:
        ConfigError: the pose is in collision (naming ``embodiment.home_arm`` and the contacts).
    """
    model, index = _robot_model(spec, menagerie_root)
    qpos = np.zeros(model.nq)
    qpos[index.qpos_adr] = _home_q(spec, index)
    touching = _collisions(model, qpos)
    if touching:
        raise ConfigError(
            f"embodiment.home_arm={list(spec.home_arm or ())}: the home pose of {spec.name!r} is "
            f"in collision ({touching}). Leave home_arm out (null) to have it found by IK."
        )


def _robot_model(
    spec: EmbodimentSpec, menagerie_root: str | None
) -> tuple[mujoco.MjModel, RobotIndex]:
    """The robot alone (no table, no object) at its base pose, compiled, and its index."""
    world = mjcf.RootElement(model="home")
    world.worldbody.attach(build_robot(spec, menagerie_root)).set_attributes(
        pos=spec.base_pos, quat=spec.base_quat
    )
    model = compile_with_gravcomp(world)
    return model, RobotIndex.from_model(model, spec)


def _home_q(spec: EmbodimentSpec, index: RobotIndex) -> np.ndarray:
    """The robot's joints at home: ``home_arm`` (zeros if None), then ``home_hand`` (or zeros)."""
    arm = np.zeros(index.num_arm) if spec.home_arm is None else np.asarray(spec.home_arm, float)
    hand = np.zeros(index.num_joints - index.num_arm)
    if spec.home_hand is not None:
        hand = np.asarray(spec.home_hand, float)
    return np.concatenate([arm, hand])


def _solve_home(
    spec: EmbodimentSpec,
    menagerie_root: str | None,
    target: np.ndarray | None = None,
    quat: np.ndarray | None = None,
) -> list[float]:
    """The elbow-up collision-free arm pose whose palm site is at ``target`` with orientation
    ``quat`` (default: :func:`home_target`, :func:`home_quat`), from :data:`HOME_STARTS` starts."""
    model, index = _robot_model(spec, menagerie_root)
    ik = PalmIK(model, index)
    qpos = np.zeros(model.nq)
    qpos[index.qpos_adr] = _home_q(spec, index)
    target = home_target(spec) if target is None else target
    quat = home_quat(spec) if quat is None else quat
    arm = index.qpos_adr[: index.num_arm]
    rng = np.random.default_rng(0)
    starts = [qpos[arm].copy()] + [
        rng.uniform(index.lower[: index.num_arm], index.upper[: index.num_arm])
        for _ in range(HOME_STARTS - 1)
    ]
    lower, upper = index.lower[: index.num_arm], index.upper[: index.num_arm]
    found, problems = [], []
    for start in starts:
        q = qpos.copy()
        q[arm] = start
        result = ik.solve(q, target, quat, iterations=400)
        if not result.converged:
            problems.append(
                f"{result.position_error * 1000:.0f} mm, {result.rotation_error:.2f} rad off"
            )
            continue
        wrapped = result.arm_q - 2 * np.pi * np.round(result.arm_q / (2 * np.pi))  # same pose
        arm_q = np.where((wrapped >= lower) & (wrapped <= upper), wrapped, result.arm_q)
        q[arm] = arm_q
        touching = _collisions(model, q)
        if touching:
            problems.append(touching)
        else:
            found.append((_mean_body_height(model, q), arm_q.tolist()))
    if not found:
        raise ConfigError(
            f"embodiment {spec.name!r}: no collision-free home pose found by IK (palm at "
            f"{np.round(target, 3).tolist()} in the table frame, palm down, fingers along +x) "
            f"from {HOME_STARTS} starts (e.g. {min(problems, key=len)}). Check the mount "
            "(mount_pos, mount_quat), base_pos and object_xy, or give embodiment.home_arm."
        )
    return max(found)[1]  # elbow up: the highest arm


def _mean_body_height(model: mujoco.MjModel, qpos: np.ndarray) -> float:
    """The mean height of the robot's body origins at ``qpos`` (m)."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    return float(data.xpos[1:, 2].mean())


def _collisions(model: mujoco.MjModel, qpos: np.ndarray) -> str:
    """The robot's contacts at ``qpos`` and its bodies through the table top, in words ("" if
    none)."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    body = lambda g: model.body(model.geom_bodyid[g]).name  # noqa: E731
    pairs = [
        f"{body(c.geom1)} touches {body(c.geom2)}" for c in data.contact[: data.ncon] if c.dist < 0
    ]
    low = [
        f"{model.body(b).name} below the table top"
        for b in range(1, model.nbody)
        if data.xpos[b, 2] < 0
    ]
    return "; ".join(dict.fromkeys(pairs + low))


def _write_json(path: Path, values: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(values, indent=1))
    tmp.replace(path)
