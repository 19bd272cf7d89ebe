# GeoRT (Yin et al. 2025): one key per field of bench.retargeters.geort.GeoRTRetargeterConfig,
# same defaults (tests/retargeters/test_geort.py checks they match). The map is trained once per
# embodiment, training set (the train split's human keypoints) and seed (training.seed plus the
# cell's seed: each seed of a sweep trains its own map) and cached under
# $BENCH_CACHE_DIR/geort/<embodiment>/.
control_rate: 10.0
step_factor: 1.2
low_pass_alpha: null # output filter q <- a q + (1 - a) q_prev, a in (0, 1]; null = off
wrist_iterations: 30     # palm-IK iterations per frame for the arm
training:                # bench.retargeters.geort_training.GeoRTConfig
  seed: 0
  hidden: 128
  fk_samples: 100000     # uniform joint samples for the neural FK (GeoRT: 100k)
  fk_epochs: 10
  fk_batch_size: 1024
  fk_lr: 0.003
  epochs: 30             # IK epochs over the fingertip clouds (GeoRT README: 30-50)
  batch_size: 2048
  lr: 0.0001             # AdamW
  weight_decay: 0.01
  cloud_size: 50000      # points per finger after 1 mm voxel downsampling
  voxel_size: 0.001
  direction_weight: 1.0
  chamfer_weight: 80.0
  curvature_weight: 0.1
  pinch_weight: 1.0
  collision_weight: 0.0  # GeoRT leaves collision out; > 0 enables the fingertip-proximity term
  direction_step: [0.001, 0.01]
  curvature_step: 0.002
  pinch_distance: 0.015
  pair_batch_size: 256
  collision_distance: 0.02
  collision_clearance: 0.03
  alpha_scaled: true     # human fingertips scaled by the embodiment's alpha (departs from GeoRT: s = 1)
  anchor_weight: 80.0    # ties mapped fingertips to the scaled human ones (0 = GeoRT's loss)
