# For CI and quick checks: the first 2 objects of each split, one demonstration each; the RL
# methods train for a few hundred steps on 4 train demonstrations (end to end, not to learn).
name: smoke
max_objects: 2
max_per_object: 1
training:
  # GeoRT's map, smaller than conf/retargeter/geort.yaml's (fields of its training config):
  # a map that runs end to end, not a fitted one
  geort:
    fk_samples: 20000
    fk_epochs: 2
    epochs: 3
    cloud_size: 10240
  dexh2r:
    total_steps: 256
    n_envs: 2
    n_steps: 64
    batch_size: 64
    n_epochs: 1
    checkpoint_every: 1
    max_train_demos: 4
    action_init: zero
    physics:  # the cpu budget's training physics (evaluation keeps conf/scene's)
      timestep: 0.004
      jacobian: sparse
      collision: hull
  vividex_sp:  # per trajectory, for each of the cell's demonstrations
    total_steps: 256
    n_envs: 2
    n_steps: 64
    batch_size: 64
    n_epochs: 1
    checkpoint_every: 1
    max_trajectories: null
