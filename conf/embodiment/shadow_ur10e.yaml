# Right Shadow hand on a UR10e.
#
# Shadow mounts at the wrist (its forearm continues the flange axis): the mount turns the
# hand's root x axis (forearm direction) onto the flange z axis.
#
# An embodiment is this file: every field of bench.embodiments.spec.EmbodimentSpec (units: m,
# rad, rad/s; quaternions wxyz), read by bench.embodiments.config. docs/embodiments.md says
# what each field means and how to write one for a new hand or arm.
name: shadow_ur10e
# Folder holding MuJoCo Menagerie robot folders; exported as MENAGERIE_ROOT when set.
# null: $MENAGERIE_ROOT, then ../shared/menagerie beside the checkout, then a download.
menagerie_root: null
arm_robot: universal_robots_ur10e
arm_file: ur10e.xml
hand_robot: shadow_hand
hand_file: right_hand.xml
flange_site: attachment_site
mount_pos: [0.0, 0.0, 0.0]
mount_quat: [0.70710678, 0.0, -0.70710678, 0.0]
base_pos: [0.0, 0.0, 0.2]
home_arm: [0.7595, -0.9994, -2.5888, -2.695, -0.8111, 1.5708]
fingers:
  - name: thumb
    tip_body: rh_thdistal
    tip_offset: [0.0, 0.0008, 0.0196]
    middle_body: rh_thmiddle
    contact_bodies: [rh_thproximal, rh_thmiddle, rh_thdistal]
  - name: index
    tip_body: rh_ffdistal
    tip_offset: [0.0, 0.0004, 0.0176]
    middle_body: rh_ffmiddle
    contact_bodies: [rh_ffproximal, rh_ffmiddle, rh_ffdistal]
  - name: middle
    tip_body: rh_mfdistal
    tip_offset: [0.0, 0.0004, 0.0176]
    middle_body: rh_mfmiddle
    contact_bodies: [rh_mfproximal, rh_mfmiddle, rh_mfdistal]
  - name: ring
    tip_body: rh_rfdistal
    tip_offset: [0.0, 0.0004, 0.0176]
    middle_body: rh_rfmiddle
    contact_bodies: [rh_rfproximal, rh_rfmiddle, rh_rfdistal]
  - name: little
    tip_body: rh_lfdistal
    tip_offset: [0.0, 0.0004, 0.0176]
    middle_body: rh_lfmiddle
    contact_bodies: [rh_lfproximal, rh_lfmiddle, rh_lfdistal]
palm_body: rh_palm
palm_offset: [0.0, -0.02, 0.05]
palm_quat: [0.70710678, 0.0, 0.0, -0.70710678]
alpha: 1.2
fingertip_span: 0.155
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
side: right   # which hand (left: given left-hand demonstrations, right ones mirrored)
