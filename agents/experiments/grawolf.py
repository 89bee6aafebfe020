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
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.config import apply_overrides, dump_yaml, load_run_config, run_config_from_dict, to_dict
from agents.evaluation import challenge, evaluate, policy_config, random_like, scripted_like
from agents.sweep import BACKENDS, print_progress, run_jobs
from agents.trainer import Trainer

VARIANTS = ("wolf", "slow", "fast")
SIDES = ("attacker", "defender")
EVAL_SEED = 2_000_000  # every evaluation plays the same 1000 episodes (common random numbers)

# The paper's own statements (figures 2 and 3 are bar charts without printed values; see docs/results).
PAPER_WIN_RATE_SHARE = {"attacker": 0.923, "defender": 0.842}


@dataclass
class Protocol:
    """The protocol's sizes; the defaults are the paper's."""

    variants: tuple[str, ...] = VARIANTS
    seeds: int = 9
    episodes: int = 4000
    freeze_at: tuple[int, ...] = (3000, 3500, 4000)
    challenger_episodes: int = 4000
    eval_episodes: int = 1000
    challenger_variant: str = "wolf"  # the challengers' GraWoLF variant, or "same" as the frozen policy's
    config: str | None = None  # base run config (None: the embedded GraWoLF default)
    overrides: tuple[str, ...] = ()  # --set items applied to the base config
    workers: int | None = None

    @property
    def suffix(self) -> str:
        """What the summary's file names carry for this design: nothing for the default ``wolf``
        challengers, so that the two designs' tables and figures can sit side by side in one ``OUT``."""
        return "" if self.challenger_variant == "wolf" else f"_challengers_{self.challenger_variant}"

    def validate(self) -> None:
        for v in self.variants:
            if v not in VARIANTS:
                raise ValueError(f"variant {v!r}: expected one of {VARIANTS}")
        for name in ("seeds", "episodes", "challenger_episodes", "eval_episodes"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}")
        if self.challenger_variant not in (*VARIANTS, "same"):
            raise ValueError(f"challenger_variant {self.challenger_variant!r}: expected one of {(*VARIANTS, 'same')}")
        bad = [f for f in self.freeze_at if not 1 <= f <= self.episodes]
        if bad or not self.freeze_at:
            raise ValueError(f"freeze points {list(self.freeze_at)} must lie in 1..{self.episodes}")


# -- jobs (module level, so that worker processes can unpickle them) --------------------------------
def _base_config(protocol: Protocol) -> dict[str, Any]:
    config = load_run_config(protocol.config, protocol.overrides)
    return to_dict(config)


