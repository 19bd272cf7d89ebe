# Vector retargeting (AnyTeleop / dex-retargeting VectorOptimizer): palm->fingertip vectors,
# hand joints only, arm from the wrist tracker. One key per field of
# bench.retargeters.vector.VectorConfig, same defaults.
control_rate: 10.0
step_factor: 1.2
low_pass_alpha: null # output filter q <- a q + (1 - a) q_prev, a in (0, 1]; null = off
iterations: 3
tolerance: 1.0e-5
energy_tolerance: 1.0e-5 # stop once a step lowers the loss by less than this (NLopt ftol_abs, as dex-retargeting)
damping: 1.0e-4
backtracks: 6
solver: daqp
hand_only: false     # true: hold the arm at q_{t-1} instead of tracking the human wrist
self_collision: false # keep fingers apart (linearised finger-finger distance rows in every QP)
collision_margin: 0.002   # m kept between fingers
collision_detection: 0.02 # m; closer finger pairs get a row
huber_delta: 0.02    # SmoothL1 beta on each vector's error norm (m)
norm_delta: 4.0e-3   # weight of |q_h - q_h,t-1|^2 (in the objective, not gradient-only)
scaling: null        # human vector scale; null = the embodiment's alpha
middles: null        # add palm->middle vectors; null = the embodiment's choice (Shadow: yes)
