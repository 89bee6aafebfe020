# `marl reproduce ddpg --approach efficient`: the free-kick paper's experiment (IL and JAL, 10 runs
# each, validation every 200 episodes on 50 seeded episodes with exploration off) on the `_efficient`
# run configs: the paper's Table 1 plus n-step returns, prioritized replay, 4 x 1024 updates per episode
# and inverting gradients (docs/results/ddpg_efficient.md says why each). With them JAL seed 0 scored
# its first validation goal after 9 800 episodes, where the paper's configs scored none in 25 000.
#
# 50 000 episodes per run, the budget those configs were made for: a run is roughly 15-30 minutes of an
# idle core (docs/results/ddpg_efficient.md), so the 20 runs, 2 at a time, are about 2.5-5 hours on an
# idle 2-core machine (longer when it is shared). Runs resume: rerunning the command after an interruption continues every run from its
# newest checkpoint, and a larger `episodes` extends finished runs. `--backend ray` spreads the runs
# over a Ray cluster. Its outputs go to runs/reproduce_ddpg_efficient by default.
il_config: configs/free_kick/ddpg_il_efficient.yaml
jal_config: configs/free_kick/ddpg_jal_efficient.yaml
approaches: [il, jal]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
episodes: 50000
jobs: 2
checkpoint_every: 5000
return_window: 200
run_overrides: []
