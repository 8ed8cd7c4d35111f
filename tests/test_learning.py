"""
Small learning tests that a broken algorithm cannot pass.

CartPole-v1: a random policy scores about 22; balancing to the 500-step limit needs a policy that
has actually learned. The paper's GRPO baseline (immediate rewards, which are all 1 in CartPole,
so z-scores carry almost no signal) serves as the "broken" control on the same budget.
Budget and thresholds come from sb3_gr2po/benchmark/cartpole_learning.py (seeds 0-2: GR2PO 459-500, GRPO
9-203; results/cartpole_learning.json); they are fixed here, not tuned per run.
"""

import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_gr2po import GR2PO

BUDGET = 20_480
SETTINGS = dict(n_steps=64, batch_size=256)  # n_envs 16 (default group), other defaults


def train_and_evaluate(seed, **kwargs):
    model = GR2PO("MlpPolicy", make_vec_env("CartPole-v1", n_envs=16, seed=seed), seed=seed, **SETTINGS, **kwargs)
    model.learn(BUDGET)
    mean, _ = evaluate_policy(model, make_vec_env("CartPole-v1", n_envs=1, seed=1000 + seed), n_eval_episodes=10)
    return mean


@pytest.mark.slow
def test_gr2po_learns_cartpole():
    scores = [train_and_evaluate(seed) for seed in (0, 1)]
    assert np.mean(scores) >= 350, scores


@pytest.mark.slow
def test_immediate_reward_baseline_does_not():
    assert train_and_evaluate(0, advantage_estimator="reward") < 200
