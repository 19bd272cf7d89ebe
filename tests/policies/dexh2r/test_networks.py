"""DexH2R's encoders: feature sizes, shape codes looked up by object index, PointNet invariance."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

from bench.policies.dexh2r.networks import DexH2RExtractor, PointNetEncoder

LEAP_SIZES = {
    "object_index": 1,
    "object_scale": 1,
    "human_trajectory": 288,
    "joints": 22,
    "object_poses": 30,
    "follow_distances": 198,
    "hand_object": 48,
    "contacts": 4,
}


def space(sizes) -> gym.spaces.Dict:
    return gym.spaces.Dict(
        {k: gym.spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float32) for k, n in sizes.items()}
    )


def clouds(count: int = 3, points: int = 64, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(size=(count, points, 3)).astype(np.float32)


def batch(sizes, indices, seed: int = 0) -> dict[str, torch.Tensor]:
    rng = np.random.default_rng(seed)
    out = {
        k: torch.as_tensor(rng.normal(size=(len(indices), n)), dtype=torch.float32)
        for k, n in sizes.items()
    }
    out["object_index"] = torch.tensor([[float(i)] for i in indices])
    return out


@pytest.mark.parametrize(
    ("contacts", "features"),
    [
        # shape 64 + scale 64 + human trajectory 256 + 128 · 4 (joints, object poses,
        # follow distances, hand-object) + 128 contacts
        (True, 64 + 64 + 256 + 128 * 4 + 128),
        (False, 64 + 64 + 256 + 128 * 4),
    ],
)
def test_feature_size_is_the_sum_of_the_encoder_outputs(contacts, features):
    sizes = {k: n for k, n in LEAP_SIZES.items() if contacts or k != "contacts"}
    extractor = DexH2RExtractor(space(sizes), clouds())
    assert extractor.features_dim == features
    assert extractor(batch(sizes, [0, 1, 2, 1])).shape == (4, features)
    assert ("contacts" in extractor.encoders) is contacts


@pytest.mark.parametrize(("trajectory", "hand_object", "joints"), [(360, 72, 30), (288, 48, 23)])
def test_feature_size_does_not_depend_on_the_embodiments_input_sizes(
    trajectory, hand_object, joints
):
    sizes = {
        **LEAP_SIZES,
        "human_trajectory": trajectory,
        "hand_object": hand_object,
        "joints": joints,
    }
    assert DexH2RExtractor(space(sizes), clouds()).features_dim == 1024


def test_shape_codes_depend_only_on_the_object_index():
    torch.manual_seed(0)
    extractor = DexH2RExtractor(space(LEAP_SIZES), clouds())
    features = extractor(batch(LEAP_SIZES, [1, 1, 2, 0], seed=3)).detach()
    codes = features[:, :64]
    torch.testing.assert_close(codes[0], codes[1], rtol=0, atol=0)  # same index, other states
    assert not torch.equal(codes[0], codes[2]) and not torch.equal(codes[2], codes[3])
    assert not torch.equal(features[0, 64:], features[1, 64:])
    expected = extractor.shape_encoder(torch.as_tensor(clouds()[[1, 2, 0]])).detach()
    torch.testing.assert_close(codes[1:], expected)


def test_shape_codes_follow_the_cloud_of_the_index():
    torch.manual_seed(0)
    first = DexH2RExtractor(space(LEAP_SIZES), clouds(seed=0))
    torch.manual_seed(0)
    second = DexH2RExtractor(space(LEAP_SIZES), clouds(seed=1))
    observation = batch(LEAP_SIZES, [0, 1])
    a, b = first(observation).detach(), second(observation).detach()
    assert not torch.equal(a[:, :64], b[:, :64])  # other clouds, other codes
    torch.testing.assert_close(a[:, 64:], b[:, 64:], rtol=0, atol=0)  # the rest is the same


def test_a_float_index_is_rounded():
    extractor = DexH2RExtractor(space(LEAP_SIZES), clouds())
    observation = batch(LEAP_SIZES, [2, 2])
    exact = extractor(observation).detach()
    observation["object_index"] = torch.tensor([[1.9999], [2.0001]])
    torch.testing.assert_close(extractor(observation).detach(), exact, rtol=0, atol=0)


def test_pointnet_is_invariant_to_the_order_of_the_points():
    torch.manual_seed(0)
    encoder = PointNetEncoder()
    cloud = torch.as_tensor(clouds(2, 256))
    permuted = cloud[:, torch.randperm(256)]
    codes = encoder(cloud).detach()
    assert codes.shape == (2, 64)
    torch.testing.assert_close(encoder(permuted).detach(), codes)
    assert not torch.equal(codes[0], codes[1])


def test_pointnet_is_a_max_over_points():
    encoder = PointNetEncoder(sizes=(8, 4))
    cloud = torch.as_tensor(clouds(1, 10))
    per_point = encoder.per_point(cloud[0]).detach()
    torch.testing.assert_close(encoder(cloud).detach()[0], per_point.max(dim=0).values)
    assert encoder.out_features == 4
