"""``marl reproduce grawolf``: the evaluation protocol of Bowling and Veloso (2003) on ``reach_circle_v0``.

For each variant (``wolf``, ``slow``, ``fast``) and seed:

1. self-play: both sides GraWoLF, ``episodes`` trials (4000), checkpoints kept at the freeze points;
2. against the random policy, ``eval_episodes`` trials (1000) each: learned attacker v random defender
   (L v R), random v learned (R v L), and random v random (R v R, once per seed);
3. challengers: each side is frozen at every freeze point (3000, 3500, 4000 trials) and a fresh GraWoLF
   learner trains ``challenger_episodes`` trials (4000) against it, then the pair is evaluated; the mean
   over the three freeze points is that side's worst case. The challenger is the ``wolf`` variant for
   every policy by default (one challenger algorithm, so the variants' worst cases are comparable);
   ``challenger_variant="same"`` gives each policy a challenger of its own variant;
4. exploitability: every frozen defender also meets the scripted ``feint`` attacker (circle while the
   line is blocked, dash once it opens: the latency fake), and a defender's exploitability is the mean
   over the freeze points of the better of its challenger and ``feint``; for reference, a challenger
   (the same GraWoLF challenger, same trials) also trains against the scripted ``block`` defender, the
   strategy that is unbeatable without latency.

Every run is an ordinary run directory under ``OUT`` (``train/``; ``challenge/``, named by the frozen
side, the freeze point and the challenger's variant; evaluations as JSON under ``eval/``), the jobs fan
out over the local cores with :func:`agents.sweep.run_jobs`, and a rerun skips whatever is finished (an
interrupted training run resumes from its checkpoint). The summary goes to
``OUT/results.json`` and ``OUT/results.md``, the bar charts to ``OUT/figure2.png`` (v random) and
``OUT/figure3.png`` (challengers), the self-play learning curves to ``OUT/self_play.png``; with
``challenger_variant="same"`` the summary files are ``results_challengers_same.*`` and
``figure*_challengers_same.png``, beside the default design's. The number
reported for a matchup is the attacker's expected discounted reward (gamma 0.8 per second, so
``0.8 ** T`` for an attacker reaching the circle after ``T`` seconds).

The protocol's sizes are the keys of ``configs/reach_circle/reproduce_grawolf.yaml`` (the paper's; the
same values are built in for a run outside a clone): ``--set KEY=VALUE`` changes one, each named flag
is the short spelling of a key, and a ``--set`` of a run-config key (``learners.*.config.beta=0.2``) is
added to ``overrides``, the base run config's.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.config import ConfigError, apply_overrides, dump_yaml, load_run_config, param, run_config_from_dict, to_dict
from agents.evaluation import challenge, evaluate, policy_config, random_like, scripted_like
from agents.experiments.figures import plot_self_play, plot_summary
from agents.experiments.jobs import check_jobs, train_job, train_run
from agents.experiments.protocol import add_common_arguments, check_ranges, default_config_path, load_experiment_config
from agents.sweep import print_progress, run_jobs

VARIANTS = ("wolf", "slow", "fast")
SIDES = ("attacker", "defender")
EVAL_SEED = 2_000_000  # every evaluation plays the same 1000 episodes (common random numbers)
FREEZE_FRACTIONS = (0.75, 0.875, 1.0)  # the paper's freeze points, 3000, 3500 and 4000 of 4000 trials
DEFAULT_CONFIG = Path("configs/reach_circle/reproduce_grawolf.yaml")

# The paper's own statements (figures 2 and 3 are bar charts without printed values; see docs/results).
PAPER_WIN_RATE_SHARE = {"attacker": 0.923, "defender": 0.842}


@dataclass
class ReproduceConfig:
    """What ``marl reproduce grawolf`` runs: the keys of ``configs/reach_circle/reproduce_grawolf.yaml``.

    The defaults are the paper's protocol (and that file's values). Build one with :func:`load_config`
    (YAML, ``--set``, flags; strictly checked) or in Python, then :meth:`validated`.
    """

    variants: tuple[str, ...] = VARIANTS  # GraWoLF variants trained in self-play: wolf, slow, fast
    seeds: int = param(9, low=1)  # repetitions per variant, seeds 0..N-1
    episodes: int = param(4000, low=1)  # self-play trials per run
    # Trials at which both sides are frozen for the challengers; None: 75 %, 87.5 % and 100 % of
    # episodes (the paper's 3000, 3500 and 4000 of 4000), so a smaller budget keeps the same shape.
    freeze_at: tuple[int, ...] | None = None
    challenger_episodes: int = param(4000, low=1)  # a challenger's training trials
    eval_episodes: int = param(1000, low=1)  # trials per evaluation (every matchup plays the same ones)
    challenger_variant: str = "wolf"  # the challengers' GraWoLF variant, or "same" as the frozen policy's
    config: str | None = None  # base run config (None: the embedded GraWoLF default)
    overrides: tuple[str, ...] = ()  # --set items applied to the base run config
    workers: int | None = None  # runs in parallel (None: every core)

    @property
    def suffix(self) -> str:
        """What the summary's file names carry for this design: nothing for the default ``wolf``
        challengers, so that the two designs' tables and figures can sit side by side in one ``OUT``."""
        return "" if self.challenger_variant == "wolf" else f"_challengers_{self.challenger_variant}"

    def validated(self, source: str = "<config>") -> ReproduceConfig:
        """This config checked, with ``freeze_at`` resolved; a ConfigError (a ValueError) naming the key
        and the value otherwise."""
        check_ranges(self, source)
        variants = tuple(self.variants)
        if not variants or any(v not in VARIANTS for v in variants) or len(set(variants)) != len(variants):
            raise ConfigError(
                f"{source}: variants: expected distinct values of {list(VARIANTS)}, at least one, got {list(variants)}"
            )
        if self.challenger_variant not in (*VARIANTS, "same"):
            raise ConfigError(
                f"{source}: challenger_variant: expected one of {[*VARIANTS, 'same']}, got {self.challenger_variant!r}"
            )
        if self.workers is not None and (isinstance(self.workers, bool) or self.workers < 1):
            raise ConfigError(f"{source}: workers: expected an integer >= 1 or null (every core), got {self.workers!r}")
        freeze = self.freeze_at
        if freeze is None:
            freeze = sorted({max(1, round(self.episodes * f)) for f in FREEZE_FRACTIONS})
        freeze = tuple(freeze)
        if not freeze or any(not 1 <= f <= self.episodes for f in freeze):
            raise ConfigError(
                f"{source}: freeze_at: expected trials in 1..{self.episodes} (episodes), at least one, "
                f"got {list(freeze)}"
            )
        return dataclasses.replace(self, variants=variants, freeze_at=freeze, overrides=tuple(self.overrides))


