"""Solvability: a scripted grasp lifts objects in every embodiment's scene (issue: foundation)."""

import pytest

from bench.embodiments import EMBODIMENTS
from bench.scenes import SceneConfig, make_scene
from bench.scenes.scripted_grasp import TOP_GRASPS, run_scripted_grasp

CASES = [
    ("leap_ur5e", "005_tomato_soup_can"),
    ("leap_ur5e", "025_mug"),
    ("leap_ur5e", "004_sugar_box"),
    ("allegro_gen3", "005_tomato_soup_can"),
    ("allegro_gen3", "025_mug"),
    ("shadow_ur10e", "005_tomato_soup_can"),
    ("shadow_ur10e", "025_mug"),
    ("leap_ur5e_left", "005_tomato_soup_can"),
    ("leap_ur5e_left", "025_mug"),
    ("allegro_gen3_left", "005_tomato_soup_can"),
    ("allegro_gen3_left", "025_mug"),
    ("shadow_ur10e_left", "005_tomato_soup_can"),
    ("shadow_ur10e_left", "025_mug"),
]


@pytest.mark.slow
@pytest.mark.parametrize(("embodiment", "object_name"), CASES)
def test_scripted_top_grasp_lifts_and_holds(embodiment: str, object_name: str) -> None:
    scene = make_scene(embodiment, object_name, config=SceneConfig(collision="hull"))
    outcome = run_scripted_grasp(scene, TOP_GRASPS[embodiment])
    assert outcome.ik_error < 0.005
    assert outcome.lift_height >= 0.10
    assert outcome.fingers_in_contact[0], "thumb must touch the object"
    assert any(outcome.fingers_in_contact[1:]), "another finger must touch the object"
    assert outcome.success


def test_every_builtin_embodiment_has_a_scripted_grasp() -> None:
    assert (
        {"leap_ur5e", "allegro_gen3", "shadow_ur10e"} <= set(TOP_GRASPS) <= set(EMBODIMENTS.names())
    )


def test_a_grasp_that_misses_is_scored_as_failure() -> None:
    plan = TOP_GRASPS["leap_ur5e"]
    far = plan.__class__(**{**plan.__dict__, "offset": (0.0, 0.3, 0.0)})
    scene = make_scene("leap_ur5e", "005_tomato_soup_can", config=SceneConfig(collision="hull"))
    outcome = run_scripted_grasp(scene, far)
    assert not outcome.success
    assert outcome.lift_height < 0.02
