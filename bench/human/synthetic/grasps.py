"""Grasp synthesis against the real-size YCB surfaces.

Human demonstrations are at human scale, so grasps are planned on the real
mesh (metres) in the object's rest frame: the YCB model frame turned into the
orientation the object rests in on the table (``rest_orientation``), its origin
``rest_height`` above the table.

Distance queries use a signed-distance grid per object (2 mm spacing, 3 cm
margin), built once and kept in memory: dense surface samples (about 1 mm apart)
are rasterised and an exact Euclidean distance transform gives every node its
distance; nodes within 4 mm of the surface are refined with a k-d tree over the
samples. Far from the surface the sign comes from a flood fill from the grid
boundary around the (dilated) rasterised surface, which seals the small holes
of the non-watertight scans (tomato_soup_can, mustard, mug, drill, ...); next to
it, from ``(p − s)·n_s`` for the nearest sample ``s`` with outward face normal
``n_s`` (this agrees with the generalised winding number on about 99.5 % of
points 0.5-4 mm from the surface, open scans included). Queries interpolate the grid
trilinearly; the table is the plane ``z = −rest_height``.

A grasp is found by rejection sampling per object family (``ObjectSpec.shape``):

* cylinders: a ``power_wrap`` (palm against the side, fingers horizontal around
  it, thumb up; 85 % of the candidates for tall ones, if 14 cm fit) at a random height and
  azimuth, else a ``top`` grasp; thin-walled ones (the bowl) a ``rim_pinch``;
* boxes: a ``lateral`` (palm on a side face, tall boxes only) or ``top`` (palm
  down) grip across one of the horizontal box axes;
* small objects: a ``pinch`` (thumb against index) or a ``tripod`` (thumb against index
  and middle), half each, across the narrowest horizontal chord under a random
  upward-facing surface point near the centre of mass, the palm tilted up to 46° from
  straight down.

Except for the wrap, the grasp is a thumb-against-index-and-middle opposition (thumb
against index alone for the pinch), the fingers that take no part curling into the palm:
the hand opens on the joint-space line from a spread pose (thumb and index
15 cm apart) to a pinch, 2.5 cm wider than the chord to grip, and is turned so
that its thumb -> index axis at that chord's width lies along the chord, the
tip midpoint on the chord's centre, the palm normal as close to the wanted one
(down, or horizontal for lateral) as that allows.

Each candidate puts the pre-shaped hand far out along its palm normal and moves
it in until the palm (8 mm margin, 5 mm from the table) or a finger (3 mm) would
touch, or (pinches) its anchor reaches the chord's centre: the final approach.
Each grasp draws a DIP/PIP ratio per finger from 0.5-1.0 (free motion averages 2/3 with a
spread across people and tasks) for its preshape and closed pose. Each finger then closes:
its free joints move linearly towards the closed pose
until one of its bones touches the object or the table (signed distance
≤ 1 mm, refined on a fine sweep so it never penetrates), the joints proximal
to that bone freeze and the distal ones go on. A candidate is kept when the
thumb tip and another finger, its tip touching too, touch the object on opposing
faces (normals ``n_t·n_f < −0.2``) with the centre of mass between them (its
projection on the contact segment inside it; thin-walled objects are held by the
wall instead),
nothing penetrates deeper than 2 mm, and some object yaw puts the wrist on the
robot's side (table frame: the robot at the origin facing +x, the wrist within
±60° of −x from the object, the palm facing +x or down).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Literal

import numpy as np
import trimesh
from scipy import ndimage
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from bench.errors import DataFormatError
from bench.human.synthetic.hand_model import (
    CHAIN_NAMES,
    NUM_CHAINS,
    NUM_JOINTS,
    HandModel,
    chain_joints,
    clip_joints,
    couple_dip,
    segment_points,
)
from bench.objects import (
    center_of_mass_offset,
    load_mesh,
    object_spec,
    rest_height,
    rest_orientation,
)

GraspType = Literal["power_wrap", "lateral", "top", "pinch", "tripod", "rim_pinch"]

SDF_SPACING = 0.002
"""Signed-distance grid spacing, m."""
SDF_MARGIN = 0.03
"""Grid margin around the mesh bounds, m; farther points get a distance bound."""
CONTACT_TOL = 0.001
"""A bone touches a surface when its signed distance is at most this, m."""
PENETRATION_TOL = 0.002
"""Deepest accepted penetration of a finger bone in the final grasp, m."""
PALM_MARGIN = 0.008
"""Clearance of the palm from the object during the approach, m."""
FINGER_MARGIN = 0.003
"""Clearance of the pre-shaped fingers from object and table during the approach, m."""
MAX_ATTEMPTS = 80
"""Grasp candidates tried per grasp (the 20 objects need 1-10 on average)."""
BONE_SAMPLES = 8
"""Points per finger bone in collision queries (≤ 6.5 mm apart)."""

_COARSE_STEPS = 48
_FINE_STEPS = 8
_FREEZE = (
    ((0, 1), (0, 1, 2), (0, 1, 2, 3)),  # thumb: a CMC-bone contact freezes the CMC, ...
    ((0, 1), (0, 1, 2, 3), (0, 1, 2, 3)),  # fingers: a proximal contact freezes the MCP
)
"""Joints (chain-local) frozen when bone 0, 1 or 2 of a chain touches."""


def _pose(thumb: tuple[float, ...], *fingers: tuple[float, float, float]) -> np.ndarray:
    """A joint vector from thumb angles and (MCP abd, MCP flex, PIP) per finger (DIP = 2/3 PIP)."""
    q = np.zeros(NUM_JOINTS)
    q[0:4] = thumb
    for chain, (abd, mcp, pip) in enumerate(fingers, start=1):
        q[4 * chain : 4 * chain + 3] = abd, mcp, pip
    return couple_dip(q)


_WRAP_PRE = _pose(
    (-0.40, 0.00, 0.10, 0.10),
    (0.03, 0.20, 0.25),
    (0.0, 0.20, 0.25),
    (-0.03, 0.20, 0.25),
    (-0.06, 0.20, 0.25),
)
"""Power-wrap pre-shape: fingers slightly curled, thumb in the palm plane out of the way."""
_WRAP_END = _pose(
    (0.40, 1.10, 0.80, 0.90),
    (0.03, 1.60, 1.90),
    (0.0, 1.60, 1.90),
    (-0.03, 1.60, 1.90),
    (-0.06, 1.60, 1.90),
)
_PINCH = _pose(
    (-0.06, 0.55, 0.22, 0.08),
    (0.0, 0.70, 0.70),
    (-0.05, 0.75, 0.75),
    (-0.05, 0.9, 1.0),
    (-0.08, 0.9, 1.0),
)
"""Thumb tip on index tip (1.8 mm apart at any size), middle beside the index."""
_SPREAD = _pose(
    (0.50, -0.30, -0.10, 0.0),
    (0.05, 0.0, 0.1),
    (-0.05, 0.05, 0.1),
    (-0.05, 0.5, 0.6),
    (-0.08, 0.5, 0.6),
)
"""Thumb and index 15 cm apart (size 1); precision grasps open on the line _SPREAD -> _PINCH."""
_PRECISION_END = clip_joints(_PINCH + 0.5 * (_PINCH - _SPREAD))
_PRECISION_STEPS = np.linspace(0.0, 1.0, 101)
_TUCKED = (0.0, 1.45, 1.85)
"""(MCP abd, MCP flex, PIP) of a finger that takes no part in a precision grip: curled away."""
_GRIPPING: dict[str, tuple[int, ...]] = {
    "pinch": (0, 1),
    "tripod": (0, 1, 2),
    "top": (0, 1, 2),
    "lateral": (0, 1, 2),
    "rim_pinch": (0, 1, 2),
}
"""Chains that close onto the object in each precision grip (the others tuck)."""
DIP_RATIO_RANGE = (0.5, 1.0)
"""Range of the per-finger DIP/PIP ratio drawn per grasp (mean 2/3 in free motion)."""


def _tucked_closure(grasp_type: GraspType) -> np.ndarray:
    """_PRECISION_END with the fingers that take no part in ``grasp_type`` curled away."""
    closed = _PRECISION_END.copy()
    for chain in range(1, NUM_CHAINS):
        if chain not in _GRIPPING[grasp_type]:
            closed[4 * chain : 4 * chain + 3] = _TUCKED
    return couple_dip(closed)


@dataclass(frozen=True, kw_only=True, eq=False)
class ObjectGeometry:
    """Signed distance and shape facts of one object in its rest frame.

    The rest frame is the YCB model frame turned into the object's resting orientation
    (``bench.objects.rest_orientation``; identity for all but the clamp): same origin, z up,
    the table at ``z = −rest_height``. A point ``p`` of the rest frame is ``rest_rotationᵀ p``
    in the model frame.

    Attributes:
        name: YCB name.
        rest_rotation: (3, 3) rotation from the model frame to the rest frame.
        origin: Position of grid node (0, 0, 0).
        spacing: Grid spacing, m.
        values: (nx, ny, nz) signed distances at the nodes (negative inside).
        surface: (N, 3) surface samples.
        surface_normals: (N, 3) their outward normals.
        hull_vertices: (H, 3) vertices of the convex hull.
        rest_height: Height of the model origin above the table at rest.
        com: Centre of mass (convex-hull centroid).
        bounds: (2, 3) mesh bounds.
        solidity: Volume inside the mesh / volume of its convex hull.
    """

    name: str
    rest_rotation: np.ndarray
    origin: np.ndarray
    spacing: float
    values: np.ndarray
    surface: np.ndarray
    surface_normals: np.ndarray
    hull_vertices: np.ndarray
    rest_height: float
    com: np.ndarray
    bounds: np.ndarray
    solidity: float

    @property
    def height(self) -> float:
        return float(self.bounds[1, 2] - self.bounds[0, 2])

    @property
    def thin_walled(self) -> bool:
        """Hollow objects held by their wall (the bowl): solidity below 0.15."""
        return self.solidity < 0.15

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance to the object surface (negative inside); (…,) for (…, 3) points.

        Trilinear: ``Σ_{corners} w_x w_y w_z v`` with ``w = f − ⌊f⌋`` or ``1 − (f − ⌊f⌋)`` per
        axis, ``f`` the grid coordinates. Outside the grid: the value at the nearest grid
        point plus the distance to it.
        """
        points = np.asarray(points, dtype=float)
        shape = np.array(self.values.shape)
        f = (points - self.origin) / self.spacing
        clipped = np.clip(f, 0.0, shape - 1.0 - 1e-9)
        excess = np.linalg.norm(f - clipped, axis=-1) * self.spacing
        i0 = np.floor(clipped).astype(np.intp)
        w = clipped - i0
        flat = self.values.ravel()
        sx, sy = shape[1] * shape[2], shape[2]
        base = i0[..., 0] * sx + i0[..., 1] * sy + i0[..., 2]
        out = np.zeros(points.shape[:-1])
        for dx in (0, 1):
            wx = w[..., 0] if dx else 1.0 - w[..., 0]
            for dy in (0, 1):
                wxy = wx * (w[..., 1] if dy else 1.0 - w[..., 1])
                for dz in (0, 1):
                    wz = w[..., 2] if dz else 1.0 - w[..., 2]
                    out += wxy * wz * flat[base + dx * sx + dy * sy + dz]
        return out + excess

    def table_distance(self, points: np.ndarray) -> np.ndarray:
        """Height of ``points`` above the table (the object at rest)."""
        return np.asarray(points)[..., 2] + self.rest_height

    def normal(self, points: np.ndarray) -> np.ndarray:
        """Unit gradient of the signed distance (outward surface normal near the surface)."""
        points = np.asarray(points, dtype=float)
        eps = 0.5 * self.spacing
        grad = np.stack(
            [
                self.signed_distance(points + eps * e) - self.signed_distance(points - eps * e)
                for e in np.eye(3)
            ],
            axis=-1,
        )
        return grad / np.maximum(np.linalg.norm(grad, axis=-1, keepdims=True), 1e-12)

    def chord(
        self, point: np.ndarray, direction: np.ndarray, reach: float = 0.09, outer: bool = False
    ) -> tuple[float, float] | None:
        """Inside interval ``(lo, hi)`` of the line ``point + t·direction``, ``|t| ≤ reach``.

        Sampled at 1 mm.

        ``outer``: from the first to the last inside sample (the object's full extent, across
        any cavity); otherwise the run of inside samples that contains ``point``. None when the
        line misses the object (or, not ``outer``, when ``point`` is outside).
        """
        t = np.arange(-reach, reach + 1e-9, 0.001)
        inside = np.flatnonzero(self.signed_distance(point + t[:, None] * direction) < 0.0)
        if len(inside) == 0:
            return None
        if outer:
            return float(t[inside[0]]), float(t[inside[-1]])
        runs = np.split(inside, np.flatnonzero(np.diff(inside) != 1) + 1)
        centre = len(t) // 2
        run = next((r for r in runs if r[0] <= centre <= r[-1]), None)
        return None if run is None else (float(t[run[0]]), float(t[run[-1]]))