def load_config(
    path: str | Path | None = None, overrides: Sequence[str] = (), values: dict[str, Any] | None = None
) -> ReproduceConfig:
    """The reproduce config from YAML (None: the paper's defaults), ``--set`` items and flag ``values``
    (:func:`agents.experiments.protocol.load_experiment_config`), validated."""
    return load_experiment_config(ReproduceConfig, path, overrides, values, run_key="overrides")


# -- jobs (module level, so that worker processes can unpickle them) --------------------------------
def _base_config(protocol: ReproduceConfig) -> dict[str, Any]:
    config = load_run_config(protocol.config, protocol.overrides)
    return to_dict(config)


def self_play_job(job: dict[str, Any]) -> dict[str, Any]:
    """Self-play training of one (variant, seed), the one training job of :mod:`agents.experiments.jobs`
    (resumes an interrupted run, skips a finished one); returns the winning-rate shares of its last trial."""
    run_dir = Path(train_run(job)["run_dir"])
    last = None
    with open(run_dir / "metrics.jsonl") as file:
        for line in file:
            row = json.loads(line)
            if row["kind"] == "episode":
                last = row
    if last is None:
        raise ValueError(f"{run_dir}: training recorded no episodes")
    return {key: value for key, value in last.items() if key.endswith("_share")}


