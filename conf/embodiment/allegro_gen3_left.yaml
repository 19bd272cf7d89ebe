# Left allegro_gen3: its scene mirrored (x-z plane of the table) on the left hand model
# left_hand.xml, written by `python -m bench.embodiments.mirror allegro_gen3 allegro_gen3_left`
# (bench/embodiments/mirror.py says how each field is carried over). Hand map G:
# reflection [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]], offset [0.0, 0.0, 0.0] m,
# fit residual 0.00 mm; negated joints: ['ffj0', 'mfj0', 'rfj0'].
name: allegro_gen3_left
menagerie_root: null
arm_robot: kinova_gen3
arm_file: gen3.xml
hand_robot: wonik_allegro
hand_file: left_hand.xml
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
palm_quat: [0.0, 0.0, 0.0, 1.0]
alpha: 1.6
fingertip_span: null
arm_velocity_limits: [1.39, 1.39, 1.39, 1.39, 1.22, 1.22, 1.22]
hand_velocity_limit: 6.0
object_xy: [0.55, -0.1]
base_quat: [1.0, 0.0, 0.0, 0.0]
flange_site_pose: [bracelet_link, [0.0, 0.0, -0.061525], [0.0, 1.0, 0.0, 0.0]]
home_hand: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.2634, 0.0, 0.0, 0.0]
hand_kp_scale: 1.0
settling_time: 0.3
collision_excludes: [[base_link, shoulder_link]]
limit_overrides: {}
workspace: [[0.43, 0.67], [-0.3, 0.1]]
vector_middles: false
calibration: null
side: left
