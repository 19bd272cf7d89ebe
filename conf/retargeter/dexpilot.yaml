# DexPilot retargeting (Handa et al. 2020, as dex-retargeting's DexPilotOptimizer codes it):
# fingertip-pair and palm->fingertip vectors with distance-dependent projection.
# One key per field of bench.retargeters.dexpilot.DexPilotConfig, same defaults.
control_rate: 10.0
step_factor: 1.2
low_pass_alpha: null # output filter q <- a q + (1 - a) q_prev, a in (0, 1]; null = off
iterations: 3
tolerance: 1.0e-5
energy_tolerance: 1.0e-5 # stop once a step lowers the loss by less than this (NLopt ftol_abs, as dex-retargeting)
damping: 1.0e-4
backtracks: 6
solver: daqp
hand_only: false
self_collision: false # keep fingers apart (linearised finger-finger distance rows in every QP)
collision_margin: 0.002   # m kept between fingers
collision_detection: 0.02 # m; closer finger pairs get a row
huber_delta: 0.03    # SmoothL1 beta (m)
norm_delta: 4.0e-3
scaling: null        # null = the embodiment's alpha
middles: null        # must stay null: DexPilot matches fingertip vectors only
project_dist: 0.03   # S1 pairs closer than this (m) become projected
escape_dist: 0.05    # S1 pairs farther than this (m) are released
eta1: 1.0e-4         # projected S1 reference length (m)
eta2: 3.0e-2         # projected S2 reference length (m)
