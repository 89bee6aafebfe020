# Soft actor-critic with the macro head as independent learners (one actor-critic shared by both
# attackers) on the 2 versus 2 free kick, on the schedule of sac_jal_macro_budget.yaml:
# sac_il_macro.yaml with one update of 1024 per episode instead of four (the fused update), the actor's
# and critics' Adam step sizes falling linearly from 0.004 to 0.001 over 50 000 updates and target step
# tau 0.02. The paper's problem, networks, gamma and replay size are unchanged; validation is the
# paper's protocol. It gives IL the JAL's schedule for a comparison on the same budget.
# Like the JAL's budget config its networks read the observation without its five time bits
# (observation_features: free_kick_no_time), so that the two approaches differ only in how they share
# the team's decisions. docs/results/ddpg_efficient.md has what it measured: round nineteen (ten seeds
# without the clock); rounds sixteen and seventeen ran this file with observation_features: none.
name: sac_il_macro_budget_free_kick
seed: 0
env:
  id: free_kick
  kwargs:
    reward_mode: individual
learners:
  attackers:
    type: sac
    agents: [attacker_0, attacker_1]
    config:
      hidden_sizes: [64, 48, 32]
      gamma: 0.9
      time_unit: steps
      initial_alpha: 1.0
      target_entropy_per_dim: -1.0
      buffer_size: 100000
      updates_per_episode: 1
      update_impl: fused
      actor_lr: 0.004
      critic_lr: 0.004
      lr_decay_updates: 50000
      lr_final_fraction: 0.25
      alpha_lr: 0.001
      tau: 0.02
      batch_size: 1024
      learning_starts: 4000
      n_step: 3
      prioritized: true
      priority_alpha: 0.6
      priority_beta: 0.4
      priority_beta_updates: 200000
      observation_features: free_kick_no_time
      policy: macro
      discrete_target_entropy: 0.3
train:
  episodes: 50000
eval:
  every: 200
  episodes: 50
  seed: 1000000
checkpoint:
  every: 10000
