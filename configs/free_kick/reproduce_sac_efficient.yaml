# `marl reproduce ddpg --approach sac`: the free-kick paper's experiment (IL and JAL, 10 runs each,
# validation every 200 episodes on 50 seeded episodes with exploration off) with soft actor-critic in
# place of DDPG: configs/free_kick/sac_il_efficient.yaml and sac_jal_efficient.yaml (the paper's
# networks, gamma, learning rates, tau and replay size; n-step 3, prioritized replay, 4 x 1024 updates
# per episode). docs/results/ddpg_efficient.md has what it measured and why.
#
# 20 000 episodes per run: 1 131-1 432 CPU seconds per JAL run on the machine the docs were measured
# on, so the 10 JAL runs, 2 at a time, are about 1.9 hours of both cores (IL about as much again).
# Runs resume: rerunning the command continues every run from its newest checkpoint, and a larger
# `episodes` extends finished runs (`--set episodes=35000`: 929-1 127 CPU seconds more per JAL run,
# about 1.5 hours of both cores for the ten). `--backend ray` spreads the runs over a Ray cluster.
# Its outputs go to runs/reproduce_sac_efficient by default.
il_config: configs/free_kick/sac_il_efficient.yaml
jal_config: configs/free_kick/sac_jal_efficient.yaml
approaches: [il, jal]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
episodes: 20000
jobs: 2
checkpoint_every: 5000
return_window: 200
run_overrides: []
