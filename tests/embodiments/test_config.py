"""Embodiments as YAML (bench.embodiments.config, bench.embodiments.home): the built-ins are their
files, a new file registers with no Python, and every bad field is one error naming it."""

from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from bench.config import ConfigError
from bench.embodiments import EMBODIMENT_CONF_DIR, EMBODIMENTS
from bench.embodiments import home as home_module
from bench.embodiments.compose import RobotIndex, build_robot
from bench.embodiments.config import embodiment_from_cfg, spec_from_file, spec_from_mapping
from bench.embodiments.home import HOME_QUAT, home_target, with_home
from bench.errors import MissingAssetError, UnknownNameError
from bench.harness.cells import cell_config
from bench.harness.job import compose_job, plan_cells, setup_from_cfg
from bench.results.store import cell_key

from . import example_embodiments, registered

LEAP_YAML = EMBODIMENT_CONF_DIR / "leap_ur5e.yaml"
EXAMPLE = next(p for p in example_embodiments() if p.stem == "leap_gen3")

# The main job's cell keys. The built-in embodiments' move from Python modules to YAML (8657f3e)
# kept them (the same specs, so the same keys and stored cells); the data and the calibrations
# are in them too, so they were re-pinned at generator 4 with its refit calibrations (ff0a386),
# the cells of the README's main-job table; GeoRT's hold the seed of its map (training_seed).
MAIN_JOB_KEYS = {
    ("dexpilot", "test_seen"): "7426ed930d0017d6",
    ("dexpilot", "test_unseen"): "a577e832a55fae79",
    ("geort", "test_seen"): "7bc9d1767a2c4433",
    ("geort", "test_unseen"): "63781e3c08ac7edb",
    ("position", "test_seen"): "3afa4edc94376e3c",
    ("position", "test_unseen"): "ba59a1a4f7a11ac0",
    ("vector", "test_seen"): "5623f25e150c4053",
    ("vector", "test_unseen"): "9d1239856c775a8d",
}


def leap_values() -> dict:
    return yaml.safe_load(LEAP_YAML.read_text())


@pytest.mark.parametrize("path", sorted(EMBODIMENT_CONF_DIR.glob("*.yaml")), ids=lambda p: p.stem)
def test_each_builtin_is_its_yaml_file(path: Path):
    spec = spec_from_file(path)
    assert spec == EMBODIMENTS.get(path.stem)
    assert repr(spec) == repr(EMBODIMENTS.get(path.stem))  # what cell keys hash


def test_the_main_jobs_cell_keys_are_unchanged():
    cfg = compose_job([])
    setup = setup_from_cfg(cfg)
    keys = {(c.method, c.split): cell_key(cell_config(c, setup)) for c in plan_cells(cfg)}
    assert keys == MAIN_JOB_KEYS


def test_yaml_numbers_become_the_specs_floats_and_tuples():
    values = leap_values()
    values["mount_pos"] = [0, 0, -0.07]  # integers, as a user may write them
    values["limit_overrides"] = {"elbow_joint": [-3, 3]}
    spec = spec_from_mapping(values)
    assert spec.mount_pos == (0.0, 0.0, -0.07) and isinstance(spec.mount_pos[0], float)
    assert spec.limit_overrides == {"elbow_joint": (-3.0, 3.0)}
    assert spec.fingers == EMBODIMENTS.get("leap_ur5e").fingers


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            {"palm_bodyy": "palm"},
            "Unknown key(s) embodiment.palm_bodyy. Valid embodiment keys: alpha, arm_file, ",
        ),
        ({"alpha": "big"}, "embodiment.alpha='big' is not valid: expected a number."),
        (
            {"mount_pos": [0.0, 0.0]},
            "embodiment.mount_pos=[0.0, 0.0] is not valid: expected a list of 3",
        ),
        ({"fingers": []}, "embodiment.fingers=[] is not valid: expected a list of fingers"),
        (
            {
                "fingers": [
                    {
                        "name": "index",
                        "tip_body": "if_ds",
                        "tip_offset": [0, 0, 0],
                        "middle_body": "if_md",
                        "contact_bodies": ["if_ds"],
                    }
                ]
            },
            "embodiment.fingers: names ['index'] are not valid: expected distinct names of thumb, "
            "index, middle, ring, little, thumb first.",
        ),
        (
            {"fingers": [{"name": "thumb", "tip_body": "th_ds"}]},
            "embodiment.fingers[0]: missing key(s) tip_offset, middle_body, contact_bodies.",
        ),
    ],
    ids=["unknown", "type", "length", "no_fingers", "no_thumb", "finger_missing"],
)
def test_a_bad_field_is_one_error_naming_it(change: dict, message: str):
    values = {**leap_values(), **change}
    with pytest.raises(ConfigError) as error:
        spec_from_mapping(values)
    assert str(error.value).startswith(message)
    assert "\n" not in str(error.value)


