# `marl reproduce grawolf`: the evaluation protocol of Bowling & Veloso, "Simultaneous Adversarial
# Multi-Robot Learning" (IJCAI 2003), on reach_circle_v0. These are the paper's sizes and the values
# built into agents/experiments/grawolf.py (used when this file is not there). Any key can be changed
# on the command line: `--set episodes=2000`, or its flag (`--episodes 2000`); `--set` with a run-config
# key (`--set learners.*.config.beta=0.2`) is added to `overrides`. About 16 minutes on an idle
# 2-core machine (docs/results/grawolf.md).
variants: [wolf, slow, fast]  # GraWoLF variants trained in self-play, one set of runs each
seeds: 9  # runs per variant, seeds 0..8
episodes: 4000  # self-play trials per run
# Trials at which both sides are frozen for the challengers; null: 75 %, 87.5 % and 100 % of
# `episodes`, the paper's 3000, 3500 and 4000 here (and the same shape for a smaller budget).
freeze_at: null
challenger_episodes: 4000  # a challenger's training trials against a frozen policy
eval_episodes: 1000  # trials per evaluation; every matchup plays the same seeded trials
# The challengers' GraWoLF variant: wolf for every policy (one opponent algorithm, so the variants'
# worst cases compare), or `same` as the frozen policy's (writes results_challengers_same.*).
challenger_variant: wolf
config: null  # base run config (null: the embedded GraWoLF default, configs/reach_circle/grawolf.yaml's)
overrides: []  # run-config `key=value` overrides applied to the base config, e.g. ['learners.*.config.beta=0.2']
workers: null  # runs in parallel (null: every core)