def train_job(job: dict[str, Any]) -> dict[str, Any]:
    """Self-play training of one (variant, seed); resumes an interrupted run, skips a finished one."""
    run_dir = Path(job["run_dir"])
    episodes = job["episodes"]
    done_marker = run_dir / "checkpoints" / f"ep_{episodes:08d}.ckpt"
    if not done_marker.exists():
        if (run_dir / "config.yaml").exists():
            trainer = Trainer.resume(run_dir, progress=False)
        else:
            raw = apply_overrides(job["base"], job["overrides"])
            trainer = Trainer(run_config_from_dict(raw, f"reproduce job {job['label']}"), run_dir, progress=False)
        if trainer.run().interrupted:
            raise KeyboardInterrupt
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
    protocol: Protocol, out: str | Path, stream: Any = None, backend: str = "local", address: str | None = None
) -> dict[str, Any]:
    """Run (or finish) the whole protocol under ``out``; returns the summary.

    ``backend``/``address``: where the runs go (:func:`agents.sweep.run_jobs`: local cores or Ray).
    """
    protocol.validate()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    base = _base_config(protocol)
    (out / "base_config.yaml").write_text(dump_yaml(load_run_config(protocol.config, protocol.overrides)))
    timings: dict[str, float] = {}
    seeds = range(protocol.seeds)
    common = [
        f"train.episodes={protocol.episodes}",
        "eval.every=0",
        "train.progress=off",
        "checkpoint.keep=last",
        f"checkpoint.keep_at=[{', '.join(str(f) for f in protocol.freeze_at)}]",
    ]
    train_jobs = [
        {
            "label": f"train {variant} seed {seed}",
            "variant": variant,
            "seed": seed,
            "run_dir": str(out / "train" / variant / f"seed{seed}"),
            "episodes": protocol.episodes,
            "base": base,
            "overrides": [
                *common,
                f"seed={seed}",
                f"learners.*.config.variant={variant}",
                f"name=grawolf_{variant}_seed{seed}",
            ],
        }
        for variant in protocol.variants
        for seed in seeds
    ]
    started = time.perf_counter()
    shares = run_jobs(
        train_job, train_jobs, protocol.workers, on_done=print_progress(len(train_jobs), stream),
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
    protocol: Protocol,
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


def plot_self_play(out: Path, variants: Sequence[str], window: int = 200) -> Path:
    """``OUT/self_play.png``: the attacker's discounted return during self-play, mean over seeds per variant."""
    from agents.plots import _pyplot, moving_average

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for variant in variants:
        curves = []
        for run_dir in sorted((out / "train" / variant).glob("seed*")):
            with open(run_dir / "metrics.jsonl") as file:
                rows = [json.loads(line) for line in file]
            curves.append(moving_average([r["discounted/attacker"] for r in rows if r["kind"] == "episode"], window))
        if not curves:
            continue
        length = min(len(c) for c in curves)
        stacked = np.array([c[:length] for c in curves])
        x = np.arange(1, length + 1)
        mean, std = stacked.mean(axis=0), stacked.std(axis=0)
        line = ax.plot(x, mean, label=f"{variant} ({len(curves)} seeds)")
        ax.fill_between(x, mean - std, mean + std, color=line[0].get_color(), alpha=0.15)
    ax.set_xlabel("self-play trial")
    ax.set_ylabel(f"attacker's discounted return (mean of {window})")
    ax.set_title("Self-play: both sides learning (band: std over seeds)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / "self_play.png"
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_summary(summary: dict[str, Any], out: Path, suffix: str = "") -> list[Path]:
    from agents.plots import bar_chart

    rvr = summary["RvR"]["mean"]

    def pair(stat: dict[str, float] | None) -> tuple[float, float]:
        return (stat["mean"], stat["std"]) if stat else (math.nan, 0.0)

    figure2 = {
        variant: {"L v R": pair(e.get("LvR")), "R v R": pair(summary["RvR"]), "R v L": pair(e.get("RvL"))}
        for variant, e in summary["variants"].items()
    }
    figure3 = {
        variant: {
            "challenger v learned defender": pair(e.get("challenger_v_defender")),
            "learned attacker v challenger": pair(e.get("challenger_v_attacker")),
        }
        for variant, e in summary["variants"].items()
    }
    return [
        bar_chart(
            figure2,
            out / f"figure2{suffix}.png",
            "Learned policies against a random opponent",
            "attacker's expected discounted reward",
            gamma=0.8,
        ),
        bar_chart(
            figure3,
            out / f"figure3{suffix}.png",
            "Learned policies against their challengers",
            "attacker's expected discounted reward",
            gamma=0.8,
            reference={"R v R": rvr},
        ),
    ]


# -- CLI --------------------------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="runs/reproduce_grawolf", help="output directory (default %(default)s)")
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS, help="variants to run")
    parser.add_argument("--seeds", type=int, default=9, help="repetitions, seeds 0..N-1 (default 9)")
    parser.add_argument("--episodes", type=int, default=4000, help="self-play trials (default 4000)")
    parser.add_argument(
        "--freeze-at",
        type=int,
        nargs="+",
        default=None,
        help="trials at which policies are frozen for challengers (default 3000 3500 4000, scaled with --episodes)",
    )
    parser.add_argument("--challenger-episodes", type=int, default=4000, help="challenger training trials")
    parser.add_argument("--eval-episodes", type=int, default=1000, help="trials per evaluation (default 1000)")
    parser.add_argument(
        "--challenger-variant",
        choices=(*VARIANTS, "same"),
        default="wolf",
        help="the challengers' GraWoLF variant (default wolf for every policy; 'same': the frozen policy's)",
    )
    parser.add_argument("--config", default=None, help="base run config (default: the embedded GraWoLF config)")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a key of the base config (repeatable)",
    )
    parser.add_argument("--workers", type=int, default=None, help="processes (default: every core)")
    parser.add_argument("--backend", choices=BACKENDS, default="local", help="local pool, or a Ray task per run")
    parser.add_argument("--address", help="Ray cluster for --backend ray (default: $RAY_ADDRESS or a local Ray)")


def run_from_args(args: argparse.Namespace) -> int:
    freeze = args.freeze_at
    if freeze is None:
        freeze = sorted({max(1, round(args.episodes * f)) for f in (0.75, 0.875, 1.0)})
    protocol = Protocol(
        variants=tuple(args.variants),
        seeds=args.seeds,
        episodes=args.episodes,
        freeze_at=tuple(freeze),
        challenger_episodes=args.challenger_episodes,
        eval_episodes=args.eval_episodes,
        challenger_variant=args.challenger_variant,
        config=args.config,
        overrides=tuple(args.overrides),
        workers=args.workers,
    )
    started = time.perf_counter()
    summary = run(protocol, args.out, backend=args.backend, address=args.address)
    print(markdown_table(summary))
    print(
        f"total wall time {time.perf_counter() - started:.0f} s; results in {args.out}/results{protocol.suffix}.md, "
        f"figures {args.out}/figure2{protocol.suffix}.png and figure3{protocol.suffix}.png"
    )
    return 0


__all__ = ["Protocol", "add_arguments", "run", "run_from_args", "summarise"]
