"""The frozen observation normaliser: VecNormalize's formula on the stored statistics."""

from __future__ import annotations

import numpy as np

from bench.policies.ppo.normalizer import ObservationNormalizer


def test_normaliser_standardises_and_clips_every_entry_but_the_index():
    stats = {
        "x": (np.array([1.0, 2.0, -1.0]), np.array([4.0, 1.0, 0.25])),
    }
    normalizer = ObservationNormalizer(stats, clip=5.0, eps=0.0)
    observation = {
        "object_index": np.array([7.0]),
        "x": np.array([5.0, 3.0, 9.0]),
    }
    out = normalizer(observation)
    # (5 − 1)/√4 = 2, (3 − 2)/√1 = 1, (9 + 1)/√0.25 = 20 → clipped to 5
    np.testing.assert_array_equal(out["x"], np.array([2.0, 1.0, 5.0], np.float32))
    np.testing.assert_array_equal(out["object_index"], np.array([7.0], np.float32))
    assert {k: v.dtype for k, v in out.items()} == dict.fromkeys(observation, np.float32)


def test_normaliser_adds_epsilon_to_the_variance():
    normalizer = ObservationNormalizer({"x": (np.zeros(2), np.array([0.0, 3.0]))}, 10.0, 1e-2)
    out = normalizer({"x": np.array([0.5, -3.0])})
    # 0.5/√0.01 = 5, −3/√3.01
    np.testing.assert_allclose(out["x"], [5.0, -3.0 / np.sqrt(3.01)], rtol=1e-6)
    out = normalizer({"x": np.array([-1.0, 0.0])})
    np.testing.assert_array_equal(out["x"], np.array([-10.0, 0.0], np.float32))  # −1/0.1 = −10
