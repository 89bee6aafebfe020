# DDPG (independent learners with one shared actor-critic) on mpe2's cooperative navigation task with
# continuous actions: the same learner as configs/free_kick/ddpg_il.yaml, configured for another
# package's env, from this file alone. Three agents learn to cover three landmarks (mpe2's reward: half
# shared, half local); one actor-critic shared by the three, Gaussian exploration, 8 mini-batches of
# 1024 after each 25-step episode. `marl train configs/mpe/ddpg_simple_spread.yaml` (about 4 CPU-minutes):
# on its 50 validation episodes the greedy policy's return per agent goes from -26.8 (random actions) to -15.5.
name: ddpg_mpe_simple_spread
seed: 0
env:
  id: mpe2.simple_spread_v3:parallel_env
  kwargs:
    continuous_actions: true
    max_cycles: 25
learners:
  ddpg:
    type: ddpg
    agents: [agent_0, agent_1, agent_2]
    config:
      hidden_sizes: [64, 64]
      gamma: 0.95
      time_unit: steps
      actor_lr: 0.001
      critic_lr: 0.001
      tau: 0.01
      buffer_size: 100000
      batch_size: 1024
      learning_starts: 1024
      updates_per_episode: 8
      updates_per_step: 0
      exploration: gaussian
      gaussian_sigma: 0.1
train:
  episodes: 5000
eval:
  every: 500
  episodes: 50
checkpoint:
  every: 500
