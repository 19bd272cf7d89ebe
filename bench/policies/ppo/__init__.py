"""PPO as both RL methods train it: the training loop over stable-baselines3 (:mod:`.training`),
vectorised envs on worker processes or threads (:mod:`.vec_env`), rollouts collected in the
workers (:mod:`.worker_rollouts`), the frozen observation normaliser (:mod:`.normalizer`) and
run files that cannot run code when loaded (:mod:`.storage`). No method's code lives here."""
