# GraWoLF self-play on matching pennies (marl_envs/matrix_game.py): one state, two actions, one-hot features.
# The WoLF variant's policies spiral in to the mixed equilibrium (0.5, 0.5); with
# --set learners.*.config.variant=fast they spiral out to the pure strategies.
name: grawolf_matching_pennies
seed: 0
env:
  id: matrix_game
  kwargs: {game: matching_pennies}
learners:
  row:
    type: grawolf
    agents: [row]
    config: &grawolf
      variant: wolf
      beta: 0.2
      delta_win: 0.02
      delta_lose: 0.08
      gamma: 0.9
      time_unit: steps
  column:
    type: grawolf
    agents: [column]
    config: *grawolf
train:
  episodes: 6000
checkpoint:
  every: 1000
