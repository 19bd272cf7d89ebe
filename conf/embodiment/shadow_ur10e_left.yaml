# Left shadow_ur10e: its scene mirrored (x-z plane of the table) on the left hand model
# left_hand.xml, written by `python -m bench.embodiments.mirror shadow_ur10e shadow_ur10e_left`
# (bench/embodiments/mirror.py says how each field is carried over). Hand map G:
# reflection [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]], offset [0.0, 0.0, 0.0] m,
# fit residual 0.00 mm; negated joints: none.
name: shadow_ur10e_left
menagerie_root: null
arm_robot: universal_robots_ur10e
arm_file: ur10e.xml
hand_robot: shadow_hand
hand_file: left_hand.xml
flange_site: attachment_site
mount_pos: [0.0, 0.0, 0.0]
mount_quat: [0.70710678, 0.0, -0.70710678, 0.0]
base_pos: [0.0, 0.0, 0.2]
home_arm: [0.7595, -0.9994, -2.5888, -2.695, -0.8111, 1.5708]
fingers:
  - name: thumb
    tip_body: lh_thdistal
    tip_offset: [0.0, 0.0008, 0.0196]
    middle_body: lh_thmiddle
    contact_bodies: [lh_thproximal, lh_thmiddle, lh_thdistal]
  - name: index
    tip_body: lh_ffdistal
    tip_offset: [0.0, 0.0004, 0.0176]
    middle_body: lh_ffmiddle
    contact_bodies: [lh_ffproximal, lh_ffmiddle, lh_ffdistal]
  - name: middle
    tip_body: lh_mfdistal
    tip_offset: [0.0, 0.0004, 0.0176]
    middle_body: lh_mfmiddle
    contact_bodies: [lh_mfproximal, lh_mfmiddle, lh_mfdistal]
  - name: ring
    tip_body: lh_rfdistal
    tip_offset: [0.0, 0.0004, 0.0176]
    middle_body: lh_rfmiddle
    contact_bodies: [lh_rfproximal, lh_rfmiddle, lh_rfdistal]
  - name: little
    tip_body: lh_lfdistal
    tip_offset: [0.0, 0.0004, 0.0176]
    middle_body: lh_lfmiddle
    contact_bodies: [lh_lfproximal, lh_lfmiddle, lh_lfdistal]
palm_body: lh_palm
palm_offset: [0.0, -0.02, 0.05]
palm_quat: [0.707107, 0.0, 0.0, 0.707107]
alpha: 1.2
fingertip_span: null
arm_velocity_limits: [2.09, 2.09, 3.14, 3.14, 3.14, 3.14]
hand_velocity_limit: 3.0
object_xy: [0.8, 0.0]
base_quat: [1.0, 0.0, 0.0, 0.0]
flange_site_pose: null
home_hand: null
hand_kp_scale: 2.0
settling_time: 0.45
collision_excludes: []
limit_overrides: {}
workspace: [[0.68, 0.92], [-0.2, 0.2]]
vector_middles: true
calibration: null
side: left