def eval_job(job: dict[str, Any]) -> dict[str, Any]:
    """One evaluation against the random policy (L v R, R v L or R v R), cached as JSON."""
    out = Path(job["out"])
    if out.exists():
        return json.loads(out.read_text())
    if job["matchup"] == "RvR":
        raw = apply_overrides(job["base"], job["overrides"])
        config = run_config_from_dict(raw, "reproduce R v R")
        for entry in config.learners.values():
            entry.type, entry.config = "random", random_like(entry.config)
    elif job["matchup"] == "FvL":
        config, _ = policy_config(job["run_dir"], job["checkpoint"], scripted={"attacker": "feint"})
    else:
        random_side = "defender" if job["matchup"] == "LvR" else "attacker"
        config, _ = policy_config(job["run_dir"], job["checkpoint"], random=[random_side])
    summary = evaluate(config, job["episodes"], job["eval_seed"])
    _write_json(out, summary)
    return summary


def challenge_job(job: dict[str, Any]) -> dict[str, Any]:
    """A fresh challenger against one side frozen at one checkpoint (or against the scripted blocker);
    cached as challenge.json."""
    run_dir = Path(job["run_dir"])
    out = run_dir / "challenge.json"
    if out.exists():
        return json.loads(out.read_text())
    challenger = "defender" if job["frozen"] == "attacker" else "attacker"
    if job["frozen"] == "block":
        challenger = "attacker"
        config = run_config_from_dict(apply_overrides(job["base"], job["overrides"]), "reproduce v block")
        config.learners["defender"] = scripted_like(config.learners["defender"], "block")
        path = "scripted block"
    else:
        config, path = policy_config(job["source"], job["checkpoint"], fresh=[challenger])
    config.seed = job["challenger_seed"]
    config.name = job["label"]
    config.train.progress = "off"
    config.checkpoint.keep_at = []
    variant = job.get("challenger_variant", "same")
    if variant == "same" and job["frozen"] == "block":
        variant = "wolf"  # a scripted blocker has no variant of its own
    if variant != "same":
        config.learners[challenger].config.variant = variant
    summary = challenge(config, job["episodes"], job["eval_episodes"], job["eval_seed"], run_dir=run_dir)
    summary["frozen"] = job["frozen"]
    summary["frozen_checkpoint"] = str(path)
    _write_json(out, summary)
    return summary


def _write_json(path: Path, data: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1))
    tmp.replace(path)


