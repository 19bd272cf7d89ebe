"""Forward kinematics and Jacobians of an embodiment's keypoints, on its own MjData.

Retargeters evaluate the robot's keypoints ``f_k(q)`` (fingertips then middles, as the
embodiment declares them) and their Jacobians ``J_k = ∂f_k/∂q`` with MuJoCo
(``mj_kinematics``, then ``mj_comPos`` and ``mj_jacSite`` for Jacobians), without stepping any
physics. ``mj_comPos`` runs only when a Jacobian is asked for at a new q: a Gauss-Newton line
search evaluates f at several trial points and differentiates at one. Setting the q the data
already holds (a frame's warm start is the previous frame's last accepted iterate) reruns no
kinematics.

The palm correspondence (:mod:`bench.embodiments.calibration`), the robot frame that stands for
the human palm frame, is the palm site's frame composed with the calibrated offset C = (t, R_c):
p_corr = p_palm + R_palm t, R_corr = R_palm R_c; its origin's Jacobian is that of a point fixed
to the palm body (``mj_jac``).
"""

from __future__ import annotations

import mujoco
import numpy as np

from bench.embodiments.calibration import PalmCorrespondence, load_calibration
from bench.embodiments.compose import RobotIndex
from bench.embodiments.spec import EmbodimentSpec


def as_slice(addresses: np.ndarray) -> slice | np.ndarray:
    """``addresses`` as a slice where they are consecutive (indexing with it is a cheap view)."""
    if len(addresses) and np.array_equal(addresses, addresses[0] + np.arange(len(addresses))):
        return slice(int(addresses[0]), int(addresses[0]) + len(addresses))
    return addresses


