# DexH2R's primitive (paper Eq. 3-4): alpha-scaled keypoints about the object, all joints.
# One key per field of bench.retargeters.position.PositionConfig, same defaults
# (tests/retargeters/test_position.py checks they match). The registry builds it by name:
# bench.retargeters.make_retargeter("position", kinematics, **cfg).
control_rate: 10.0   # Hz, the paper's control rate
step_factor: 1.2     # d = step_factor * v_max / control_rate ("slightly above" v_max / f)
low_pass_alpha: null # output filter q <- a q + (1 - a) q_prev, a in (0, 1]; null = off
iterations: 3        # Gauss-Newton QPs per frame, warm-started from q_{t-1}
tolerance: 1.0e-5    # stop once the largest step entry is below this (rad)
energy_tolerance: 0.0 # stop once a step lowers the objective by less than this; 0 = off
damping: 1.0e-4      # Levenberg-Marquardt damping on the step
backtracks: 6        # most step halvings per iteration (backtracking line search)
solver: daqp         # qpsolvers backend
hand_only: false     # true: hold the arm at q_{t-1}, solve the hand only
self_collision: false # keep fingers apart (linearised finger-finger distance rows in every QP)
collision_margin: 0.002   # m kept between fingers
collision_detection: 0.02 # m; closer finger pairs get a row
norm_delta: 4.0e-3   # pull toward q_{t-1}, dex-retargeting units (weight here: 3 N 0.02 norm_delta; 0 = Eq. 3 as written)
