"""A short learning check on the circle task (slow: excluded from the default run; pytest -m slow)."""

import pytest

from agents.config import load_run_config
from agents.evaluation import evaluate, policy_config
from agents.trainer import Trainer


@pytest.mark.slow
def test_a_few_hundred_self_play_trials_beat_random(tmp_path):
    # 1200 trials: the attacker beats random within 400; the defender needs more to be clearly (0.05)
    # better than random over the 400 evaluation episodes (margins on seeds 0-2: 0.03-0.15 after 800
    # trials, 0.06-0.25 after 1200).
    run_dir = tmp_path / "run"
    config = load_run_config(None, ["train.episodes=1200", "eval.every=0", "checkpoint.every=0", "train.progress=off"])
    Trainer(config, run_dir).run()
    learned_v_random, _ = policy_config(run_dir, random=["defender"])
    random_v_random, _ = policy_config(run_dir, random=["attacker", "defender"])
    random_v_learned, _ = policy_config(run_dir, random=["attacker"])
    lvr = evaluate(learned_v_random, 400, seed=2_000_000)["discounted/attacker/mean"]
    rvr = evaluate(random_v_random, 400, seed=2_000_000)["discounted/attacker/mean"]
    rvl = evaluate(random_v_learned, 400, seed=2_000_000)["discounted/attacker/mean"]
    assert lvr > rvr + 0.05, (lvr, rvr)
    assert rvl < rvr - 0.05, (rvl, rvr)