def test_a_missing_field_is_named():
    values = leap_values()
    del values["palm_body"], values["alpha"]
    with pytest.raises(ConfigError, match=r"^embodiment: missing key\(s\) palm_body, alpha\.$"):
        spec_from_mapping(values)


def test_a_file_named_otherwise_than_its_embodiment_is_refused(tmp_path: Path):
    path = tmp_path / "my_hand.yaml"
    path.write_text(LEAP_YAML.read_text())
    with pytest.raises(ConfigError) as error:
        spec_from_file(path)
    assert str(error.value) == (
        "my_hand.yaml: embodiment.name='leap_ur5e' is not valid: expected the file's name, "
        "'my_hand'."
    )


def test_a_changed_builtin_needs_a_name_of_its_own():
    values = {**leap_values(), "alpha": 1.5, "hand_velocity_limit": 5.0}
    with pytest.raises(ConfigError) as error:
        embodiment_from_cfg(values)
    assert str(error.value) == (
        "embodiment 'leap_ur5e': embodiment.alpha, embodiment.hand_velocity_limit differ(s) from "
        "the registered 'leap_ur5e'. A changed hand or arm is another embodiment: give its YAML "
        "another name (conf/embodiment/<new name>.yaml)."
    )
    assert embodiment_from_cfg(leap_values()) is EMBODIMENTS.get("leap_ur5e")
    assert embodiment_from_cfg({"name": "leap_ur5e"}) is EMBODIMENTS.get("leap_ur5e")


def test_a_builtin_under_another_name_is_an_unknown_name():
    with pytest.raises(UnknownNameError) as error:  # `embodiment.name=foo`: a typo, not a hand
        embodiment_from_cfg({**leap_values(), "name": "foo"})
    assert str(error.value) == (
        "Unknown embodiment 'foo'. Valid embodiment names: allegro_gen3, allegro_gen3_left, "
        "leap_ur5e, leap_ur5e_left, shadow_ur10e, shadow_ur10e_left."
    )
    assert "foo" not in EMBODIMENTS


def test_an_unknown_body_names_the_field_and_the_models_bodies():
    spec = EMBODIMENTS.get("leap_ur5e")
    finger = replace(spec.fingers[1], tip_body="if_tip")
    bad = replace(spec, fingers=(spec.fingers[0], finger, *spec.fingers[2:]))
    with pytest.raises(ConfigError) as error:
        build_robot(bad)
    assert str(error.value).startswith(
        "embodiment.fingers[1].tip_body='if_tip': leap_hand/right_hand.xml has no body 'if_tip'. "
        "Its bodies: palm, "
    )
    with pytest.raises(ConfigError, match=r"^embodiment.flange_site='flange': universal_robots"):
        build_robot(replace(spec, flange_site="flange"))


