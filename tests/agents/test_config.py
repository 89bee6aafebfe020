"""Run configs: strict validation with errors naming the file and the key, overrides, the shipped configs."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from agents.config import (
    ConfigError,
    apply_overrides,
    default_config_text,
    dump_yaml,
    load_run_config,
    run_config_from_dict,
)
from agents.grawolf import Config as GraWoLFConfig

ROOT = Path(__file__).resolve().parents[2]


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "run.yaml"
    path.write_text(text)
    return path


BASE = """
learners:
  attacker: {type: grawolf, agents: [attacker]}
  defender: {type: random, agents: [defender]}
"""


@pytest.mark.parametrize(
    ("extra", "key", "what"),
    [
        ("trian: {episodes: 3}\n", "trian", "unknown key"),
        ("train: {episodes: many}\n", "train.episodes", "expected an integer"),
        ("train: {episodes: -3}\n", "train.episodes", "expected a value >= 0"),
        ("train: {episodes: 2.5}\n", "train.episodes", "expected an integer"),
        ("train: {reward_at: middle}\n", "train.reward_at", "expected one of"),
        ("eval: {episodes: 0}\n", "eval.episodes", "expected a value >= 1"),
        ("seed: true\n", "seed", "expected an integer"),
        ("env: {id: 3}\n", "env.id", "expected a string"),
        ("checkpoint: {keep_at: [10, x]}\n", r"checkpoint.keep_at\[1\]", "expected an integer"),
    ],
)
def test_bad_values_name_the_file_and_the_key(tmp_path, extra, key, what):
    path = write(tmp_path, BASE + extra)
    with pytest.raises(ConfigError, match=rf"{path}: {key}: .*{what}"):
        load_run_config(path)


@pytest.mark.parametrize(
    ("learners", "key", "what"),
    [
        ("  a: {type: grawolf, agents: [attacker], config: {betta: 0.1}}\n", "learners.a.config.betta", "unknown key"),
        ("  a: {type: grawolf, agents: [attacker], config: {lam: 1.5}}\n", "learners.a.config.lam", r"in \[0.0, 1.0\]"),
        (
            "  a: {type: grawolf, agents: [attacker], config: {variant: medium}}\n",
            "learners.a.config.variant",
            "expected one of",
        ),
        (
            "  a: {type: grawolf, agents: [attacker], config: {delta_win: 9.0, delta_lose: 1.0}}\n",
            "learners.a.config",
            "delta_win",
        ),
        ("  a: {type: sarsa, agents: [attacker]}\n", "learners.a.type", "unknown learner type 'sarsa'"),
        ("  a: {type: random}\n", "learners.a.agents", "required key is missing"),
        ("  a: {type: random, agents: []}\n", "learners.a.agents", "at least one agent"),
        (
            "  a: {type: random, agents: [x]}\n  b: {type: random, agents: [x]}\n",
            "learners.b.agents",
            "already controlled by learners.a",
        ),
        ("  a: {type: random, agents: [x], joint: maybe}\n", "learners.a.joint", "expected true or false"),
        ("  a: {type: random, agents: [x], seed: -1}\n", "learners.a.seed", "expected a value >= 0"),
        ("  a: {type: random, agents: [x], seed: true}\n", "learners.a.seed", "expected an integer"),
        ("  a: {type: random, agents: [x], seed: 1.5}\n", "learners.a.seed", "expected an integer"),
    ],
)
def test_bad_learner_entries(tmp_path, learners, key, what):
    path = write(tmp_path, "learners:\n" + learners)
    with pytest.raises(ConfigError, match=rf"{path}: {key}: .*{what}"):
        load_run_config(path)


def test_no_learners_and_bad_yaml(tmp_path):
    with pytest.raises(ConfigError, match="learners: expected at least one learner"):
        load_run_config(write(tmp_path, "seed: 1\n"))
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_run_config(write(tmp_path, "learners: [unclosed\n"))
    with pytest.raises(ConfigError, match="expected a mapping"):
        load_run_config(write(tmp_path, "- a list\n"))


def test_yaml_is_read_safely(tmp_path):
    path = write(tmp_path, BASE + "name: !!python/object/apply:os.system ['echo pwned']\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_run_config(path)


def test_overrides_set_nested_keys_with_yaml_values_and_wildcards():
    config = load_run_config(
        None,
        [
            "train.episodes=7",
            "learners.*.config.variant=slow",
            "eval.every=0",
            "learners.attacker.config.tile_widths=[1, 1, 1, 1, 1, 1, 1]",
        ],
    )
    assert config.train.episodes == 7 and config.eval.every == 0
    assert {e.config.variant for e in config.learners.values()} == {"slow"}
    assert config.learners["attacker"].config.tile_widths == [1.0] * 7
    assert isinstance(config.learners["defender"].config, GraWoLFConfig)
    with pytest.raises(ConfigError, match=r"with --set train.episodes=-1\): train.episodes"):
        load_run_config(None, ["train.episodes=-1"])
    with pytest.raises(ConfigError, match="expected key=value"):
        apply_overrides({}, ["train.episodes"])
    with pytest.raises(ConfigError, match="unknown key"):
        load_run_config(None, ["train.epsiodes=3"])


def test_the_embedded_default_is_the_shipped_config():
    assert default_config_text() == (ROOT / "configs" / "reach_circle" / "grawolf.yaml").read_text()
    config = load_run_config()
    assert config.train.episodes == 4000 and config.env.id == "reach_circle"
    assert config.learners["attacker"].config.tile_widths == [0.8, 1.6, 1.6, 0.8, 0.8, 1.6, 1.6]


# Run configs only: reproduce_*.yaml are the reproductions' own configs (tests/agents/test_sweep.py and
# tests/agents/test_ddpg_reproduce.py load them), not run configs.
MY_CONFIGS = sorted(
    path
    for path in [*(ROOT / "configs" / "reach_circle").glob("*.yaml"), *(ROOT / "configs" / "matrix").glob("*.yaml")]
    if not path.name.startswith("reproduce_")
)


@pytest.mark.parametrize("path", MY_CONFIGS, ids=lambda p: p.name)
def test_every_shipped_config_validates(path):
    config = load_run_config(path)
    assert config.learners


def test_resolved_config_round_trips():
    config = load_run_config(None, ["seed=5"])
    again = run_config_from_dict(yaml.safe_load(dump_yaml(config)), "dumped")
    assert again == config


def test_yaml_aliases_become_independent_copies(tmp_path):
    # The shipped circle configs give both learners one `config: &grawolf` block; a --set on one learner
    # must not reach the other through the shared object yaml.safe_load returns for the alias.
    for path in (None, ROOT / "configs" / "reach_circle" / "grawolf.yaml"):
        config = load_run_config(path, ["learners.attacker.config.beta=0.2"])
        assert config.learners["attacker"].config.beta == 0.2
        assert config.learners["defender"].config.beta == 0.5
        assert config.learners["attacker"].config is not config.learners["defender"].config
    raw = yaml.safe_load("a: &x {b: [1, 2]}\nc: *x\n")
    assert raw["a"] is raw["c"]  # what PyYAML does: one object for the anchor and its alias
    changed = apply_overrides(raw, ["a.b=[3]"])
    assert changed == {"a": {"b": [3]}, "c": {"b": [1, 2]}}


@pytest.mark.parametrize(
    ("module", "fields", "message"),
    [
        ("agents.grawolf", {"lam": 1.5}, r"agents\.grawolf\.Config: lam: expected a value in \[0\.0, 1\.0\], got 1\.5"),
        ("agents.grawolf", {"num_tilings": 2.5}, r"agents\.grawolf\.Config: num_tilings: expected an integer"),
        ("agents.grawolf", {"variant": "quick"}, r"variant: expected one of \['wolf', 'slow', 'fast'\]"),
        ("agents.random_learner", {"gamma": -0.1}, r"random_learner\.Config: gamma: expected a value in"),
        ("agents.scripted_learner", {"gamma": 2}, r"scripted_learner\.Config: gamma: expected a value in"),
    ],
)
def test_learner_configs_built_in_python_are_checked_like_yaml_ones(module, fields, message):
    # A config made in Python skips the YAML loader's checks; building the learner makes up for it.
    import importlib

    from agents.base import LearnerSpec
    from agents.config import check_params
    from marl_envs import reach_circle_v0

    config = importlib.import_module(module).Config(**fields)
    with pytest.raises(ValueError, match=message):
        check_params(config)
    env = reach_circle_v0.parallel_env()
    spec = LearnerSpec(
        "attacker", ("attacker",), env.observation_space("attacker"), env.action_space("attacker"),
        np.random.SeedSequence(0), (), env,
    )  # fmt: skip
    with pytest.raises(ValueError, match=message):
        importlib.import_module(module).build(spec, config)
