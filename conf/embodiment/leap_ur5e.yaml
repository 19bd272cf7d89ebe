# Right LEAP hand on a UR5e.
#
# The paper used a FANUC LR Mate, which has no public MuJoCo model; the UR5e is the
# nearest 6-DoF arm in MuJoCo Menagerie. The LEAP mount sits on the back of the palm,
# so the flange axis is the palm normal: mount transform = hand root 7 cm back along
# the flange axis so the palm's back plate clears the wrist (7 cm: at 8.5 cm the UR5e wrist_2 link overlapped the index base by 8 mm), no rotation beyond Menagerie's.
#
# An embodiment is this file: every field of bench.embodiments.spec.EmbodimentSpec (units: m,
# rad, rad/s; quaternions wxyz), read by bench.embodiments.config. docs/embodiments.md says
# what each field means and how to write one for a new hand or arm.
name: leap_ur5e
# Folder holding MuJoCo Menagerie robot folders; exported as MENAGERIE_ROOT when set.
# null: $MENAGERIE_ROOT, then ../shared/menagerie beside the checkout, then a download.
menagerie_root: null
arm_robot: universal_robots_ur5e
arm_file: ur5e.xml
hand_robot: leap_hand
hand_file: right_hand.xml
flange_site: attachment_site
mount_pos: [0.0, 0.0, -0.07]
mount_quat: [1.0, 0.0, 0.0, 0.0]
base_pos: [0.0, 0.0, 0.2]
home_arm: [0.3403, -1.5958, -1.8654, -1.2511, 1.5707, -1.2305]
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
fingertip_span: 0.284
arm_velocity_limits: [3.14, 3.14, 3.14, 3.14, 3.14, 3.14]
hand_velocity_limit: 6.0
object_xy: [0.5, 0.1]
base_quat: [1.0, 0.0, 0.0, 0.0]
flange_site_pose: null
home_hand: null
hand_kp_scale: 1.0
settling_time: 0.5
collision_excludes: []
limit_overrides: {}
workspace: [[0.38, 0.62], [-0.1, 0.3]]
vector_middles: false
calibration: null
side: right   # which hand (left: given left-hand demonstrations, right ones mirrored)
