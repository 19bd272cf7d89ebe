# Right Allegro hand on a Kinova Gen3 (7-DoF in Menagerie; the paper's Gen3 was the 6-DoF variant).
#
# Gen3 has no attachment site: one is added on ``bracelet_link`` at ``pinch_site``'s pose.
# Allegro's palm origin sits at the finger bases with the palm box 9.5 cm behind it, so
# the mount transform offsets the hand 9.5 cm along the flange axis (physics.md §3).
#
# An embodiment is this file: every field of bench.embodiments.spec.EmbodimentSpec (units: m,
# rad, rad/s; quaternions wxyz), read by bench.embodiments.config. docs/embodiments.md says
# what each field means and how to write one for a new hand or arm.
name: allegro_gen3
# Folder holding MuJoCo Menagerie robot folders; exported as MENAGERIE_ROOT when set.
# null: $MENAGERIE_ROOT, then ../shared/menagerie beside the checkout, then a download.
menagerie_root: null
arm_robot: kinova_gen3
arm_file: gen3.xml
hand_robot: wonik_allegro
hand_file: right_hand.xml
flange_site: attachment_site
mount_pos: [0.0, 0.0, 0.095]
mount_quat: [1.0, 0.0, 0.0, 0.0]
base_pos: [0.0, 0.0, 0.2]
home_arm: [0.0043, 0.4633, -0.0838, 1.3943, -3.1027, -1.2852, -0.0825]
fingers:
  - name: thumb
    tip_body: th_tip
    tip_offset: [0.0, 0.0, 0.035]
    middle_body: th_medial
    contact_bodies: [th_proximal, th_medial, th_distal, th_tip]
  - name: index
    tip_body: ff_tip
    tip_offset: [0.0, 0.0, 0.019]
    middle_body: ff_medial
    contact_bodies: [ff_proximal, ff_medial, ff_distal, ff_tip]
  - name: middle
    tip_body: mf_tip
    tip_offset: [0.0, 0.0, 0.019]
    middle_body: mf_medial
    contact_bodies: [mf_proximal, mf_medial, mf_distal, mf_tip]
  - name: ring
    tip_body: rf_tip
    tip_offset: [0.0, 0.0, 0.019]
    middle_body: rf_medial
    contact_bodies: [rf_proximal, rf_medial, rf_distal, rf_tip]
palm_body: palm
palm_offset: [0.01, 0.0, -0.04]
palm_quat: [1.0, 0.0, 0.0, 0.0]
alpha: 1.6
fingertip_span: 0.298
arm_velocity_limits: [1.39, 1.39, 1.39, 1.39, 1.22, 1.22, 1.22]
hand_velocity_limit: 6.0
object_xy: [0.55, 0.1]
base_quat: [1.0, 0.0, 0.0, 0.0]
flange_site_pose: [bracelet_link, [0.0, 0.0, -0.061525], [0.0, 1.0, 0.0, 0.0]]
home_hand: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.2634, 0.0, 0.0, 0.0]
hand_kp_scale: 1.0
settling_time: 0.3
collision_excludes: [[base_link, shoulder_link]]
limit_overrides: {}
workspace: [[0.43, 0.67], [-0.1, 0.3]]
vector_middles: false
calibration: null
side: right   # which hand (left: given left-hand demonstrations, right ones mirrored)
