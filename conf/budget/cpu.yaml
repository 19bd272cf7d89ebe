# Sized for a 2-core machine: a fixed subset of 3 demonstrations per object of each split
# (evenly spaced through the object's demonstrations sorted by id; the same for every method).
name: cpu
max_objects: null
max_per_object: 3
training:
  # DexH2R: one residual policy per embodiment and seed, sized to train in about an hour on
  # 2 cores. 4 envs, not 2: step times vary with contact, so 2 lockstep envs idle a quarter of
  # the time. They run in one worker process per core (PPOConfig.workers); the trainings in
  # results/ ran one process per env, which trains the same policy at the same speed
  # (benchmarks/train_speed.py measures both).
  dexh2r:
    total_steps: 300000
    n_envs: 4
    # processes (fork workers) or threads (every env in the training process): the same
    # policy either way, and the same PPO speed on 2 cores (benchmarks/train_speed.py)
    worker_kind: processes
    # lockstep (SB3: the policy in the training process, every env stepping once per policy
    # pass) or workers (each worker process runs the policy on its envs for a whole rollout;
    # other numbers than lockstep's; bench.policies.ppo.worker_rollouts). Every stored run: lockstep
    collection: lockstep
    n_steps: 256
    batch_size: 256
    n_epochs: 5
    # 3e-5, not 1e-4: at 1e-4 the LEAP seed-0 run's training success fell from the primitive's
    # level (SR_follow 7.5 % over its first 20 iterations, 0.4 % over its last 20); at 3e-5 it
    # rose (10.8 % to 23 %) and the test split's SR_follow went from 0 % to 30 % (docs/results.md)
    learning_rate: 3.0e-5
    # exp(-3) = 0.05: the accumulated residual turns exploration into a random walk on the
    # joint targets; benchmarks/exploration_noise.py (LEAP, 40 episodes) measured SR_follow
    # 25 % without noise, 12.5 % at -3 and 5 % at -2 (the value of the first cpu run)
    log_std_init: -3.0
    # the actor's output layer starts at 0, so the untrained policy is the Position primitive
    # exactly (SB3's small orthogonal start drifted the accumulated residual: LEAP test_seen,
    # seed 0, an untrained policy grasped 14.3 % against the primitive's 28.6 %)
    action_init: zero
    checkpoint_every: 10
    max_train_demos: null
    # The training envs' physics (evaluation keeps conf/scene's 2 ms, dense Jacobian):
    # 4 ms steps (25 substeps per control step, not 50), MuJoCo's sparse Jacobian and the
    # objects' convex hulls for collision.
    # benchmarks/training_physics.py measures the speed-up; docs/performance.md shows a
    # policy trained on it against one trained on the scene's physics.
    physics:
      timestep: 0.004
      jacobian: sparse
      collision: hull
  # ViViDex-SP: one policy per trajectory, on a fixed subset of max_trajectories = 4
  # demonstrations per cell (bench.policies.vividex_sp); one env and one torch thread, as a
  # sweep runs two cells at a time on 2 cores. Measured on LEAP (one trajectory, budget cpu,
  # a loaded 2-core machine): 77-94 env steps/s, so a trajectory trains in 3.6-4.5 min and a
  # cell in 15-19 min; the 6 cells of one embodiment in +sweep=table_simulation (2 splits x
  # 3 seeds, 2 at a time) in about 1 h.
  vividex_sp:
    total_steps: 20480
    n_envs: 1
    n_steps: 512
    batch_size: 128
    n_epochs: 5
    learning_rate: 3.0e-4
    torch_threads: 1
    max_trajectories: 4
