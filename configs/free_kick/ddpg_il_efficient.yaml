# DDPG independent learners (IL) on the 2 versus 2 free kick: configs/free_kick/ddpg_il.yaml
# (the paper's Table 1: its mapping, rewards, networks and exploration) with the options of
# docs/agents/ddpg.md ("Options beyond the paper") judged most likely to find the first goals
# sooner (issue 14), on a 50 000-episode budget:
# - n_step: 3: the goal's +20 reaches the decisions three macro actions before it in one update
#   instead of three (with gamma 0.9 and kicks of 5 steps a window spans up to 15 of the 20 s);
# - prioritized replay (alpha 0.6, beta 0.4 -> 1 over the run's 200 000 updates): the rare transitions
#   with large TD errors (a pass received, a shot on goal) are replayed more often;
# - 4 mini-batches of 1024 per episode instead of 1 of 4000: the same number of replayed rows
#   (4096 against 4000) but 4 actor-critic steps per episode instead of 1;
# - actor_gradient: inverting (Hausknecht & Stone 2016): the actor's logistic outputs saturate within a
#   few thousand episodes (the receiver's kick selector below 0.01 in every state, so the greedy receiver
#   never kicks) and the exact chain rule cannot bring them back; inverting gradients keep them live.
#   IL saturates harder (ddpg_il.yaml after 3000 episodes: both walk selectors above 0.99 in every
#   validation state, no kick at all in 50 validation episodes); with it, after 6000 episodes, only the
#   receiver's forward speed is saturated (in 55% of the states). JAL with it scored its first goals
#   (training 3903, validation 9800); IL's goals within 50 000 episodes are not measured yet
#   (docs/results/ddpg_efficient.md has every run).
# TD3's corrections (twin_critics, target_noise, policy_delay) are left off: in 5000-episode JAL runs
# (seed 0) the two with them on stayed on the blocked direct shot (validation return 1.5) while the
# same config without them reached 3.3 (the paper's config: 3.5); docs/agents/ddpg.md has the numbers.
# Validation is the paper's protocol, unchanged: every 200 episodes, 50 seeded episodes, exploration off.
name: ddpg_il_efficient_free_kick
seed: 0
env:
  id: free_kick
  kwargs:
    reward_mode: individual
learners:
  attackers:
    type: ddpg
    agents: [attacker_0, attacker_1]
    config:
      hidden_sizes: [64, 48, 32]
      gamma: 0.9
      time_unit: steps
      actor_lr: 0.001
      critic_lr: 0.001
      tau: 0.01
      buffer_size: 100000
      batch_size: 1024
      learning_starts: 4000
      updates_per_episode: 4
      updates_per_step: 0
      exploration: macro_epsilon
      epsilon: 0.5
      macro_selectors: 2
      macro_noise: 0.05
      n_step: 3
      twin_critics: false
      target_noise: 0.0
      policy_delay: 1
      prioritized: true
      priority_alpha: 0.6
      priority_beta: 0.4
      priority_beta_updates: 200000
      priority_eps: 1.0e-6
      actor_gradient: inverting
train:
  episodes: 50000
eval:
  every: 200
  episodes: 50
  seed: 1000000
checkpoint:
  every: 10000
