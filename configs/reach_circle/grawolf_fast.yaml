# GraWoLF self-play on reach_circle_v0 with the 'fast' variant: the actor always steps with delta_lose
# (no WoLF switching), the paper's comparison for the challenger experiment. Otherwise the same as
# grawolf.yaml (the embedded default of `marl train`).
name: grawolf_fast_reach_circle
seed: 0
env:
  id: reach_circle
  kwargs: {}
learners:
  attacker:
    type: grawolf
    agents: [attacker]
    config: &grawolf
      variant: fast          # wolf (switching rates), slow (always delta_win), fast (always delta_lose)
      beta: 0.5              # critic step size, total over the 16 tilings
      delta_win: 3.0         # actor step size when winning
      delta_lose: 12.0       # actor step size when losing
      rate_decay: 0.0        # constant rates
      lam: 0.9               # Sarsa(lambda)
      gamma: 0.8             # per second, as in the paper
      time_unit: seconds
      num_tilings: 16
      # Observation [d, v_radial, v_tangential, defender x, y, vx, vy]: 0.8 m and 1.6 m/s tiles.
      tile_widths: [0.8, 1.6, 1.6, 0.8, 0.8, 1.6, 1.6]
      table_log2: 16
      decision_rule: true
  defender:
    type: grawolf
    agents: [defender]
    config: *grawolf
train:
  episodes: 4000
  reward_at: end             # the attacker's return is gamma^T, T the time it reached the circle
eval:
  every: 500
  episodes: 100
  seed: 1000000
checkpoint:
  every: 500
  keep: last
  keep_at: [3000, 3500, 4000]  # the policies the paper's challengers play against