# -- the protocol -----------------------------------------------------------------------------------
def run(
    protocol: ReproduceConfig, out: str | Path, stream: Any = None, backend: str = "local", address: str | None = None
) -> dict[str, Any]:
    """Run (or finish) the whole protocol under ``out``; returns the summary.

    ``backend``/``address``: where the runs go (:func:`agents.sweep.run_jobs`: local cores or Ray).
    """
    protocol = protocol.validated()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    base = _base_config(protocol)
    (out / "base_config.yaml").write_text(dump_yaml(load_run_config(protocol.config, protocol.overrides)))
    timings: dict[str, float] = {}
    seeds = range(protocol.seeds)
    common = [
        "eval.every=0",
        "train.progress=off",
        "checkpoint.keep=last",
        f"checkpoint.keep_at=[{', '.join(str(f) for f in protocol.freeze_at)}]",
    ]
    train_jobs = [
        train_job(
            out / "train" / variant / f"seed{seed}",
            config=base,
            overrides=[
                *common,
                f"seed={seed}",
                f"learners.*.config.variant={variant}",
                f"name=grawolf_{variant}_seed{seed}",
            ],
            episodes=protocol.episodes,
            label=f"train {variant} seed {seed}",
            variant=variant,
            seed=seed,
        )
        for variant in protocol.variants
        for seed in seeds
    ]
    check_jobs(train_jobs)  # a bad base config or a run directory of another config fails before any run
    started = time.perf_counter()
    shares = run_jobs(
        self_play_job, train_jobs, protocol.workers, on_done=print_progress(len(train_jobs), stream),
        backend=backend, address=address,
    )  # fmt: skip
    timings["self_play_s"] = time.perf_counter() - started

    second: list[tuple[str, dict[str, Any]]] = []
    same = protocol.challenger_variant == "same"
    challenger_of = {v: v if same else protocol.challenger_variant for v in protocol.variants}
    for job in train_jobs:
        variant, seed, run_dir = job["variant"], job["seed"], job["run_dir"]
        for frozen in SIDES:
            for index, episode in enumerate(protocol.freeze_at):
                label = f"challenge {variant} seed {seed} {frozen}@{episode} by {challenger_of[variant]}"
                second.append(
                    (
                        "challenge",
                        {
                            "label": label,
                            "variant": variant,
                            "seed": seed,
                            "frozen": frozen,
                            "freeze": episode,
                            "source": run_dir,
                            "checkpoint": episode,
                            "run_dir": str(
                                out
                                / "challenge"
                                / variant
                                / f"seed{seed}"
                                / f"{frozen}_{episode}_by_{challenger_of[variant]}"
                            ),
                            "challenger_seed": 1000 + 100 * seed + 10 * SIDES.index(frozen) + index,
                            "challenger_variant": protocol.challenger_variant,
                            "episodes": protocol.challenger_episodes,
                            "eval_episodes": protocol.eval_episodes,
                            "eval_seed": EVAL_SEED,
                        },
                    )
                )
        for episode in protocol.freeze_at:
            second.append(
                (
                    "eval",
                    {
                        "label": f"FvL {variant} seed {seed} defender@{episode}",
                        "matchup": "FvL",
                        "variant": variant,
                        "seed": seed,
                        "freeze": episode,
                        "run_dir": run_dir,
                        "checkpoint": episode,
                        "episodes": protocol.eval_episodes,
                        "eval_seed": EVAL_SEED,
                        "out": str(out / "eval" / variant / f"seed{seed}" / f"FvL_{episode}.json"),
                    },
                )
            )
        for matchup in ("LvR", "RvL"):
            second.append(
                (
                    "eval",
                    {
                        "label": f"{matchup} {variant} seed {seed}",
                        "matchup": matchup,
                        "variant": variant,
                        "seed": seed,
                        "run_dir": run_dir,
                        "checkpoint": protocol.episodes,
                        "episodes": protocol.eval_episodes,
                        "eval_seed": EVAL_SEED,
                        "out": str(out / "eval" / variant / f"seed{seed}" / f"{matchup}.json"),
                    },
                )
            )
    block_variant = "wolf" if same else protocol.challenger_variant
    for seed in seeds:
        second.append(
            (
                "challenge",
                {
                    "label": f"challenge block seed {seed} by {block_variant}",
                    "variant": None,
                    "seed": seed,
                    "frozen": "block",
                    "base": base,
                    "overrides": [f"seed={seed}"],
                    "run_dir": str(out / "challenge" / "block" / f"seed{seed}" / f"block_by_{block_variant}"),
                    "challenger_seed": 1000 + 100 * seed + 50,
                    "challenger_variant": protocol.challenger_variant,
                    "episodes": protocol.challenger_episodes,
                    "eval_episodes": protocol.eval_episodes,
                    "eval_seed": EVAL_SEED,
                },
            )
        )
        second.append(
            (
                "eval",
                {
                    "label": f"RvR seed {seed}",
                    "matchup": "RvR",
                    "variant": None,
                    "seed": seed,
                    "base": base,
                    "overrides": [f"seed={seed}"],
                    "episodes": protocol.eval_episodes,
                    "eval_seed": EVAL_SEED,
                    "out": str(out / "eval" / "random" / f"seed{seed}" / "RvR.json"),
                },
            )
        )
    started = time.perf_counter()
    results = run_jobs(
        _dispatch, second, protocol.workers, on_done=print_progress(len(second), stream),
        backend=backend, address=address,
    )  # fmt: skip
    timings["evaluations_and_challengers_s"] = time.perf_counter() - started
    summary = summarise(protocol, train_jobs, shares, second, results)
    summary["timings"] = timings
    summary["protocol"] = asdict(protocol)
    _write_json(out / f"results{protocol.suffix}.json", summary)
    (out / f"results{protocol.suffix}.md").write_text(markdown_table(summary))
    plot_summary(summary, out, protocol.suffix)
    plot_self_play(out, protocol.variants)
    return summary


def _dispatch(item: tuple[str, dict[str, Any]]) -> dict[str, Any]:
    kind, job = item
    return challenge_job(job) if kind == "challenge" else eval_job(job)


