# The paper's scale, for GPU and cluster users: every demonstration of each test split.
name: paper
max_objects: null
max_per_object: null
training:
  # DexH2R at the paper's settings (learning rate 1e-5, batch 32768, horizon 32): 1024
  # environments x 32 steps per iteration, one minibatch per epoch. The paper does not give
  # its step count; 200M is our estimate of its 16.5 h LEAP training on one GPU.
  dexh2r:
    total_steps: 200000000
    n_envs: 1024
    n_steps: 32
    batch_size: 32768
    n_epochs: 5
    learning_rate: 1.0e-5
    log_std_init: -3.0     # as budget cpu (benchmarks/exploration_noise.py)
    action_init: zero      # as budget cpu: the untrained policy is the primitive
    checkpoint_every: 50
    max_train_demos: null
  # ViViDex-SP at ViViDex's PPO settings (agent/ppo.yaml: 32 envs x 128 steps, batch 256,
  # 5 epochs, lr 1e-5, gamma 0.95, GAE 0.95, entropy 0.001, log std -1.6), for every test
  # trajectory; ViViDex trains 100M steps per trajectory, we set 10M.
  vividex_sp:
    total_steps: 10000000
    n_envs: 32
    n_steps: 128
    batch_size: 256
    n_epochs: 5
    learning_rate: 1.0e-5
    gamma: 0.95
    gae_lambda: 0.95
    ent_coef: 0.001
    log_std_init: -1.6
    checkpoint_every: 50
    max_trajectories: null
