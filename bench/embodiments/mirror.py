"""A left embodiment from a right one: the mirror image of its scene, on the left hand model.

The left scene is the right one reflected through the table's x-z plane (M = diag(1, −1, 1)):
the arm base at (x, −y, z), the object spot and the workspace reflected. The arm is the same
(not mirrored) arm; the hand is the left model, and everything the spec says about the hand is
carried over through the map G that takes the right model's geometry onto the left one's in
the hand's root frame, ``x_L = M_G x_R + t_G`` (``M_G`` a reflection):

* Menagerie's left Shadow and Allegro hands are the right ones reflected through their root's
  x-z plane (G = diag(1, −1, 1), t_G = 0, found to 1e-16 m over every body at zero joints);
  the left LEAP hand's palm is its right palm reflected through the palm's x-z plane and
  shifted, and its finger links are the right ones (G fitted on the palm's collision boxes).
* Mount: with the hand's geometry reflected through a plane of the flange frame, the left
  root sits at the right root's orientation, shifted by ``−R_mount t_G``.
* The palm site and the fingertip pads: the right ones mapped by G (a frame's columns
  ``M_G R diag(−1, 1, 1)``: y and z reflected, x = y × z), in the left bodies' frames; a finger
  link whose geometry is the right one's keeps its pad offset.
* Hand joints: a joint whose axis is reflected (a mirrored hinge turns about −M a) keeps its
  angles; one whose axis is not is negated (Allegro's finger abduction). ``home_hand`` is
  carried over by joint name with those signs.
* Home: the arm pose (IK, :func:`bench.embodiments.home._solve_home`) putting the palm site at
  the mirror image of the right home's palm pose.

``python -m bench.embodiments.mirror leap_ur5e leap_ur5e_left`` writes
``conf/embodiment/leap_ur5e_left.yaml`` and prints the fit residuals.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np
import yaml

from bench.embodiments.home import _collisions, _home_q, _robot_model, _solve_home
from bench.embodiments.ik import PalmIK
from bench.embodiments.menagerie import model_file
from bench.embodiments.spec import MIRROR, EmbodimentSpec, FingerSpec, mirrored_frame
from bench.paths import CONF_DIR

EXACT_MIRROR_TOLERANCE = 1e-6
"""Largest body-origin mismatch (m) for the left model to count as the right one reflected."""


@dataclass(frozen=True)
class HandMirror:
    """The map between a right hand model and its left one (module docstring).

    Attributes:
        reflection: M_G (3, 3), det −1, in the hand's root frame.
        offset: t_G (3,), m.
        residual: Largest fit residual (m) over the points it was fitted on.
        rename: Right body or joint name → left name.
        joint_signs: Left joint name → +1 (same angles) or −1 (negated).
    """

    reflection: np.ndarray
    offset: np.ndarray
    residual: float
    rename: dict[str, str]
    joint_signs: dict[str, float]

    def point(self, p: np.ndarray) -> np.ndarray:
        return self.reflection @ p + self.offset

    def frame(self, rotation: np.ndarray) -> np.ndarray:
        return mirrored_frame(rotation, self.reflection)


def _pose(data: mujoco.MjData, body: str) -> tuple[np.ndarray, np.ndarray]:
    return data.body(body).xpos.copy(), data.body(body).xmat.reshape(3, 3).copy()


def _renamed(right: mujoco.MjModel, left: mujoco.MjModel, kind: mujoco.mjtObj) -> dict[str, str]:
    """Right name → left name: the same name, or the ``rh_`` → ``lh_`` prefix (Shadow)."""
    count = right.nbody if kind == mujoco.mjtObj.mjOBJ_BODY else right.njnt
    names = {}
    for i in range(count):
        name = mujoco.mj_id2name(right, kind, i)
        for candidate in (name, "lh_" + name[3:] if name.startswith("rh_") else None):
            if candidate and mujoco.mj_name2id(left, kind, candidate) >= 0:
                names[name] = candidate
                break
    return names


def _improper_fit(source: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """The reflection M_G and offset t_G minimising Σ‖M_G s + t_G − t‖² (Kabsch on M s)."""
    mirrored = source @ MIRROR
    s0, t0 = mirrored.mean(0), target.mean(0)
    u, _, vt = np.linalg.svd((mirrored - s0).T @ (target - t0))
    fix = np.diag([1.0, 1.0, np.sign(np.linalg.det(vt.T @ u.T))])
    rotation = vt.T @ fix @ u.T
    reflection = rotation @ MIRROR
    offset = t0 - reflection @ source.mean(0)
    return reflection, offset, float(np.abs(source @ reflection.T + offset - target).max())


def _hand_models(
    spec: EmbodimentSpec, left_file: str, root: str | None
) -> tuple[mujoco.MjModel, mujoco.MjModel]:
    """The right hand model of ``spec`` and the left one, ``left_file`` in the same Menagerie
    folder (or an MJCF path when the hand has no Menagerie folder)."""
    path = lambda file: model_file(spec.hand_robot, file, root) if spec.hand_robot else Path(file)  # noqa: E731
    return tuple(mujoco.MjModel.from_xml_path(str(path(f))) for f in (spec.hand_file, left_file))


def hand_mirror(spec: EmbodimentSpec, left_file: str, root: str | None = None) -> HandMirror:
    """The map from ``spec``'s hand model to the left model ``left_file`` of its robot folder."""
    right, left = _hand_models(spec, left_file, root)
    bodies = _renamed(right, left, mujoco.mjtObj.mjOBJ_BODY)
    joints = _renamed(right, left, mujoco.mjtObj.mjOBJ_JOINT)
    d_right, d_left = mujoco.MjData(right), mujoco.MjData(left)
    mujoco.mj_kinematics(right, d_right)
    mujoco.mj_kinematics(left, d_left)
    names = [n for n in bodies if n != "world"]
    source = np.array([d_right.body(n).xpos for n in names])
    target = np.array([d_left.body(bodies[n]).xpos for n in names])
    reflection, offset = MIRROR, np.zeros(3)
    residual = float(np.abs(source @ MIRROR - target).max())
    if residual > EXACT_MIRROR_TOLERANCE:  # not a reflection of the whole hand: fit the palm's
        palm, palm_left = right.body(spec.palm_body).id, left.body(bodies[spec.palm_body]).id
        boxes = [
            g
            for g in range(right.ngeom)
            if right.geom_bodyid[g] == palm and right.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
        ]
        boxes_left = [
            g
            for g in range(left.ngeom)
            if left.geom_bodyid[g] == palm_left and left.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
        ]
        points, points_left = d_right.geom_xpos[boxes], d_left.geom_xpos[boxes_left]
        reflection, offset, residual = _improper_fit(points, points_left)
        snapped = np.round(reflection)
        if np.abs(reflection - snapped).max() < 0.01:  # an axis reflection, up to the fit's noise
            reflection = snapped
            offset = (points_left - points @ reflection.T).mean(0)
            residual = float(np.abs(points @ reflection.T + offset - points_left).max())
    signs = {}
    for name, left_name in joints.items():
        axis_right = d_right.xaxis[right.joint(name).id]
        axis_left = d_left.xaxis[left.joint(left_name).id]
        # a reflected hinge turns about −M_G a: the same angle is the mirror image's motion
        signs[left_name] = 1.0 if axis_left @ (-reflection @ axis_right) > 0 else -1.0
    return HandMirror(reflection, offset, residual, {**bodies, **joints}, signs)


