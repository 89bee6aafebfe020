# Random attacker v random defender on reach_circle_v0: the paper's starting policy for both sides and
# the "R v R" bar. Nothing learns; `marl train` with this config just plays and logs the episodes:
#   marl train configs/reach_circle/random.yaml --set train.episodes=1000
name: random_reach_circle
seed: 0
env:
  id: reach_circle
learners:
  attacker:
    type: random
    agents: [attacker]
    config: {gamma: 0.8, time_unit: seconds}   # only for the logged discounted returns
  defender:
    type: random
    agents: [defender]
    config: {gamma: 0.8, time_unit: seconds}
train:
  episodes: 1000
  reward_at: end
checkpoint:
  every: 0
