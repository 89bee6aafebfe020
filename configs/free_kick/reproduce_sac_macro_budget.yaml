# `marl reproduce ddpg --approach sac_macro_budget`: the free-kick paper's experiment (10 runs, validation
# every 200 episodes on 50 seeded episodes with exploration off) with soft actor-critic's macro head on
# the schedule that fits the budget of this project's 2-core machine: configs/free_kick/
# sac_jal_macro_budget.yaml (one update per episode, falling step sizes, the networks reading the
# observation without its clock). docs/results/ddpg_efficient.md (round eighteen) has what it
# measured: ten JAL runs of 50 000 episodes, two at a time, in about two hours of both cores.
#
# JAL only by default (the budget is for the ten JAL runs); `--set "approaches=[il, jal]"` adds IL on the
# same schedule and the same inputs without the clock (sac_il_macro_budget.yaml): a little less time
# again (an IL run took 850-1 230 CPU seconds here, a JAL run 1 310-1 630; the ten IL runs took
# 1 h 29 min; docs/results/ddpg_efficient.md, round nineteen). Runs resume: rerunning the
# command continues every run from its newest checkpoint.
# `--backend ray` spreads the runs over a Ray cluster. Its outputs go to runs/reproduce_sac_macro_budget
# by default.
il_config: configs/free_kick/sac_il_macro_budget.yaml
jal_config: configs/free_kick/sac_jal_macro_budget.yaml
approaches: [jal]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
episodes: 50000
jobs: 2
checkpoint_every: 5000
return_window: 200
run_overrides: []