class RobotKinematics:
    """Keypoint and palm kinematics of one embodiment inside a compiled model.

    Args:
        model: A compiled scene model (the object's free joint is left at qpos0).
        index: The embodiment's addresses in ``model``.
        spec: The embodiment spec.
    """

    def __init__(self, model: mujoco.MjModel, index: RobotIndex, spec: EmbodimentSpec):
        self.model = model
        self.index = index
        self.spec = spec
        self.data = mujoco.MjData(model)
        self._qpos = as_slice(index.qpos_adr)
        # views of the MjData buffers, made once: each attribute access builds a new array
        self._qpos_view = self.data.qpos[self._qpos] if isinstance(self._qpos, slice) else None
        self._site_xpos = self.data.site_xpos
        self._com_current = False
        self._q_set: bytes | None = None  # the q (as bytes) whose frames the data holds
        self._keypoint_jacs = np.zeros((len(index.keypoint_sites), 3, model.nv))
        self._site_jacs_buffer: dict[int, np.ndarray] = {}
        self._dofs_of: dict[tuple[int | None, ...], np.ndarray] = {}
        self._keypoint_sites = np.asarray(index.keypoint_sites, dtype=np.intp)
        self._correspondence: PalmCorrespondence | None = None
        self._corr_offset = self._corr_rotation = self._corr_jac = np.zeros(0)
        self._palm_body = -1
        self._site_jacs = [
            (int(site), jac)
            for site, jac in zip(self._keypoint_sites, self._keypoint_jacs, strict=True)
        ]

    @property
    def num_joints(self) -> int:
        return self.index.num_joints

    def set_q(self, q: np.ndarray) -> None:
        """Puts the robot at joint angles ``q`` (arm then hand) and updates its frames."""
        key = np.asarray(q, float).tobytes()
        if key == self._q_set:
            return
        self._q_set = key
        if self._qpos_view is None:
            self.data.qpos[self._qpos] = q
        else:
            self._qpos_view[:] = q
        mujoco.mj_kinematics(self.model, self.data)
        self._com_current = False

    def _update_com(self) -> None:
        """``mj_comPos`` (subtree centres of mass, ``cdof``) at the current q, once per q."""
        if not self._com_current:
            mujoco.mj_comPos(self.model, self.data)
            self._com_current = True

    def keypoints(self, q: np.ndarray) -> np.ndarray:
        """``f(q)``: robot keypoints (N, 3), fingertips then middles."""
        self.set_q(q)
        return self._site_xpos.take(self._keypoint_sites, axis=0)

    def site_jacobians(self, sites: np.ndarray, joints: slice = slice(None)) -> np.ndarray:
        """Position Jacobians (S, 3, k) of ``sites`` w.r.t. the k robot joints ``joints``, at the
        current q (last set)."""
        self._update_com()
        jacobians = self._site_jacs_buffer.get(len(sites))
        if jacobians is None:  # mj_jacSite overwrites every entry: one buffer per size will do
            jacobians = self._site_jacs_buffer[len(sites)] = np.zeros(
                (len(sites), 3, self.model.nv)
            )
        for site, jac in zip(sites, jacobians, strict=True):
            mujoco.mj_jacSite(self.model, self.data, jac, None, int(site))
        return jacobians[:, :, self._dofs(joints)]  # fancy indexing: a copy

    def _dofs(self, joints: slice) -> np.ndarray:
        """The dof addresses of the robot joints ``joints`` (made once per slice)."""
        key = (joints.start, joints.stop, joints.step)
        dofs = self._dofs_of.get(key)
        if dofs is None:
            dofs = self._dofs_of[key] = np.asarray(self.index.dof_adr)[joints]
        return dofs

    def keypoint_jacobians(self, joints: slice = slice(None)) -> np.ndarray:
        """``J(q)`` (N, 3, k) w.r.t. the k robot joints ``joints``, at the current q (last set)."""
        self._update_com()
        for site, jac in self._site_jacs:
            mujoco.mj_jacSite(self.model, self.data, jac, None, site)
        return self._keypoint_jacs[:, :, self._dofs(joints)]  # fancy indexing: a copy

    def keypoints_and_jacobians(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``f(q)`` (N, 3) and ``J(q)`` (N, 3, n)."""
        return self.keypoints(q), self.keypoint_jacobians()

    def palm_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Palm-site position (3,) and rotation matrix (3, 3) at ``q``."""
        self.set_q(q)
        site = self.index.palm_site
        return self.data.site_xpos[site].copy(), self.data.site_xmat[site].reshape(3, 3).copy()

    @property
    def correspondence(self) -> PalmCorrespondence:
        """The embodiment's palm calibration (loaded on first use).

        Raises:
            CalibrationError: it is missing, malformed or another embodiment's.
        """
        if self._correspondence is None:
            self._correspondence = load_calibration(self.spec)
            self._corr_offset = np.asarray(self._correspondence.position, float)
            self._corr_rotation = self._correspondence.rotation
            self._corr_jac = np.zeros((3, self.model.nv))
            self._palm_body = int(self.model.site_bodyid[self.index.palm_site])
        return self._correspondence

    def correspondence_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Position (3,) and rotation (3, 3) of the palm-correspondence frame at ``q``."""
        self.correspondence  # noqa: B018 (loads the calibration once)
        palm, rotation = self.palm_pose(q)
        return palm + rotation @ self._corr_offset, rotation @ self._corr_rotation

    def correspondence_point(self, q: np.ndarray) -> np.ndarray:
        """The correspondence origin p_palm + R_palm t (3,) at ``q``."""
        self.correspondence  # noqa: B018 (loads the calibration once)
        self.set_q(q)
        site = self.index.palm_site
        return (
            self.data.site_xpos[site] + self.data.site_xmat[site].reshape(3, 3) @ self._corr_offset
        )

    def correspondence_jacobian(self, joints: slice = slice(None)) -> np.ndarray:
        """Position Jacobian (3, k) of the correspondence origin w.r.t. the k robot joints
        ``joints``, at the current q (last set)."""
        self._update_com()
        site = self.index.palm_site
        point = (
            self.data.site_xpos[site] + self.data.site_xmat[site].reshape(3, 3) @ self._corr_offset
        )
        mujoco.mj_jac(self.model, self.data, self._corr_jac, None, point, self._palm_body)
        return self._corr_jac[:, self._dofs(joints)]

    def palm_moves_with(self, joints: slice) -> bool:
        """Whether any of the robot joints ``joints`` is an ancestor of the palm body (Shadow's
        wrist joints are hand joints; LEAP's and Allegro's palms move with the arm only)."""
        dofs = set(self._dofs(joints).tolist())
        body = int(self.model.site_bodyid[self.index.palm_site])
        while body > 0:
            start, count = self.model.body_dofadr[body], self.model.body_dofnum[body]
            if dofs.intersection(range(start, start + count)):
                return True
            body = int(self.model.body_parentid[body])
        return False
