"""Composing an arm and a hand into one robot with dm_control's PyMJCF, and indexing it.

After :func:`build_robot` the arm's names are prefixed ``arm/`` and the hand's
``arm/hand/``. Per-model ``<option>`` values are cleared (PyMJCF raises on
conflicts) and set once by the scene; Menagerie keyframes are removed (PyMJCF pads
attached keys by position, not by joint, so they break on attach) and the home
keyframe is rebuilt by joint name; every robot body gets ``gravcomp=1`` (real arm and
hand controllers compensate gravity).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from dm_control import mjcf

from bench.config import ConfigError
from bench.embodiments.menagerie import model_file
from bench.embodiments.spec import EmbodimentSpec
from bench.errors import MissingAssetError

ARM_PREFIX = "arm/"
PLURALS = {"body": "bodies", "site": "sites"}
HAND_PREFIX = "arm/hand/"


def _clear_options(model: mjcf.RootElement) -> None:
    for key in model.find_all("key"):
        key.remove()
    for attr in ("integrator", "cone", "impratio", "timestep"):
        setattr(model.option, attr, None)


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.asarray(a, float), np.asarray(b, float))
    return out


def build_robot(spec: EmbodimentSpec, menagerie_root: str | None = None) -> mjcf.RootElement:
    """The arm MJCF with the hand attached at the flange through ``spec.mount_*``."""
    arm = mjcf.from_path(
        str(_model_path(spec.arm_robot, spec.arm_file, menagerie_root, "arm")),
        escape_separators=True,
    )
    hand = mjcf.from_path(
        str(_model_path(spec.hand_robot, spec.hand_file, menagerie_root, "hand")),
        escape_separators=True,
    )
    arm.model, hand.model = "arm", "hand"
    _clear_options(arm)
    _clear_options(hand)

    hand_file = f"{spec.hand_robot or '.'}/{spec.hand_file}"
    for i, finger in enumerate(spec.fingers):
        field_of = f"embodiment.fingers[{i}]"
        _named(hand, "body", finger.tip_body, f"{field_of}.tip_body", hand_file).add(
            "site",
            name=f"kp_{finger.name}_tip",
            pos=finger.tip_offset,
            size=[0.004],
            rgba=[1, 0, 0, 1],
            group=4,
        )
        _named(hand, "body", finger.middle_body, f"{field_of}.middle_body", hand_file).add(
            "site",
            name=f"kp_{finger.name}_middle",
            pos=[0, 0, 0],
            size=[0.004],
            rgba=[0, 0, 1, 1],
            group=4,
        )
        for body in finger.contact_bodies:
            _named(hand, "body", body, f"{field_of}.contact_bodies", hand_file)
    _named(hand, "body", spec.palm_body, "embodiment.palm_body", hand_file).add(
        "site", name="palm_center", pos=spec.palm_offset, quat=spec.palm_quat, size=[0.006], group=4
    )

    arm_file = f"{spec.arm_robot or '.'}/{spec.arm_file}"
    if spec.flange_site_pose is not None:
        body, pos, quat = spec.flange_site_pose
        _named(arm, "body", body, "embodiment.flange_site_pose", arm_file).add(
            "site", name=spec.flange_site, pos=pos, quat=quat
        )
    flange = _named(arm, "site", spec.flange_site, "embodiment.flange_site", arm_file)
    flange_pos = np.asarray(flange.pos if flange.pos is not None else np.zeros(3), float)
    flange_quat = np.asarray(flange.quat if flange.quat is not None else [1, 0, 0, 0], float)
    flange_quat = flange_quat / np.linalg.norm(flange_quat)
    rotated = np.zeros(3)
    mujoco.mju_rotVecQuat(rotated, np.asarray(spec.mount_pos, float), flange_quat)
    mount = flange.parent.add(
        "site",
        name="hand_mount",
        pos=flange_pos + rotated,
        quat=_quat_mul(flange_quat, np.asarray(spec.mount_quat, float)),
    )
    mount.attach(hand)

    for first, second in spec.collision_excludes:
        arm.contact.add(
            "exclude",
            body1=_find_body(arm, first).full_identifier,
            body2=_find_body(arm, second).full_identifier,
        )
    return arm


def _model_path(robot: str | None, file: str, root: str | None, part: str) -> Path:
    """The MJCF of the ``part`` (arm, hand): Menagerie's ``<robot>/<file>``, or ``file`` itself
    when ``robot`` is None.

    Raises:
        MissingAssetError: the file does not exist (naming ``embodiment.<part>_file``).
    """
    if robot is not None:
        return model_file(robot, file, root)
    path = Path(file).expanduser()
    if not path.is_file():
        raise MissingAssetError(
            f"embodiment.{part}_file={file!r}: no such MJCF file ({path.resolve()}). Give a path "
            f"to the {part}'s XML, or embodiment.{part}_robot (a MuJoCo Menagerie folder)."
        )
    return path


def compile_with_gravcomp(root: mjcf.RootElement) -> mujoco.MjModel:
    """Compiles a PyMJCF root, with ``gravcomp=1`` on every robot (``arm/``) body."""
    spec = mujoco.MjSpec.from_string(root.to_xml_string(), assets=root.get_assets())
    for body in spec.bodies:
        if body.name.startswith(ARM_PREFIX):
            body.gravcomp = 1.0
    return spec.compile()


def _find_body(arm: mjcf.RootElement, name: str) -> mjcf.Element:
    body = arm.find("body", name) or arm.find("body", f"hand/{name}")
    if body is None:
        bodies = [b.full_identifier for b in arm.find_all("body")]
        raise ConfigError(
            f"embodiment.collision_excludes names unknown body {name!r}; the robot's bodies: "
            f"{', '.join(bodies)}."
        )
    return body


def _named(model: mjcf.RootElement, kind: str, name: str, field: str, source: str) -> mjcf.Element:
    """Element ``name`` of ``kind`` (body, site) in ``model``.

    Raises:
        ConfigError: ``model`` has no such element; names the config ``field`` and lists the
            model's elements of that kind.
    """
    element = model.find(kind, name)
    if element is None:
        names = [e.name for e in model.find_all(kind) if e.name]
        raise ConfigError(
            f"{field}={name!r}: {source} has no {kind} {name!r}. Its {PLURALS[kind]}: "
            f"{', '.join(names) or 'none'}."
        )
    return element


@dataclass(frozen=True)
class RobotIndex:
    """Addresses of an embodiment inside a compiled model.

    Attributes:
        joint_names: Robot joint names (unprefixed), arm first then hand, in model order.
        qpos_adr: (n,) qpos addresses of those joints.
        dof_adr: (n,) dof addresses.
        num_arm: Number of arm joints (the first ``num_arm`` entries).
        actuator_ids: (nu_robot,) actuator ids of the robot.
        ctrl_map: (nu_robot, n) linear map from joint targets to actuator controls
            (one-hot for joint servos, tendon coefficients for coupled tendon servos).
        lower, upper: (n,) joint limits (rad or m).
        keypoint_sites: (N,) site ids of the keypoints, fingertips then middles.
        palm_site: Site id of the palm centre.
        finger_geoms: Per finger, the set of collision geom ids that belong to it.
        robot_geoms: Every robot collision geom id.
    """

    joint_names: tuple[str, ...]
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    num_arm: int
    actuator_ids: np.ndarray
    ctrl_map: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    keypoint_sites: np.ndarray
    palm_site: int
    finger_geoms: tuple[frozenset[int], ...]
    robot_geoms: frozenset[int]

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    @staticmethod
    def from_model(model: mujoco.MjModel, spec: EmbodimentSpec) -> RobotIndex:
        joints = [j for j in range(model.njnt) if model.joint(j).name.startswith(ARM_PREFIX)]
        names = tuple(
            model.joint(j).name.removeprefix(HAND_PREFIX).removeprefix(ARM_PREFIX) for j in joints
        )
        num_arm = sum(not model.joint(j).name.startswith(HAND_PREFIX) for j in joints)
        qpos_adr = np.array([model.jnt_qposadr[j] for j in joints])
        dof_adr = np.array([model.jnt_dofadr[j] for j in joints])
        column = {int(j): i for i, j in enumerate(joints)}
        actuators = [a for a in range(model.nu) if model.actuator(a).name.startswith(ARM_PREFIX)]
        ctrl_map = np.zeros((len(actuators), len(joints)))
        for row, a in enumerate(actuators):
            target = model.actuator_trnid[a, 0]
            if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT:
                ctrl_map[row, column[int(target)]] = 1.0
            elif model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_TENDON:
                start, count = model.tendon_adr[target], model.tendon_num[target]
                for w in range(start, start + count):
                    ctrl_map[row, column[int(model.wrap_objid[w])]] = model.wrap_prm[w]
            else:
                raise ValueError(f"actuator {model.actuator(a).name}: unsupported transmission")
        lower = model.jnt_range[joints, 0].copy()
        upper = model.jnt_range[joints, 1].copy()
        limited = model.jnt_limited[joints].astype(bool)
        lower[~limited], upper[~limited] = -np.pi, np.pi
        for name, (lo, hi) in spec.limit_overrides.items():
            lower[names.index(name)], upper[names.index(name)] = lo, hi
        site = lambda n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, HAND_PREFIX + n)  # noqa: E731
        keypoints = [site(f"kp_{f.name}_tip") for f in spec.fingers] + [
            site(f"kp_{f.name}_middle") for f in spec.fingers
        ]
        finger_geoms = []
        for finger in spec.fingers:
            bodies = {
                mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, HAND_PREFIX + b)
                for b in finger.contact_bodies
            }
            finger_geoms.append(
                frozenset(
                    g
                    for g in range(model.ngeom)
                    if model.geom_bodyid[g] in bodies and _collides(model, g)
                )
            )
        robot_geoms = frozenset(
            g
            for g in range(model.ngeom)
            if model.body(model.geom_bodyid[g]).name.startswith(ARM_PREFIX) and _collides(model, g)
        )
        return RobotIndex(
            joint_names=names,
            qpos_adr=qpos_adr,
            dof_adr=dof_adr,
            num_arm=num_arm,
            actuator_ids=np.array(actuators),
            ctrl_map=ctrl_map,
            lower=lower,
            upper=upper,
            keypoint_sites=np.array(keypoints),
            palm_site=site("palm_center"),
            finger_geoms=tuple(finger_geoms),
            robot_geoms=robot_geoms,
        )


def _collides(model: mujoco.MjModel, geom: int) -> bool:
    return bool(model.geom_contype[geom] or model.geom_conaffinity[geom])