def _link_geometry(model: mujoco.MjModel, body: str) -> list[tuple]:
    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == model.body(body).id]
    return [
        (
            int(model.geom_type[g]),
            tuple(np.round(model.geom_pos[g], 6)),
            tuple(np.round(model.geom_quat[g], 6)),
        )
        for g in geoms
    ]


def _clean(values) -> tuple[float, ...]:
    """Rounded to 1e-6 (the fits' precision), without negative zeros."""
    return tuple(round(float(v), 6) + 0.0 for v in values)


def left_spec(
    spec: EmbodimentSpec, name: str, left_file: str = "left_hand.xml", root: str | None = None
) -> tuple[EmbodimentSpec, HandMirror]:
    """The left embodiment ``name`` mirroring the right ``spec`` (module docstring)."""
    mirror = hand_mirror(spec, left_file, root)
    right, left = _hand_models(spec, left_file, root)
    d_right, d_left = mujoco.MjData(right), mujoco.MjData(left)
    mujoco.mj_kinematics(right, d_right)
    mujoco.mj_kinematics(left, d_left)
    rename = mirror.rename.get

    def carried(body: str, local: np.ndarray) -> np.ndarray:
        """A point in right ``body``'s frame, mapped by G into the left body's frame."""
        pos, rot = _pose(d_right, body)
        pos_left, rot_left = _pose(d_left, rename(body))
        return rot_left.T @ (mirror.point(pos + rot @ local) - pos_left)

    fingers = []
    for finger in spec.fingers:
        same_link = _link_geometry(right, finger.tip_body) == _link_geometry(
            left, rename(finger.tip_body)
        )
        offset = (
            np.asarray(finger.tip_offset)
            if same_link
            else carried(finger.tip_body, np.asarray(finger.tip_offset))
        )
        fingers.append(
            FingerSpec(
                name=finger.name,
                tip_body=rename(finger.tip_body),
                tip_offset=_clean(offset),
                middle_body=rename(finger.middle_body),
                contact_bodies=tuple(rename(b) for b in finger.contact_bodies),
            )
        )
    palm_pos, palm_rot = _pose(d_right, spec.palm_body)
    site_rot = np.zeros(9)
    mujoco.mju_quat2Mat(site_rot, np.asarray(spec.palm_quat))
    site_pos = palm_pos + palm_rot @ np.asarray(spec.palm_offset)
    left_pos, left_rot = _pose(d_left, rename(spec.palm_body))
    palm_offset = left_rot.T @ (mirror.point(site_pos) - left_pos)
    palm_frame = left_rot.T @ mirror.frame(palm_rot @ site_rot.reshape(3, 3))
    palm_quat = np.zeros(4)
    mujoco.mju_mat2Quat(palm_quat, palm_frame.ravel())
    mount_rot = np.zeros(9)
    mujoco.mju_quat2Mat(mount_rot, np.asarray(spec.mount_quat))
    mount_pos = np.asarray(spec.mount_pos) - mount_rot.reshape(3, 3) @ mirror.offset
    hand_joints = [left.joint(j).name for j in range(left.njnt)]
    right_joints = [right.joint(j).name for j in range(right.njnt)]
    by_left = {v: k for k, v in mirror.rename.items()}
    home_hand = None
    if spec.home_hand is not None:
        home_hand = _clean(
            mirror.joint_signs[j] * spec.home_hand[right_joints.index(by_left[j])]
            for j in hand_joints
        )
    (x_lo, x_hi), (y_lo, y_hi) = spec.workspace
    base = np.zeros(9)
    mujoco.mju_quat2Mat(base, np.asarray(spec.base_quat))
    base_quat = np.zeros(4)
    mujoco.mju_mat2Quat(base_quat, (MIRROR @ base.reshape(3, 3) @ MIRROR).ravel())
    mirrored = replace(
        spec,
        name=name,
        hand_file=left_file,
        mount_pos=_clean(mount_pos),
        base_pos=_clean(MIRROR @ np.asarray(spec.base_pos)),
        base_quat=_clean(base_quat),
        home_arm=None,
        home_hand=home_hand,
        fingers=tuple(fingers),
        palm_body=rename(spec.palm_body),
        palm_offset=_clean(palm_offset),
        palm_quat=_clean(palm_quat),
        fingertip_span=None,
        object_xy=_clean((spec.object_xy[0], -spec.object_xy[1])),
        workspace=(_clean((x_lo, x_hi)), _clean((-y_hi, -y_lo))),
        collision_excludes=tuple(
            (rename(a) or a, rename(b) or b) for a, b in spec.collision_excludes
        ),
        limit_overrides={rename(j) or j: r for j, r in spec.limit_overrides.items()},
        calibration=None,
        side="left",
    )
    return replace(mirrored, home_arm=_mirrored_home(spec, mirrored, root)), mirror


