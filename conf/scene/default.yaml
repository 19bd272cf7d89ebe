# Physics and layout of the table-top scene: one key per field of
# bench.scenes.table_top.SceneConfig, same defaults (tests/test_cli.py checks they match).
control_dt: 0.1          # control period (s): the paper's 10 Hz
timestep: 0.002          # physics step (s)
impratio: 10.0           # frictional-to-normal impedance ratio (elliptic cones)
object_scale: null       # scale about the YCB frame; null = the embodiment's alpha
object_mass: real        # real: YCB mass whatever the scale; scaled: mass x scale^3
collision: coacd         # coacd: cached convex decomposition; hull: convex hull (fast)
object_friction: [1.5, 0.005, 0.0001]  # sliding, torsional, rolling
object_condim: 4
table_center: [0.65, 0.0]
table_half_size: [0.45, 0.7, 0.02]
max_object_speed: 5.0    # m/s; faster counts as unstable
max_joint_speed: 60.0    # rad/s; faster counts as unstable
workspace_bounds: [[-1.5, -1.5, -0.8], [2.0, 1.5, 2.0]]  # the floor is at z = -0.75
keypoint_distance: 0.05  # object keypoints at +-l along its axes (m)
setpoint_stages: 10       # new targets reach the servos in 10 linear steps per control period
jacobian: auto          # MuJoCo's constraint Jacobian: auto (dense below 60 DoFs), dense or sparse
