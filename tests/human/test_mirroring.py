"""Mirroring: its own inverse bit for bit, a left hand made right, object poses as M R M."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from bench.human.mirroring import MIRROR, as_hand, mirror_demonstration, mirror_quaternions
from bench.human.stream import palm_side_flexion
from bench.human.synthetic import SyntheticConfig, generate_demonstration
from bench.objects import center_of_mass_offset


def _demo():
    return generate_demonstration("037_scissors", 3, SyntheticConfig())


def test_mirroring_twice_is_the_identity():
    demo = _demo()
    twice = mirror_demonstration(mirror_demonstration(demo))
    for field in ("keypoints", "object_quat"):  # bit for bit: signs only
        assert np.array_equal(getattr(twice, field), getattr(demo, field))
    np.testing.assert_allclose(twice.object_pos, demo.object_pos, rtol=0, atol=1e-15)
    assert (twice.hand_side, twice.metadata) == (demo.hand_side, demo.metadata)
    once = mirror_demonstration(demo)
    assert once.hand_side == "left" and once.metadata["mirrored"] == "true"
    assert as_hand(once, "right").hand_side == "right" and as_hand(demo, "right") is demo
    assert as_hand(demo, "left").hand_side == "left" and as_hand(once, "left") is once


def test_a_mirrored_hand_is_the_other_hand():
    demo = _demo()
    # a right hand's fingers flex towards its palm; the mirror image's towards its back
    assert np.median(palm_side_flexion(demo.keypoints)) > 0
    assert np.median(palm_side_flexion(mirror_demonstration(demo).keypoints)) < 0
    np.testing.assert_array_equal(mirror_demonstration(demo).keypoints, demo.keypoints @ MIRROR)


def test_the_centre_of_mass_is_reflected_and_the_object_keeps_its_shape():
    demo = _demo()
    mirrored = mirror_demonstration(demo)
    com = center_of_mass_offset(demo.object_name)
    rotation = Rotation.from_quat(demo.object_quat, scalar_first=True)
    turned = Rotation.from_quat(mirrored.object_quat, scalar_first=True)
    np.testing.assert_allclose(
        mirrored.object_pos + turned.apply(com),
        (demo.object_pos + rotation.apply(com)) @ MIRROR,
        atol=1e-15,
    )
    # the hand-to-centre-of-mass offsets are the mirror images of the original ones
    wrist = demo.keypoints[:, 0] - (demo.object_pos + rotation.apply(com))
    wrist_mirrored = mirrored.keypoints[:, 0] - (mirrored.object_pos + turned.apply(com))
    np.testing.assert_allclose(wrist_mirrored, wrist @ MIRROR, atol=1e-15)


def test_object_orientations_are_reflected_as_m_r_m():
    rotations = Rotation.random(50, random_state=0)
    quat = rotations.as_quat(scalar_first=True)
    expected = MIRROR @ rotations.as_matrix() @ MIRROR
    mirrored = Rotation.from_quat(mirror_quaternions(quat), scalar_first=True).as_matrix()
    np.testing.assert_allclose(mirrored, expected, atol=1e-12)
    # a point of the mirrored object: the mirror image of the point on the object
    point = np.array([0.03, 0.02, 0.01])
    np.testing.assert_allclose(
        mirrored @ (MIRROR @ point), (rotations.as_matrix() @ point) @ MIRROR, atol=1e-12
    )
