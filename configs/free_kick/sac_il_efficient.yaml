# Soft actor-critic (agents/sac) as independent learners (one actor-critic shared by both attackers)
# on the 2 versus 2 free kick, on the paper's problem: the IL mapping, individual rewards (eq. 9),
# networks (64-48-32), gamma, learning rates, tau and replay size of ddpg_il.yaml (Table 1), with
# the DDPG _efficient configs' n-step returns, prioritized replay and 4 x 1024 updates per episode.
# SAC's squashed-Gaussian samples replace the paper's macro epsilon-greedy exploration, and its
# entropy term keeps the actor's outputs from collapsing. Validation is the paper's protocol: every
# 200 episodes, 50 seeded episodes, no exploration.
name: sac_il_efficient_free_kick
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
      actor_lr: 0.001
      critic_lr: 0.001
      alpha_lr: 0.001
      initial_alpha: 1.0
      target_entropy_per_dim: -1.0
      tau: 0.01
      buffer_size: 100000
      batch_size: 1024
      learning_starts: 4000
      updates_per_episode: 4
      n_step: 3
      prioritized: true
      priority_alpha: 0.6
      priority_beta: 0.4
      priority_beta_updates: 200000
      observation_features: none
train:
  episodes: 50000
eval:
  every: 200
  episodes: 50
  seed: 1000000
checkpoint:
  every: 10000
