# `marl reproduce ddpg`: the free-kick paper's experiment (IL and JAL, 10 runs each, validation every
# 200 episodes on 50 seeded episodes with exploration off), on a budget this 2-core machine can afford.
#
# The paper trained 400 000 episodes per run. One run trains at 80-90 episodes per second of one core
# (benchmarks/ddpg_speed.py, from a JAL policy 25 000 episodes in), so the paper's 20 runs x 400 000
# episodes are 25-28 core-hours: use `--full` (or `--set episodes=400000`) where there is a cluster's
# worth of time. This default, 20 runs x 50 000 episodes, 2 at a time, is about 1 M
# episodes: roughly 2 hours on this 2-core machine when nothing else runs on it (longer when shared). It
# shows the early learning stages, not the paper's final success rates (see docs/results/ddpg.md).
il_config: configs/free_kick/ddpg_il.yaml
jal_config: configs/free_kick/ddpg_jal.yaml
approaches: [il, jal]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
episodes: 50000
jobs: 2
checkpoint_every: 5000
return_window: 200
run_overrides: []