def _mean_std(values: Sequence[float]) -> dict[str, float]:
    array = np.asarray(values, dtype=float)
    return {"mean": float(array.mean()), "std": float(array.std()), "n": int(array.size)}


def summarise(
    protocol: ReproduceConfig,
    train_jobs: Sequence[dict[str, Any]],
    shares: Sequence[dict[str, Any]],
    second: Sequence[tuple[str, dict[str, Any]]],
    results: Sequence[dict[str, Any]],
) -> dict[str, Any]:
    """Per variant, mean and std over seeds of every matchup (the attacker's discounted reward)."""
    key = "discounted/attacker/mean"
    per: dict[str, dict[str, dict[int, list[float]]]] = {}
    rvr, block = [], []
    # (variant, seed, freeze point) -> the defender's challenger's and feint's results there.
    worst: dict[tuple[str, int, int], dict[str, float]] = {}
    for (kind, job), result in zip(second, results, strict=True):
        if kind == "eval" and job["matchup"] == "RvR":
            rvr.append(result[key])
            continue
        if kind == "challenge" and job["frozen"] == "block":
            block.append(result[key])
            continue
        name = job["matchup"] if kind == "eval" else f"challenger_v_{job['frozen']}"
        if name in ("FvL", "challenger_v_defender"):
            worst.setdefault((job["variant"], job["seed"], job["freeze"]), {})[name] = result[key]
        per.setdefault(job["variant"], {}).setdefault(name, {}).setdefault(job["seed"], []).append(result[key])
    # Exploitability: at each freeze point the better of the challenger and the scripted fake.
    for (variant, seed, _), pair in worst.items():
        if len(pair) == 2:
            per[variant].setdefault("exploit_defender", {}).setdefault(seed, []).append(max(pair.values()))
    summary: dict[str, Any] = {"RvR": _mean_std(rvr), "variants": {}}
    if block:
        summary["challenger_v_block"] = _mean_std(block)
    for variant, matchups in per.items():
        entry = {}
        for name, by_seed in matchups.items():
            # Challengers, feint and exploitability: the mean over the freeze points is the seed's figure.
            entry[name] = _mean_std([float(np.mean(v)) for v in by_seed.values()])
        summary["variants"][variant] = entry
    for job, share in zip(train_jobs, shares, strict=True):
        variant_entry = summary["variants"].setdefault(job["variant"], {})
        for name, value in share.items():
            variant_entry.setdefault(name, []).append(value)
    for entry in summary["variants"].values():
        for name in [n for n, v in entry.items() if isinstance(v, list)]:
            entry[name] = _mean_std(entry[name])
    return summary


def seconds(value: float, gamma: float = 0.8) -> float:
    """The time ``T`` with ``gamma ** T == value``: the equivalent time to reach the circle."""
    return math.log(value) / math.log(gamma) if value > 0 else math.inf


def markdown_table(summary: dict[str, Any]) -> str:
    def cell(stat: dict[str, float] | None) -> str:
        if not stat:
            return "-"
        return f"{stat['mean']:.3f} ± {stat['std']:.3f} ({seconds(stat['mean']):.2f} s)"

    def share(stat: dict[str, float] | None) -> str:
        return "-" if not stat else f"{100 * stat['mean']:.1f}% ± {100 * stat['std']:.1f}"

    lines = [
        "Attacker's expected discounted reward (gamma 0.8 per second; in brackets the equivalent time to reach "
        "the circle), mean ± standard deviation over seeds.",
        "",
        f"R v R (random attacker v random defender): {cell(summary['RvR'])}",
        "",
        "| variant | L v R | R v L | challenger v learned defender | learned attacker v challenger |",
        "|---|---|---|---|---|",
    ]
    for variant, entry in summary["variants"].items():
        lines.append(
            f"| {variant} | {cell(entry.get('LvR'))} | {cell(entry.get('RvL'))} | "
            f"{cell(entry.get('challenger_v_defender'))} | {cell(entry.get('challenger_v_attacker'))} |"
        )
    lines += [
        "",
        "Exploitability of the learned defenders (frozen at the same freeze points): the scripted latency fake "
        "(`feint`) against them, and per freeze point the better of their challenger and `feint`. For "
        "reference, the same challenger against the scripted `block` defender: "
        f"{cell(summary.get('challenger_v_block'))}.",
        "",
        "| variant | feint v learned defender | exploitability: max(challenger, feint) |",
        "|---|---|---|",
    ]
    for variant, entry in summary["variants"].items():
        lines.append(f"| {variant} | {cell(entry.get('FvL'))} | {cell(entry.get('exploit_defender'))} |")
    lines += [
        "",
        "Share of actor updates that used the winning rate delta_win during self-play (paper, WoLF: attacker "
        "92.3%, defender 84.2%); in brackets the share in which the winning test held.",
        "",
        "| variant | attacker | defender |",
        "|---|---|---|",
    ]
    for variant, entry in summary["variants"].items():
        lines.append(
            f"| {variant} | {share(entry.get('attacker/win_rate_share'))} "
            f"({share(entry.get('attacker/winning_share'))}) | {share(entry.get('defender/win_rate_share'))} "
            f"({share(entry.get('defender/winning_share'))}) |"
        )
    timings = summary.get("timings")
    if timings:
        lines += ["", "Wall time: " + ", ".join(f"{k} {v:.0f}" for k, v in timings.items())]
    return "\n".join(lines) + "\n"


