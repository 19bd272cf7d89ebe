"""Behaviour every retargeter inherits from the base class: gaps, plugin errors, the registry."""

import numpy as np
import pytest

from bench.errors import DataFormatError, PluginError, UnknownNameError
from bench.human.demonstration import Demonstration
from bench.retargeters import RETARGETERS, Retargeter, RobotKinematics, make_retargeter
from bench.retargeters.base import fill_keypoint_gaps
from bench.scenes import SceneConfig, make_scene


def _demo(frames: int = 12) -> Demonstration:
    t = np.linspace(0, 1, frames)[:, None, None]
    keypoints = np.ones((frames, 21, 3)) * 0.1 + t * np.arange(63).reshape(1, 21, 3) * 1e-3
    return Demonstration(
        demo_id="test/gaps",
        object_name="025_mug",
        keypoints=keypoints,
        object_pos=np.zeros((frames, 3)),
        object_quat=np.tile([1.0, 0, 0, 0], (frames, 1)),
        fps=10.0,
        contact_frame=2,
        lift_frame=4,
    )


def test_short_gaps_are_interpolated_exactly_on_linear_motion() -> None:
    demo = _demo()
    holed = demo.keypoints.copy()
    holed[3:5] = np.nan
    holed[8, 4] = np.nan
    filled = fill_keypoint_gaps(demo.with_updates(keypoints=holed))
    np.testing.assert_allclose(filled.keypoints, demo.keypoints, atol=1e-12)


def test_long_gaps_and_missing_ends_reject_the_trajectory_by_id() -> None:
    demo = _demo()
    holed = demo.keypoints.copy()
    holed[2:8] = np.nan
    with pytest.raises(
        DataFormatError,
        match=r"test/gaps: 6 consecutive frames from frame 2 have missing keypoints \(> 5\); rejected",
    ):
        fill_keypoint_gaps(demo.with_updates(keypoints=holed))
    holed = demo.keypoints.copy()
    holed[0] = np.nan
    with pytest.raises(
        DataFormatError, match="test/gaps: keypoints missing at the first or last frame"
    ):
        fill_keypoint_gaps(demo.with_updates(keypoints=holed))


def test_unknown_retargeter_lists_every_registered_name() -> None:
    with pytest.raises(UnknownNameError) as info:
        RETARGETERS.get("nope")
    for name in ("position", "vector", "dexpilot", "geort"):
        assert name in str(info.value)


class _Broken(Retargeter):
    name = "broken_plugin"

    def solve(self, keypoints, object_pos):
        raise ZeroDivisionError("bug inside the plugin")


def test_a_plugin_that_raises_on_a_frame_is_named() -> None:
    scene = make_scene("leap_ur5e", "025_mug", config=SceneConfig(collision="hull"))
    broken = _Broken(RobotKinematics(scene.model, scene.index, scene.spec))
    with pytest.raises(
        PluginError, match="retargeter 'broken_plugin' raised on a frame: ZeroDivisionError"
    ):
        broken.retarget(_demo(), scene.home)


def test_a_plugin_factory_that_raises_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    def factory(kinematics, **config):
        raise RuntimeError("cannot build")

    monkeypatch.setitem(RETARGETERS._entries, "raising_factory", factory)
    scene = make_scene("leap_ur5e", "025_mug", config=SceneConfig(collision="hull"))
    with pytest.raises(PluginError, match=r"retargeter 'raising_factory'.*cannot build"):
        make_retargeter("raising_factory", RobotKinematics(scene.model, scene.index, scene.spec))
