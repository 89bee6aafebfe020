# A GraWoLF attacker against the scripted blocker (reach_circle_v0's `block` defender: always action 3,
# the midpoint of the attacker and the centre). The blocker is the defender a pure "stay on the line"
# strategy gives; with the env's 0.1 s latency a faking attacker beats it, and this run shows GraWoLF
# finding the fake by itself in the paper's 4000 trials:
#   marl train configs/reach_circle/grawolf_vs_block.yaml
# `marl challenge runs/grawolf_vs_block --challenger attacker` trains a fresh attacker against the same
# frozen blocker: the paper's worst-case measure, applied to a scripted defender.
name: grawolf_vs_block
seed: 0
env:
  id: reach_circle
  kwargs: {}
learners:
  attacker:
    type: grawolf
    agents: [attacker]
    config:
      variant: wolf
      beta: 0.5
      delta_win: 3.0
      delta_lose: 12.0
      rate_decay: 0.0
      lam: 0.9
      gamma: 0.8
      time_unit: seconds
      num_tilings: 16
      tile_widths: [0.8, 1.6, 1.6, 0.8, 0.8, 1.6, 1.6]
      table_log2: 16
      decision_rule: true
  defender:
    type: scripted
    agents: [defender]
    config: {policy: block, gamma: 0.8, time_unit: seconds}
train:
  episodes: 4000
  reward_at: end
eval:
  every: 500
  episodes: 100
  seed: 1000000
checkpoint:
  every: 500
  keep: last