# -- CLI --------------------------------------------------------------------------------------------
# The named flags and the reproduce-config keys they set (the flags predate the config file).
FLAG_KEYS = {
    "variants": "variants",
    "seeds": "seeds",
    "episodes": "episodes",
    "freeze_at": "freeze_at",
    "challenger_episodes": "challenger_episodes",
    "eval_episodes": "eval_episodes",
    "challenger_variant": "challenger_variant",
    "config": "config",
    "workers": "workers",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common_arguments(
        parser,
        out="runs/reproduce_grawolf",
        config_help=f"the reproduce config (default: {DEFAULT_CONFIG} if present, else the built-in paper's protocol)",
    )
    # Every flag below defaults to None, "not given": the reproduce config's value stands.
    parser.add_argument("--variants", nargs="+", choices=VARIANTS, help="variants to run (key variants; default all)")
    parser.add_argument("--seeds", type=int, help="repetitions, seeds 0..N-1 (key seeds; default 9)")
    parser.add_argument("--episodes", type=int, help="self-play trials (key episodes; default 4000)")
    parser.add_argument(
        "--freeze-at",
        type=int,
        nargs="+",
        help="trials at which policies are frozen for challengers (key freeze_at; default 3000 3500 4000, "
        "scaled with --episodes)",
    )
    parser.add_argument(
        "--challenger-episodes", type=int, help="challenger training trials (key challenger_episodes; default 4000)"
    )
    parser.add_argument("--eval-episodes", type=int, help="trials per evaluation (key eval_episodes; default 1000)")
    parser.add_argument(
        "--challenger-variant",
        choices=(*VARIANTS, "same"),
        help="the challengers' GraWoLF variant (key challenger_variant; default wolf for every policy; 'same': the "
        "frozen policy's)",
    )
    parser.add_argument("--config", help="base run config (key config; default: the embedded GraWoLF config)")
    parser.add_argument("--workers", type=int, help="processes (key workers; default: every core)")


def config_from_args(args: argparse.Namespace) -> ReproduceConfig:
    """The reproduce config the command line asks for: the file, then ``--set``, then the named flags."""
    path = args.reproduce_config if args.reproduce_config is not None else default_config_path(DEFAULT_CONFIG)
    return load_config(path, args.overrides, {key: getattr(args, flag) for flag, key in FLAG_KEYS.items()})


def run_from_args(args: argparse.Namespace) -> int:
    protocol = config_from_args(args)
    started = time.perf_counter()
    summary = run(protocol, args.out, backend=args.backend, address=args.address)
    print(markdown_table(summary))
    print(
        f"total wall time {time.perf_counter() - started:.0f} s; results in {args.out}/results{protocol.suffix}.md, "
        f"figures {args.out}/figure2{protocol.suffix}.png and figure3{protocol.suffix}.png"
    )
    return 0


__all__ = ["DEFAULT_CONFIG", "ReproduceConfig", "add_arguments", "load_config", "run", "run_from_args", "summarise"]
