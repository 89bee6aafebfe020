# DDPG joint-action learner (JAL) on the 2 versus 2 free kick, as in the paper (Table 1).
# One actor-critic over the 10-value joint action (attacker_0's 5 then attacker_1's 5) on the team
# reward (eq. 16), deciding whenever either attacker is ready; the state is attacker_0's 18 values.
# One mini-batch update of 4000 after each episode; validation every 200 episodes on 50 seeded
# episodes with exploration off (the eval block). The paper trained 400 000 episodes per run;
# `marl reproduce ddpg` runs this config over 10 seeds on the budget it is given.
name: ddpg_jal_free_kick
seed: 0
env:
  id: free_kick
  kwargs:
    reward_mode: team
learners:
  team:
    type: ddpg
    agents: [attacker_0, attacker_1]
    joint: true
    joint_observation: first
    team_reward: mean  # every attacker receives the same team reward: the mean is that reward
    config:
      hidden_sizes: [64, 48, 32]
      gamma: 0.9
      time_unit: steps
      actor_lr: 0.001
      critic_lr: 0.001
      tau: 0.01
      buffer_size: 100000
      batch_size: 4000
      learning_starts: 4000
      updates_per_episode: 1
      updates_per_step: 0
      exploration: macro_epsilon
      epsilon: 0.5
      macro_selectors: 2
      macro_noise: 0.05
train:
  episodes: 400000
eval:
  every: 200
  episodes: 50
  seed: 1000000
checkpoint:
  every: 10000
