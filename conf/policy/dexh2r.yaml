# DexH2R (paper Sec. III): Position-retargeting primitives plus one residual PPO policy for all
# trajectories (bench.policies.dexh2r.DexH2RConfig). The ablation switches live here; training
# settings per budget in budget.training.dexh2r.
switching_step: 15       # t0: steps before the demonstration's lift frame where the reward switches
augmented_data: true     # false: train on the unaugmented demonstrations (no_aug)
primitives: true         # false: a_t = a_t^r only (no_prim)
contacts: true           # false: remove the binary finger contacts c_t from the state (no_contact)
dense_reward: true       # false: only the lift and following terms (no_dense_reward)
residual_scale: 0.5      # |a^r| <= residual_scale * v_max * dt per joint
hold_steps: 5            # training episodes go on this many steps past the demonstration's end
# The paper's reward table: weight, decay; unit (m) of the exponent's distances (not in the
# paper, see bench.policies.dexh2r.rewards); reset threshold.
reward:
  fingertips: {weight: 1.0, decay: 0.4, unit: 0.09, threshold: 0.1}
  fingerdips: {weight: 0.5, decay: 0.4, unit: 0.09, threshold: null}
  smoothness: {weight: 0.2, decay: 5.0, unit: 1.0, threshold: 0.5}
  reaching: {weight: 1.0, decay: 0.5, unit: 0.23, threshold: 0.17}
  following: {weight: 10.0, decay: 0.5, unit: 0.08, threshold: 34.0}
  lift_weight: 10.0
  lift_low: 0.01
  lift_high: 0.08
