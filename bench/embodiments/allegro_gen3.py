"""Right Allegro hand on a Kinova Gen3 (7-DoF in Menagerie; the paper's Gen3 was the 6-DoF variant).

Gen3 has no attachment site: one is added on ``bracelet_link`` at ``pinch_site``'s pose.
Allegro's palm origin sits at the finger bases with the palm box 9.5 cm behind it, so
the mount transform offsets the hand 9.5 cm along the flange axis (physics.md §3).
"""

from bench.embodiments.spec import EmbodimentSpec, FingerSpec


def _finger(name: str, prefix: str) -> FingerSpec:
    tip = (0.0, 0.0, 0.035) if name == "thumb" else (0.0, 0.0, 0.019)
    return FingerSpec(
        name=name,
        tip_body=f"{prefix}_tip",
        tip_offset=tip,
        middle_body=f"{prefix}_medial",
        contact_bodies=(
            f"{prefix}_proximal",
            f"{prefix}_medial",
            f"{prefix}_distal",
            f"{prefix}_tip",
        ),
    )


ALLEGRO_GEN3 = EmbodimentSpec(
    name="allegro_gen3",
    arm_robot="kinova_gen3",
    arm_file="gen3.xml",
    hand_robot="wonik_allegro",
    hand_file="right_hand.xml",
    flange_site="attachment_site",
    flange_site_pose=("bracelet_link", (0.0, 0.0, -0.061525), (0.0, 1.0, 0.0, 0.0)),
    mount_pos=(0.0, 0.0, 0.095),
    mount_quat=(1.0, 0.0, 0.0, 0.0),
    base_pos=(0.0, 0.0, 0.2),
    home_arm=(0.0043, 0.4633, -0.0838, 1.3943, -3.1027, -1.2852, -0.0825),
    home_hand=(0.0,) * 12 + (0.2634, 0.0, 0.0, 0.0),
    fingers=(
        _finger("thumb", "th"),
        _finger("index", "ff"),
        _finger("middle", "mf"),
        _finger("ring", "rf"),
    ),
    palm_body="palm",
    palm_offset=(0.01, 0.0, -0.04),
    palm_quat=(1.0, 0.0, 0.0, 0.0),
    settling_time=0.3,
    alpha=1.6,
    fingertip_span=0.298,
    arm_velocity_limits=(1.39, 1.39, 1.39, 1.39, 1.22, 1.22, 1.22),
    hand_velocity_limit=6.0,
    object_xy=(0.55, 0.1),
    workspace=((0.43, 0.67), (-0.1, 0.3)),
    collision_excludes=(("base_link", "shoulder_link"),),
)
