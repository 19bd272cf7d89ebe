"""Left embodiments: Menagerie's left hands as mirror images of the right ones, the committed
left YAMLs as ``bench.embodiments.mirror`` derives them, and a left-hand evaluation."""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest

from bench.embodiments import EMBODIMENTS
from bench.embodiments.home import _robot_model
from bench.embodiments.mirror import hand_mirror, left_spec
from bench.embodiments.spec import MIRROR, mirrored_frame
from bench.harness.cells import Cell, Setup, evaluate_demonstration, object_run
from bench.human.mirroring import mirror_demonstration
from bench.human.pipeline import prepare_data
from tests.eval import FAST_DATA, FAST_SCENE
from tests.harness.test_cli import run_bench

LEFT = {
    "leap_ur5e": "leap_ur5e_left",
    "allegro_gen3": "allegro_gen3_left",
    "shadow_ur10e": "shadow_ur10e_left",
}
BRICK = "061_foam_brick"
NEGATED = {
    "leap_ur5e": ["if_rot", "mf_rot", "rf_rot", "th_axl"],
    "allegro_gen3": ["ffj0", "mfj0", "rfj0"],
    "shadow_ur10e": [],
}


@pytest.mark.parametrize("right", LEFT)
def test_the_left_hand_is_the_right_one_reflected(right):
    mirror = hand_mirror(EMBODIMENTS.get(right), "left_hand.xml")
    assert np.linalg.det(mirror.reflection) == pytest.approx(-1.0)
    exact = right != "leap_ur5e"  # LEAP's left palm is its right one reflected and shifted
    assert mirror.residual < (1e-9 if exact else 2e-3)
    np.testing.assert_array_equal(mirror.offset == 0.0, [exact] * 3)
    assert [j for j, s in mirror.joint_signs.items() if s < 0] == NEGATED[right]


@pytest.mark.parametrize("right", LEFT)
def test_the_committed_left_yaml_is_what_the_mirror_derives(right, monkeypatch):
    import bench.embodiments.mirror as mirror_module

    registered = EMBODIMENTS.get(LEFT[right])
    monkeypatch.setattr(mirror_module, "_mirrored_home", lambda *args: registered.home_arm)
    derived, _ = left_spec(EMBODIMENTS.get(right), LEFT[right])
    assert derived == replace(registered, calibration=None)
    assert registered.side == "left" and "side='left'" in repr(registered)
    assert "side=" not in repr(EMBODIMENTS.get(right))  # the right hands' keys as they were


@pytest.mark.parametrize("right", LEFT)
def test_the_left_home_puts_the_palm_at_the_mirror_image_of_the_right_home(right):
    poses = []
    for spec in (EMBODIMENTS.get(right), EMBODIMENTS.get(LEFT[right])):
        model, index = _robot_model(spec, None)
        data = mujoco.MjData(model)
        hand = spec.home_hand or np.zeros(index.num_joints - index.num_arm)
        data.qpos[index.qpos_adr] = np.concatenate([spec.home_arm, hand])
        mujoco.mj_kinematics(model, data)
        site = data.site(int(index.palm_site))
        poses.append((site.xpos.copy(), site.xmat.reshape(3, 3).copy()))
    (right_pos, right_rot), (left_pos, left_rot) = poses
    np.testing.assert_allclose(left_pos, MIRROR @ right_pos, atol=1e-3)
    np.testing.assert_allclose(left_rot, mirrored_frame(right_rot), atol=1e-2)


def test_a_left_hand_evaluation_runs_in_the_smoke_budget(tmp_path):
    job = run_bench(tmp_path, "embodiment=allegro_gen3_left", "method=position")
    assert job.returncode == 0, job.stderr[-2000:]
    rows = [
        line.split() for line in job.stdout.splitlines() if line.startswith("allegro_gen3_left ")
    ]
    assert [row[:4] for row in rows] == [
        ["allegro_gen3_left", "position", "test_seen", "2"],
        ["allegro_gen3_left", "position", "test_unseen", "2"],
    ]


@pytest.mark.parametrize("right", ["allegro_gen3", "shadow_ur10e"])
def test_a_mirrored_demonstration_on_the_left_hand_scores_as_on_the_right(right):
    """The foam brick's demonstrations (the suite's fast data), Position on the right hand and
    their mirror images on the left one: the same outcome and the grasp step within one step on
    every one; on those both hands hold (at least two), the lift within 1 cm on Shadow and 2 cm
    on Allegro. Shadow's errors agree too (E_p within 2 mm, E_r within 0.05 rad; measured
    1.2 mm, 0.04 rad); Allegro's need not: the right hand turned one brick 1.14 rad in hand
    where the left one turned it 0.21, and lifted it 17 mm higher (0002 on generator 4; 0000:
    4 mm; the arm is not mirrored, and contact is chaotic; benchmarks/mirror_agreement.py
    measures how far episodes differ). A dropped brick's lift is
    where it slipped (Allegro's 0001 on generator 4: both dropped at the same grasp step, lifted
    11.2 and 8.3 cm), so it is not compared."""
    setup = Setup(data=FAST_DATA, scene=FAST_SCENE)
    cells, runs, prepared = {}, {}, {}
    for embodiment in (right, LEFT[right]):
        prepared[embodiment] = prepare_data(embodiment, FAST_DATA)
        cells[embodiment] = Cell(embodiment=embodiment, method="position", split="train", seed=0)
        runs[embodiment] = object_run(cells[embodiment], setup, BRICK, prepared[embodiment])
    demos = [d for d in prepared[right].train + prepared[right].test_seen if d.object_name == BRICK]
    assert len(demos) == 3
    held = 0
    for demo in demos:
        a = evaluate_demonstration(cells[right], setup, runs[right], demo).score
        b = evaluate_demonstration(
            cells[LEFT[right]], setup, runs[LEFT[right]], mirror_demonstration(demo)
        ).score
        assert (a.sr_grasp, a.sr_follow, a.failure) == (b.sr_grasp, b.sr_follow, b.failure)
        assert a.sr_grasp and abs(a.grasp_step - b.grasp_step) <= 1, demo.demo_id
        if not a.sr_follow:
            continue
        held += 1
        assert abs(a.max_lift - b.max_lift) < (0.01 if right == "shadow_ur10e" else 0.02)
        if right == "shadow_ur10e":
            assert abs(a.e_p - b.e_p) < 0.002 and abs(a.e_r - b.e_r) < 0.05
    assert held >= 2