def _mirrored_home(
    right: EmbodimentSpec, left: EmbodimentSpec, root: str | None
) -> tuple[float, ...]:
    """The left arm pose whose palm site is at the mirror image of the right home's.

    IK starts from the right home with every pattern of arm-joint signs; of the collision-free
    solutions the one whose joint magnitudes are nearest the right home's is kept (a mirrored
    arm pose moves each joint as far from its limits as the right one does).
    """
    model, index = _robot_model(right, root)
    data = mujoco.MjData(model)
    hand = (
        np.zeros(index.num_joints - index.num_arm) if right.home_hand is None else right.home_hand
    )
    data.qpos[index.qpos_adr] = np.concatenate([np.asarray(right.home_arm), np.asarray(hand)])
    mujoco.mj_kinematics(model, data)
    site = data.site(int(index.palm_site))
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, mirrored_frame(site.xmat.reshape(3, 3)).ravel())
    target = MIRROR @ site.xpos
    left_model, left_index = _robot_model(left, root)
    ik = PalmIK(left_model, left_index)
    qpos = np.zeros(left_model.nq)
    qpos[left_index.qpos_adr] = _home_q(left, left_index)
    arm = left_index.qpos_adr[: left_index.num_arm]
    magnitudes = np.abs(np.asarray(right.home_arm))
    found = []
    for signs in itertools.product((1.0, -1.0), repeat=left_index.num_arm):
        qpos[arm] = np.asarray(signs) * np.asarray(right.home_arm)
        result = ik.solve(qpos.copy(), target, quat, iterations=400)
        q = qpos.copy()
        q[arm] = result.arm_q
        if result.converged and not _collisions(left_model, q):
            wrapped = (result.arm_q + np.pi) % (2 * np.pi) - np.pi
            found.append(
                (float(np.sum((np.abs(wrapped) - magnitudes) ** 2)), result.arm_q.tolist())
            )
    if not found:
        return tuple(_solve_home(left, root, target=target, quat=quat))
    return tuple(round(float(q), 4) + 0.0 for q in min(found)[1])


