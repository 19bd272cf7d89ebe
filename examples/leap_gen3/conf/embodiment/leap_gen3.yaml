# The LEAP hand on a Kinova Gen3: a new embodiment by YAML alone (examples/leap_gen3/README.md).
# Made from conf/embodiment/leap_ur5e.yaml by changing what differs: the arm (Menagerie's
# kinova_gen3, its velocity limits, the flange site it lacks, the base/shoulder mesh overlap
# excluded as in allegro_gen3.yaml) and the mount; the home pose is left to IK (home_arm: null)
# and the palm calibration to the first job (calibration left out), both cached.
#
# The mount: with leap_ur5e's (7 cm back, no turn) the home IK found put the arm under the hand
# (the site added at Gen3's pinch_site pose points the other way from the UR5e's
# attachment_site), so the hand is turned half a turn about x (mount_quat) and set 15 cm along
# the flange axis (mount_pos); at 13 cm no collision-free home was found (the middle finger's
# proximal link touched the bracelet). `python -m bench.scenes embodiment=leap_gen3 ...
# objects=all` holds all 20 objects still at that home.
name: leap_gen3
# Folder holding MuJoCo Menagerie robot folders; exported as MENAGERIE_ROOT when set.
# null: $MENAGERIE_ROOT, then ../shared/menagerie beside the checkout, then a download.
menagerie_root: null
arm_robot: kinova_gen3
arm_file: gen3.xml
hand_robot: leap_hand
hand_file: right_hand.xml
flange_site: attachment_site
mount_pos: [0.0, 0.0, 0.15]
mount_quat: [0.0, 1.0, 0.0, 0.0]
base_pos: [0.0, 0.0, 0.2]
home_arm: null            # found by IK above the object spot and cached
fingers:
  - name: thumb
    tip_body: th_ds
    tip_offset: [-0.0013, -0.0456, -0.0145]
    middle_body: th_px
    contact_bodies: [th_px, th_ds]
  - name: index
    tip_body: if_ds
    tip_offset: [-0.0013, -0.0336, 0.0145]
    middle_body: if_md
    contact_bodies: [if_px, if_md, if_ds]
  - name: middle
    tip_body: mf_ds
    tip_offset: [-0.0013, -0.0336, 0.0145]
    middle_body: mf_md
    contact_bodies: [mf_px, mf_md, mf_ds]
  - name: ring
    tip_body: rf_ds
    tip_offset: [-0.0013, -0.0336, 0.0145]
    middle_body: rf_md
    contact_bodies: [rf_px, rf_md, rf_ds]
palm_body: palm
palm_offset: [-0.05, -0.035, -0.035]
palm_quat: [0.70710678, 0.0, 0.70710678, 0.0]
alpha: 1.6
fingertip_span: null
arm_velocity_limits: [1.39, 1.39, 1.39, 1.39, 1.22, 1.22, 1.22]  # Kinova Gen3 (as allegro_gen3)
hand_velocity_limit: 6.0
object_xy: [0.5, 0.1]
base_quat: [1.0, 0.0, 0.0, 0.0]
flange_site_pose: [bracelet_link, [0.0, 0.0, -0.061525], [0.0, 1.0, 0.0, 0.0]]  # Gen3 has no attachment site
home_hand: null
hand_kp_scale: 1.0
settling_time: 0.5
collision_excludes: [[base_link, shoulder_link]]
limit_overrides: {}
workspace: [[0.38, 0.62], [-0.1, 0.3]]
vector_middles: false
side: right
