# ViViDex-SP (Chen et al., ICRA 2025): the state policy of ViViDex, one PPO policy per trajectory
# (bench.policies.vividex_sp.ViViDexSPConfig). Up to the pre-grasp frame P the Position
# retargeting primitive drives the robot; after it the policy moves the joint targets. Training
# settings per budget in budget.training.vividex_sp (incl. max_trajectories per cell).
pregrasp: both           # P: both = min(contact_frame - 1, last contact-free step of the primitive
                         # replayed alone); replay | contact_frame: one of the two
min_pregrasp_step: 7     # trajectories with P < 7 are excluded (ViViDex drops pregrasp_step < 7)
action_scale: 0.25       # after P: |x_t - x_{t-1}| <= action_scale * v_max * dt per joint
hold_steps: 5            # training episodes go on this many steps past the demonstration's end
# ViViDex's ObjectMimic reward after P, only while a robot geom touches the object
# (bench.policies.vividex_sp.rewards): exponents are linear in the errors (unit 1).
reward:
  contact_weight: 0.5                                  # per finger in contact
  object_pose: {weight: 10.0, decay: 50.0, unit: 1.0, threshold: 0.25}  # exp(-50(|c-c^| + 0.1 theta/pi)); terminate at |c-c^| >= 0.25 m
  rotation_weight: 0.1
  lift_bonus: 2.5                                      # both the demonstrated and the real COM 0.02 m up
  lift_threshold: 0.02
  fingertips: {weight: 4.0, decay: 10.0, unit: 1.0, threshold: null}  # exp(-10 mean |x - x^|) ...
  fingertip_gate: 0.01                                 # ... while |c - c^| < 1 cm