def spec_yaml(spec: EmbodimentSpec, header: str) -> str:
    """``spec`` as an embodiment YAML (every field, in the built-ins' order), after ``header``."""
    order = [
        line.split(":")[0]
        for line in (CONF_DIR / "embodiment" / "leap_ur5e.yaml").read_text().splitlines()
        if line and line[0].isalpha()
    ]

    def flow(value) -> str:
        text = yaml.safe_dump(_plain(value), default_flow_style=True, width=200)
        return text.removesuffix("...\n").strip()

    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    for key in order:
        if key == "menagerie_root":
            lines.append("menagerie_root: null")
        elif key == "fingers":
            lines.append("fingers:")
            for finger in spec.fingers:
                lines.append(f"  - name: {finger.name}")
                for field in ("tip_body", "tip_offset", "middle_body", "contact_bodies"):
                    lines.append(f"    {field}: {flow(getattr(finger, field))}")
        else:
            lines.append(f"{key}: {flow(getattr(spec, key))}")
    return "\n".join(lines) + "\n"


def _plain(value):
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m bench.embodiments.mirror", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("right", help="a registered right embodiment (leap_ur5e) or its YAML file")
    parser.add_argument("name", help="the left embodiment's name, e.g. leap_ur5e_left")
    parser.add_argument(
        "--hand-file", default="left_hand.xml", help="the left model in the hand's Menagerie folder"
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="YAML to write (default: conf/embodiment/<name>.yaml)",
    )
    args = parser.parse_args(argv)
    from bench.embodiments import EMBODIMENTS
    from bench.embodiments.config import spec_from_file
    from bench.embodiments.home import with_home
    from bench.errors import BenchError

    try:
        path = Path(args.right)
        right = (
            with_home(spec_from_file(path))
            if path.suffix == ".yaml"
            else EMBODIMENTS.get(args.right)
        )
        spec, mirror = left_spec(right, args.name, args.hand_file)
    except BenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    header = (
        f"Left {right.name}: its scene mirrored (x-z plane of the table) on the left hand model\n"
        f"{args.hand_file}, written by `python -m bench.embodiments.mirror {args.right} {args.name}`\n"
        f"(bench/embodiments/mirror.py says how each field is carried over). Hand map G:\n"
        f"reflection {(np.round(mirror.reflection, 6) + 0.0).tolist()}, offset "
        f"{(np.round(mirror.offset, 6) + 0.0).tolist()} m,\n"
        f"fit residual {mirror.residual * 1000:.2f} mm; negated joints: {[j for j, s in mirror.joint_signs.items() if s < 0] or 'none'}."
    )
    out = args.out or CONF_DIR / "embodiment" / f"{args.name}.yaml"
    out.write_text(spec_yaml(spec, header))
    print(f"wrote {out} (fit residual {mirror.residual * 1000:.2f} mm)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