def test_a_model_path_that_does_not_exist_is_named(tmp_path: Path):
    spec = replace(EMBODIMENTS.get("leap_ur5e"), arm_robot=None, arm_file=str(tmp_path / "a.xml"))
    with pytest.raises(MissingAssetError) as error:
        build_robot(spec)
    assert str(error.value) == (
        f"embodiment.arm_file='{tmp_path / 'a.xml'}': no such MJCF file ({tmp_path / 'a.xml'}). "
        "Give a path to the arm's XML, or embodiment.arm_robot (a MuJoCo Menagerie folder)."
    )


def test_a_new_yaml_registers_with_its_home_found_by_ik(monkeypatch):
    with registered(EXAMPLE) as spec:
        assert EMBODIMENTS.get("leap_gen3") is spec and spec.home_arm is not None
        index = _palm_at_home(spec)
        np.testing.assert_allclose(index[0], home_target(spec), atol=1e-3)
        np.testing.assert_allclose(index[1].T @ _matrix(HOME_QUAT), np.eye(3), atol=2e-2)

        def fail(*args, **kwargs):
            raise AssertionError("solved again instead of reading the cache")

        monkeypatch.setattr(home_module, "_solve_home", fail)
        assert embodiment_from_cfg(yaml.safe_load(EXAMPLE.read_text())) is spec  # cached
    assert "leap_gen3" not in EMBODIMENTS


def test_a_mount_with_no_collision_free_home_is_named():
    values = {**yaml.safe_load(EXAMPLE.read_text()), "name": "leap_gen3_tight"}
    values["mount_pos"] = [0.0, 0.0, 0.07]  # the hand's fingers reach into the wrist
    spec = spec_from_mapping(values)
    with pytest.raises(ConfigError) as error:
        with_home(spec)
    message = str(error.value)
    assert message.startswith(
        "embodiment 'leap_gen3_tight': no collision-free home pose found by IK (palm at "
        "[0.45, 0.1, 0.501] in the table frame, palm down, fingers along +x) from 16 starts "
        "(e.g. "
    )
    assert "touches arm/" in message and message.endswith("or give embodiment.home_arm.")


def test_a_given_home_in_collision_is_refused():
    values = copy.deepcopy(yaml.safe_load(EXAMPLE.read_text()))
    values["name"] = "leap_gen3_down"
    values["home_arm"] = [0.0, 2.2, 0.0, 0.0, 0.0, 0.0, 0.0]  # the arm folded through the table
    with pytest.raises(ConfigError) as error:
        embodiment_from_cfg(values)
    assert str(error.value).startswith(
        "embodiment.home_arm=[0.0, 2.2, 0.0, 0.0, 0.0, 0.0, 0.0]: the home pose of "
        "'leap_gen3_down' is in collision ("
    )
    assert "leap_gen3_down" not in EMBODIMENTS


def _palm_at_home(spec) -> tuple[np.ndarray, np.ndarray]:
    """The palm site's position and rotation matrix at ``spec``'s home, robot alone."""
    import mujoco

    model, index = home_module._robot_model(spec, None)
    data = mujoco.MjData(model)
    data.qpos[index.qpos_adr] = home_module._home_q(spec, index)
    mujoco.mj_forward(model, data)
    assert isinstance(index, RobotIndex)
    return data.site_xpos[index.palm_site].copy(), data.site_xmat[index.palm_site].reshape(3, 3)


def _matrix(quat) -> np.ndarray:
    import mujoco

    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(quat, float))
    return out.reshape(3, 3)


def test_a_missing_workspace_is_the_box_around_the_object_spot():
    values = {**yaml.safe_load(EXAMPLE.read_text()), "name": "leap_gen3_box", "workspace": None}
    values["object_xy"] = [0.6, -0.05]
    spec = spec_from_mapping(values)
    assert spec.workspace == ((0.48, 0.72), (-0.25, 0.15))
    assert "workspace=((0.48, 0.72), (-0.25, 0.15))" in repr(spec)  # what the keys hash
