# Left leap_ur5e: its scene mirrored (x-z plane of the table) on the left hand model
# left_hand.xml, written by `python -m bench.embodiments.mirror leap_ur5e leap_ur5e_left`
# (bench/embodiments/mirror.py says how each field is carried over). Hand map G:
# reflection [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]], offset [-0.0759, 0.09084, -0.026] m,
# fit residual 1.80 mm; negated joints: ['if_rot', 'mf_rot', 'rf_rot', 'th_axl'].
name: leap_ur5e_left
menagerie_root: null
arm_robot: universal_robots_ur5e
arm_file: ur5e.xml
hand_robot: leap_hand
hand_file: left_hand.xml
flange_site: attachment_site
mount_pos: [0.0759, -0.09084, -0.044]
mount_quat: [1.0, 0.0, 0.0, 0.0]
base_pos: [0.0, 0.0, 0.2]
home_arm: [0.2015, -1.5955, -1.8667, -1.25, 1.5708, -1.3693]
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
palm_offset: [-0.1259, -0.05584, -0.009]
palm_quat: [0.0, 0.707107, 0.0, 0.707107]
alpha: 1.6
fingertip_span: null
arm_velocity_limits: [3.14, 3.14, 3.14, 3.14, 3.14, 3.14]
hand_velocity_limit: 6.0
object_xy: [0.5, -0.1]
base_quat: [1.0, 0.0, 0.0, 0.0]
flange_site_pose: null
home_hand: null
hand_kp_scale: 1.0
settling_time: 0.5
collision_excludes: []
limit_overrides: {}
workspace: [[0.38, 0.62], [-0.3, 0.1]]
vector_middles: false
calibration: null
side: left