def _build_sdf(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(origin, values, samples, normals) of the signed-distance grid of ``mesh``.

    Nodes within 2 spacings of a surface sample get the exact distance to the nearest
    sample, signed by its normal where the node is next to the surface; every other node
    gets its Euclidean distance-transform distance, signed by a flood fill from the grid
    boundary (nodes it cannot reach are inside), which is robust far from the surface.
    """
    count = int(np.clip(mesh.area / 0.001**2, 20_000, 150_000))
    samples, faces = trimesh.sample.sample_surface(mesh, count, seed=0)
    normals = np.asarray(mesh.face_normals[faces])
    origin = mesh.bounds[0] - SDF_MARGIN
    shape = np.ceil((mesh.bounds[1] + SDF_MARGIN - origin) / SDF_SPACING).astype(int) + 1
    nodes = np.rint((samples - origin) / SDF_SPACING).astype(np.intp)
    marked = np.zeros(shape, dtype=bool)
    marked[tuple(nodes.T)] = True
    dist = ndimage.distance_transform_edt(~marked)
    shell = ndimage.binary_dilation(marked, structure=np.ones((3, 3, 3), dtype=bool))
    inside = ndimage.binary_fill_holes(shell) & ~shell
    values = np.where(inside, -dist, dist) * SDF_SPACING
    band = np.flatnonzero(dist <= 2.0)
    grid = origin + SDF_SPACING * np.stack(np.unravel_index(band, shape), axis=1)
    near_dist, near_idx = cKDTree(samples).query(grid)
    outward = np.einsum("ij,ij->i", grid - samples[near_idx], normals[near_idx]) >= 0.0
    outward = np.where(shell.ravel()[band], outward, ~inside.ravel()[band])
    values.ravel()[band] = np.where(outward, near_dist, -near_dist)
    return origin, values.astype(np.float32), samples, normals


@lru_cache(maxsize=32)
def object_geometry(name: str) -> ObjectGeometry:
    """The (cached) signed-distance grid and shape facts of object ``name``, in its rest frame."""
    mesh = load_mesh(name)
    rest = Rotation.from_quat(rest_orientation(name), scalar_first=True).as_matrix()
    rested = trimesh.Trimesh(mesh.vertices @ rest.T, mesh.faces, process=False)
    origin, values, samples, normals = _build_sdf(rested)
    hull = rested.convex_hull
    if hull.volume <= 0.0:
        raise DataFormatError(f"YCB mesh of {name} has no volume")
    solidity = np.count_nonzero(values < 0.0) * SDF_SPACING**3 / hull.volume
    return ObjectGeometry(
        name=name,
        rest_rotation=rest,
        origin=origin,
        spacing=SDF_SPACING,
        values=values,
        surface=samples,
        surface_normals=normals,
        hull_vertices=np.asarray(hull.vertices),
        rest_height=rest_height(name),
        com=rest @ center_of_mass_offset(name),
        bounds=np.asarray(rested.bounds),
        solidity=float(solidity),
    )


@dataclass(frozen=True, kw_only=True, eq=False)
class Grasp:
    """A grasp in the object's rest frame, with the object yaw it is demonstrated at.

    Attributes:
        grasp_type: Grasp family.
        wrist_pos: (3,) wrist position, rest frame.
        wrist_rot: (3, 3) wrist rotation, rest frame.
        preshape: (20,) joint angles before closing.
        paths: Per chain, (K, 4) joint waypoints of its closing motion (preshape first).
        contacts: Names of the chains touching the object in the final grasp.
        object_yaw: Rotation of the object about the table's z axis (rad) that puts the
            wrist on the robot's side.
        dip_ratios: (4,) DIP/PIP ratio of index, middle, ring and little finger.
    """

    grasp_type: GraspType
    wrist_pos: np.ndarray
    wrist_rot: np.ndarray
    preshape: np.ndarray
    paths: tuple[np.ndarray, ...]
    contacts: tuple[str, ...]
    object_yaw: float
    dip_ratios: np.ndarray

    @property
    def joints(self) -> np.ndarray:
        """(20,) joint angles of the final grasp."""
        return np.concatenate([path[-1] for path in self.paths])

    def closing_joints(self, fraction: np.ndarray) -> np.ndarray:
        """Joint angles at (T, 5) ``fraction`` ∈ [0, 1] of each chain's closing path; (T, 20).

        Column c is chain c's fraction. Every chain moves along its piecewise-linear path at
        constant joint-space speed, so ``fraction = 1`` is the final grasp and every pose
        lies on the swept path.
        """
        fraction = np.clip(np.asarray(fraction, dtype=float), 0.0, 1.0)
        out = np.zeros((len(fraction), NUM_JOINTS))
        for chain, path in enumerate(self.paths):
            steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
            arc = np.concatenate([[0.0], np.cumsum(steps)])
            if arc[-1] <= 0.0:
                out[:, chain_joints(chain)] = path[0]
                continue
            target = fraction[:, chain] * arc[-1]
            for j in range(4):
                out[:, 4 * chain + j] = np.interp(target, arc, path[:, j])
        return out


@dataclass(frozen=True, kw_only=True)
class _Candidate:
    """A hand placement to try: the wrist-frame ``anchor_hand`` goes onto ``anchor_object``.

    The hand then backs off along its palm normal to clear the object (down to
    ``min_depth``, the anchor's depth past its target) and closes from ``preshape``
    towards ``closed``.
    """

    grasp_type: GraspType
    rotation: np.ndarray
    anchor_hand: np.ndarray
    anchor_object: np.ndarray
    preshape: np.ndarray
    closed: np.ndarray
    min_depth: float


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _frame(palm_normal: np.ndarray, fingers: np.ndarray) -> np.ndarray:
    """Wrist rotation with x = ``palm_normal`` and z = ``fingers`` (made orthogonal)."""
    x = _unit(palm_normal)
    z = _unit(fingers - fingers.dot(x) * x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def _tilted_down(rng: np.random.Generator, max_tilt: float) -> np.ndarray:
    """−z tilted by up to ``max_tilt`` rad towards a random horizontal direction."""
    tilt, azimuth = rng.uniform(0.0, max_tilt), rng.uniform(-np.pi, np.pi)
    return np.array([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), -np.cos(tilt)])


def _jitter(pose: np.ndarray, rng: np.random.Generator, scale: float = 0.06) -> np.ndarray:
    return couple_dip(pose + rng.uniform(-scale, scale, NUM_JOINTS))


def _slab_centre(geom: ObjectGeometry, height: float) -> np.ndarray:
    """Centre of the horizontal bounding box of the surface samples within 5 mm of ``height``."""
    slab = geom.surface[np.abs(geom.surface[:, 2] - height) < 0.005]
    if len(slab) < 10:
        return geom.com[:2]
    return 0.5 * (slab[:, :2].min(axis=0) + slab[:, :2].max(axis=0))


@lru_cache(maxsize=32)
def _box_axes(geom: ObjectGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-area horizontal rectangle around the object: centre (2,) and axes (2, 2) as rows."""
    to_origin, _ = trimesh.bounds.oriented_bounds_2D(geom.surface[::10, :2])
    axes = to_origin[:2, :2]
    return -axes.T @ to_origin[:2, 2], axes


def _chord_of(
    geom: ObjectGeometry, point: np.ndarray, direction: np.ndarray, outer: bool
) -> tuple[np.ndarray, float] | None:
    """Centre and width of the object's chord through ``point`` along ``direction``."""
    interval = geom.chord(point, direction, outer=outer)
    if interval is None:
        return None
    lo, hi = interval
    return point + 0.5 * (lo + hi) * direction, hi - lo


def _wrap_candidate(
    geom: ObjectGeometry, hand: HandModel, rng: np.random.Generator
) -> _Candidate | None:
    """Power wrap: palm against the side, fingers (nearly) horizontal around it, thumb up.

    Along the fingers the object spans a chord; its thumb-side end is put 3.5-4.7 cm from the
    wrist (next to the thumb base) and the hand comes in along its palm normal.
    """
    low = geom.bounds[0, 2] + 0.05 * hand.size
    high = geom.bounds[1, 2] - 0.02 * hand.size
    if high <= low:
        return None
    height = rng.uniform(low, high)
    azimuth, roll, pitch = (
        rng.uniform(-np.pi, np.pi),
        rng.uniform(-0.35, 0.35),
        rng.uniform(0.0, 0.25),
    )
    palm = np.array(
        [np.cos(azimuth) * np.cos(pitch), np.sin(azimuth) * np.cos(pitch), -np.sin(pitch)]
    )
    level = _unit(np.cross(palm, [0.0, 0.0, 1.0]))
    rotation = _frame(palm, np.cos(roll) * level + np.sin(roll) * np.cross(level, palm))
    chord = _chord_of(geom, np.array([*_slab_centre(geom, height), height]), rotation[:, 2], True)
    if chord is None or chord[1] > 0.14 * hand.size:
        return None
    anchor, width = chord
    along = (0.035 + rng.uniform(0.0, 0.012)) * hand.size + 0.5 * width
    return _Candidate(
        grasp_type="power_wrap",
        rotation=rotation,
        anchor_hand=np.array([0.0, rng.uniform(-0.01, 0.015) * hand.size, along]),
        anchor_object=anchor,
        preshape=_jitter(_WRAP_PRE, rng),
        closed=_WRAP_END,
        min_depth=-0.03,
    )


@lru_cache(maxsize=8)
def _precision_path(size: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Aperture (S,), thumb -> index axis (S, 3) and tip midpoint (S, 3) on _SPREAD -> _PINCH.

    Wrist frame, at _PRECISION_STEPS of the linear joint path.
    """
    poses = _SPREAD + _PRECISION_STEPS[:, None] * (_PINCH - _SPREAD)
    kp = HandModel(size=size).local_keypoints(poses)
    axis = kp[:, 8] - kp[:, 4]
    aperture = np.linalg.norm(axis, axis=1)
    return aperture, axis / aperture[:, None], 0.5 * (kp[:, 8] + kp[:, 4])


def _align(src: tuple[np.ndarray, np.ndarray], dst: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """Rotation taking ``src[0]`` onto ``dst[0]``, ``src[1]`` as close as it can to ``dst[1]``."""

    def basis(primary: np.ndarray, secondary: np.ndarray) -> np.ndarray:
        e1 = _unit(primary)
        e2 = _unit(secondary - secondary.dot(e1) * e1)
        return np.stack([e1, e2, np.cross(e1, e2)], axis=1)

    return basis(*dst) @ basis(*src).T


def _opposition_candidate(
    hand: HandModel,
    rng: np.random.Generator,
    grasp_type: GraspType,
    chord: tuple[np.ndarray, float] | None,
    grip: np.ndarray,
    palm: np.ndarray,
) -> _Candidate | None:
    """Thumb against index and middle across ``chord`` (centre, width) along ``grip``.

    The hand opens 2.5 cm wider than the chord on the line _SPREAD -> _PINCH; it is turned so
    that its thumb -> index axis, where the aperture equals the chord, lies along ``grip``
    with the tip midpoint on the chord's centre and the palm normal as close to ``palm`` as
    that allows.
    """
    aperture, axes, midpoints = _precision_path(hand.size)
    if chord is None or chord[1] > aperture[0] - 0.03 * hand.size:
        return None
    centre, width = chord
    at_width = int(np.argmin(np.abs(aperture - width)))
    opened = int(np.argmin(np.abs(aperture - (width + 0.025 * hand.size))))
    preshape = _SPREAD + _PRECISION_STEPS[opened] * (_PINCH - _SPREAD)
    return _Candidate(
        grasp_type=grasp_type,
        rotation=_align((axes[at_width], np.array([1.0, 0.0, 0.0])), (grip, palm)),
        anchor_hand=midpoints[at_width],
        anchor_object=centre,
        preshape=_jitter(preshape, rng, 0.03),
        closed=_tucked_closure(grasp_type),
        min_depth=0.0 if grasp_type in ("pinch", "tripod", "rim_pinch") else -0.03,
    )


def _box_candidate(
    geom: ObjectGeometry, hand: HandModel, rng: np.random.Generator, grasp_type: GraspType
) -> _Candidate | None:
    """Lateral (palm on a side face) or top (palm down) grip across the object's full width.

    Boxes are gripped along one of their horizontal box axes, round objects in any direction.
    """
    centre, axes = _box_axes(geom)
    if object_spec(geom.name).shape == "box":
        grip = np.array([*(axes[rng.integers(2)] * rng.choice([-1.0, 1.0])), 0.0])
    else:
        angle = rng.uniform(-np.pi, np.pi)
        grip = np.array([np.cos(angle), np.sin(angle), 0.0])
    if grasp_type == "lateral":
        height = rng.uniform(geom.bounds[0, 2] + 0.35 * geom.height, geom.bounds[1, 2] - 0.02)
        side = np.cross([0.0, 0.0, 1.0], grip) * rng.choice([-1.0, 1.0])
        palm = _unit(side + np.array([0.0, 0.0, -rng.uniform(0.0, 0.3)]))
    else:
        height = geom.bounds[1, 2] - min(0.015, 0.4 * geom.height)
        palm = _tilted_down(rng, 0.35)
    chord = _chord_of(geom, np.array([*centre, height]), grip, True)
    return _opposition_candidate(hand, rng, grasp_type, chord, grip, palm)


def _pinch_candidate(
    geom: ObjectGeometry, hand: HandModel, rng: np.random.Generator, grasp_type: GraspType
) -> _Candidate | None:
    """Pinch across the narrowest horizontal chord under a random upward-facing surface point."""
    upper = (geom.surface_normals[:, 2] > 0.3) & (
        geom.surface[:, 2] > geom.bounds[0, 2] + 0.4 * geom.height
    )
    if grasp_type in ("pinch", "tripod"):
        upper &= np.linalg.norm(geom.surface[:, :2] - geom.com[:2], axis=1) < 0.06
    indices = np.flatnonzero(upper)
    if len(indices) == 0:
        return None
    k = indices[rng.integers(len(indices))]
    # The deepest point within 8 mm under the surface point (mid-wall for thin walls).
    depths = np.arange(0.0005, 0.008, 0.0005)
    column = geom.surface[k] - depths[:, None] * geom.surface_normals[k]
    dist = geom.signed_distance(column)
    if dist.min() >= 0.0:
        return None
    point = column[np.argmin(dist)]
    angles = np.arange(12) * np.pi / 12 + rng.uniform(0.0, np.pi / 12)
    dirs = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)
    chords = [_chord_of(geom, point, d, False) for d in dirs]
    widths = np.array([np.inf if c is None else c[1] for c in chords])
    if not np.isfinite(widths).any():
        return None
    pick = rng.choice(np.flatnonzero(widths <= 1.4 * widths.min()))
    sign = rng.choice([-1.0, 1.0])
    chord = chords[pick]
    return _opposition_candidate(
        hand, rng, grasp_type, chord, sign * dirs[pick], _tilted_down(rng, 0.8)
    )


def _hand_points(hand: HandModel, joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Palm points (P, 3) and finger bone points (15·BONE_SAMPLES, 3), wrist frame."""
    bones = segment_points(hand.local_keypoints(joints), BONE_SAMPLES).reshape(-1, 3)
    return hand.palm_points(), bones


def _place(geom: ObjectGeometry, hand: HandModel, cand: _Candidate) -> np.ndarray | None:
    """Wrist position after moving the pre-shaped hand in along its palm normal until it touches.

    Depth ``u`` puts the object anchor at ``anchor_hand + u·x`` in the wrist frame; the hand
    comes from ``u = 0.15`` m and stops before the first depth at which a palm point is within
    PALM_MARGIN or a bone point within FINGER_MARGIN of the object or the table.
    """
    palm, bones = _hand_points(hand, cand.preshape)
    depths = np.arange(0.15, cand.min_depth - 1e-9, -0.002)
    x = cand.rotation[:, 0]
    wrist = (cand.anchor_object - cand.rotation @ cand.anchor_hand)[None] - depths[:, None] * x
    palm_w = palm @ cand.rotation.T + wrist[:, None]
    bones_w = bones @ cand.rotation.T + wrist[:, None]
    clear_palm = np.minimum(geom.signed_distance(palm_w), geom.table_distance(palm_w) + 0.003)
    clear_bones = np.minimum(geom.signed_distance(bones_w), geom.table_distance(bones_w))
    collide = (clear_palm.min(axis=1) < PALM_MARGIN) | (clear_bones.min(axis=1) < FINGER_MARGIN)
    if collide[0]:
        return None
    first = np.argmax(collide) if collide.any() else len(depths)
    return wrist[first - 1]


def _bone_clearance(
    geom: ObjectGeometry,
    hand: HandModel,
    joints: np.ndarray,
    wrist_pos: np.ndarray,
    rot: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Per-bone minimum (object, table) signed distance for (S, 20) joints; two (S, 15) arrays."""
    keypoints = hand.keypoints(joints, wrist_pos, rot)
    points = segment_points(keypoints, BONE_SAMPLES)
    return geom.signed_distance(points).min(axis=-1), geom.table_distance(points).min(axis=-1)


def _close(
    geom: ObjectGeometry, hand: HandModel, wrist_pos: np.ndarray, rot: np.ndarray, cand: _Candidate
) -> tuple[np.ndarray, ...]:
    """Closes every chain onto the surfaces; per chain its (K, 4) joint waypoints."""
    q = cand.preshape.copy()
    free = np.ones(NUM_JOINTS, dtype=bool)
    moving = np.ones((NUM_CHAINS, 3), dtype=bool)
    done = np.zeros(NUM_CHAINS, dtype=bool)
    paths = [[q[chain_joints(c)].copy()] for c in range(NUM_CHAINS)]
    coarse = np.linspace(0.0, 1.0, _COARSE_STEPS + 1)
    for _stage in range(3):
        if done.all():
            break
        delta = (cand.closed - q) * free
        obj, table = _bone_clearance(geom, hand, q + coarse[1:, None] * delta, wrist_pos, rot)
        hits = (np.minimum(obj, table).reshape(-1, NUM_CHAINS, 3) <= CONTACT_TOL) & moving
        hit_any = hits.any(axis=2)  # (S, 5)
        # Per chain: the coarse interval [lo, hi] of the first touch, refined on a fine sweep.
        first = np.where(hit_any.any(axis=0), np.argmax(hit_any, axis=0), -1)
        lo = np.where(first >= 0, coarse[np.maximum(first, 0)], 1.0)
        hi = np.where(first >= 0, coarse[first + 1], 1.0)
        fine = lo + (hi - lo) * (np.arange(1, _FINE_STEPS + 1) / _FINE_STEPS)[:, None]  # (F, 5)
        scale = np.repeat(fine, 4, axis=1)
        obj_f, table_f = _bone_clearance(geom, hand, q + scale * delta, wrist_pos, rot)
        hits_f = (np.minimum(obj_f, table_f).reshape(-1, NUM_CHAINS, 3) <= CONTACT_TOL) & moving
        for c in np.flatnonzero(~done):
            joints = chain_joints(c)
            if first[c] < 0:
                q[joints] += delta[joints]
                done[c] = True
            else:
                row = int(np.argmax(hits_f[:, c].any(axis=1)))
                q[joints] += fine[row, c] * delta[joints]
                bone = int(np.argmax(hits_f[row, c]))
                frozen = np.array(_FREEZE[min(c, 1)][bone]) + 4 * c
                free[frozen] = False
                moving[c, : bone + 1] = False
                done[c] = not free[joints].any()
            paths[c].append(q[joints].copy())
    return tuple(np.array(p) for p in paths)


def _contact_points(
    geom: ObjectGeometry,
    hand: HandModel,
    joints: np.ndarray,
    wrist_pos: np.ndarray,
    rot: np.ndarray,
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Per chain the bone points touching the object (within 1.5 mm): any bone, distal bone."""
    keypoints = hand.keypoints(joints, wrist_pos, rot)
    points = segment_points(keypoints, BONE_SAMPLES)  # (15, n, 3)
    touching = geom.signed_distance(points) <= CONTACT_TOL + 0.0005
    chains = [points[3 * c : 3 * c + 3][touching[3 * c : 3 * c + 3]] for c in range(NUM_CHAINS)]
    tips = [points[3 * c + 2][touching[3 * c + 2]] for c in range(NUM_CHAINS)]
    return chains, tips


def _holds(geom: ObjectGeometry, contacts: list[np.ndarray], tips: list[np.ndarray]) -> bool:
    """The thumb's distal bone opposes a finger whose distal bone touches too.

    Opposing: contact normals ``n_t·n_f < −0.2`` and (unless thin-walled) the centre of mass
    projecting inside the thumb-finger contact segment, ``0 < λ < 1`` for
    ``λ = (c − p_t)·(p_f − p_t) / |p_f − p_t|²``.
    """
    thumb = tips[0]
    if len(thumb) == 0:
        return False
    n_thumb = geom.normal(thumb)
    for finger, tip in zip(contacts[1:], tips[1:], strict=True):
        if len(tip) == 0:
            continue
        opposed = n_thumb @ geom.normal(finger).T < -0.2  # (n_t, n_f)
        if geom.thin_walled:
            if opposed.any():
                return True
            continue
        seg = finger[None, :, :] - thumb[:, None, :]
        lam = np.einsum("tfi,ti->tf", seg, geom.com - thumb) / np.maximum(
            np.einsum("tfi,tfi->tf", seg, seg), 1e-12
        )
        if (opposed & (lam > 0.0) & (lam < 1.0)).any():
            return True
    return False


def _feasible_yaw(
    geom: ObjectGeometry, wrist_pos: np.ndarray, rot: np.ndarray, rng: np.random.Generator
) -> float | None:
    """A random object yaw (whole degrees) that puts the wrist on the robot's side, or None.

    Table frame: the robot at the origin faces +x, so the wrist must lie within 60° of −x
    as seen from the object's centre of mass, the palm must face +x (within 75°) or down,
    and the forearm must not reach in from the far side.
    """
    yaws = np.radians(np.arange(-180.0, 180.0))
    c, s = np.cos(yaws), np.sin(yaws)

    def rotate(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return c * v[0] - s * v[1], s * v[0] + c * v[1]

    wx, wy = rotate(wrist_pos - geom.com)
    side = (np.hypot(wx, wy) < 0.01) | (np.abs(np.arctan2(wy, -wx)) <= np.radians(60.0))
    px, _ = rotate(rot[:, 0])
    palm = (px >= 0.25 * np.hypot(*rotate(rot[:, 0]))) | (rot[2, 0] <= -0.6)
    fx, _ = rotate(-rot[:, 2])
    ok = np.flatnonzero(side & palm & (fx <= 0.5))
    if len(ok) == 0:
        return None
    return float(yaws[rng.choice(ok)])


def _candidate(
    geom: ObjectGeometry, hand: HandModel, rng: np.random.Generator
) -> _Candidate | None:
    """One random candidate of the object's grasp family, or None when the draw does not fit."""
    shape = object_spec(geom.name).shape
    if shape == "small":
        return _pinch_candidate(geom, hand, rng, "pinch" if rng.random() < 0.5 else "tripod")
    if shape == "box":
        lateral = geom.height >= 0.07 and rng.random() < 0.5
        return _box_candidate(geom, hand, rng, "lateral" if lateral else "top")
    if geom.thin_walled:
        return _pinch_candidate(geom, hand, rng, "rim_pinch")
    if geom.height >= 0.07 and rng.random() < 0.85:
        return _wrap_candidate(geom, hand, rng) or _box_candidate(geom, hand, rng, "top")
    return _box_candidate(geom, hand, rng, "top")


def synthesize_grasp(name: str, hand: HandModel, rng: np.random.Generator) -> Grasp:
    """A random valid grasp of object ``name`` by ``hand`` (see the module docstring).

    Raises:
        RuntimeError: no valid grasp in MAX_ATTEMPTS candidates.
    """
    geom = object_geometry(name)
    for _ in range(MAX_ATTEMPTS):
        cand = _candidate(geom, hand, rng)
        if cand is None:
            continue
        ratios = rng.uniform(*DIP_RATIO_RANGE, NUM_CHAINS - 1)
        cand = replace(
            cand, preshape=couple_dip(cand.preshape, ratios), closed=couple_dip(cand.closed, ratios)
        )
        wrist = _place(geom, hand, cand)
        if wrist is None:
            continue
        paths = _close(geom, hand, wrist, cand.rotation, cand)
        joints = np.concatenate([p[-1] for p in paths])
        obj, table = _bone_clearance(geom, hand, joints[None], wrist, cand.rotation)
        if min(obj.min(), table.min()) < -PENETRATION_TOL:
            continue
        contacts, tips = _contact_points(geom, hand, joints, wrist, cand.rotation)
        if not _holds(geom, contacts, tips):
            continue
        yaw = _feasible_yaw(geom, wrist, cand.rotation, rng)
        if yaw is None:
            continue
        return Grasp(
            grasp_type=cand.grasp_type,
            wrist_pos=wrist,
            wrist_rot=cand.rotation,
            preshape=cand.preshape,
            paths=paths,
            contacts=tuple(
                chain for chain, pts in zip(CHAIN_NAMES, contacts, strict=True) if len(pts)
            ),
            object_yaw=yaw,
            dip_ratios=ratios,
        )
    raise RuntimeError(f"No valid grasp of {name} found in {MAX_ATTEMPTS} candidates")
