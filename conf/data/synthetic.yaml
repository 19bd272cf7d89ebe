# Human demonstrations: the embedded synthetic generator (default). One key per field of
# bench.human.pipeline.DataConfig; nested groups mirror SyntheticConfig, FilterConfig,
# SplitConfig and AugmentationConfig (keys left out keep the dataclass defaults).
source: synthetic
dexycb_path: null
dexycb_camera: null
files_path: null             # data=files: the folder of your own recordings
synthetic:
  trajectories_per_object: 25  # DexYCB has about 25 grasps per object
  seed: 0
  noise_sigma: 0.003           # m, Gaussian keypoint jitter (perception noise)
  noise_bias_sigma: 0.003      # m, slow keypoint bias
filter:
  contact_distance: 0.015      # m, fingertip-to-surface distance counted as contact
  max_penetration: 0.01        # m
  min_hold_fraction: 1.0       # share of post-lift frames that must hold an opposed grasp
split:
  test_fraction: 0.2           # of each seen object's trajectories held out as test_seen
  seed: 0
augment: true                  # false: the no_aug ablation
augmentation:
  samples_per_demo: 12         # accepted copies per train trajectory (paper: 14 -> 182)
  max_tries_per_demo: 48
  seed: 0
