"""
Small learning tests that a broken algorithm cannot pass, and that a degenerate baseline cannot fake.

Pendulum-v1 is a Box task with a shaped reward, ``-(θ² + 0.1 θ̇² + 0.001 u²)``. The paper's GRPO
baseline (the same update with immediate rewards z-scored per rollout index) gets a real, non-zero
signal here, unlike on CartPole, where every reward is 1 and GRPO's advantages are exactly 0 (checked
below); but swinging the pendulum up means first moving away from the top, which only the return
rewards.

Budget, settings and thresholds come from ``python -m sb3_gr2po.benchmark.learning_check --task
pendulum`` (benchmarks/results/pendulum_learning.json, seeds 0-4: GR2PO -207 to -458, mean -301;
GRPO -1,291 to -1,529, mean -1,354; the thresholds were set on an earlier measurement with SB3's
initial std of 1, GR2PO -200 to -676); they are fixed here, not tuned per run.
"""

import numpy as np
import pytest

from sb3_gr2po.benchmark.learning_check import train_and_evaluate


@pytest.fixture(scope="module")
def scores():
    return {
        "return": [train_and_evaluate("pendulum", seed) for seed in (0, 2)],
        "reward": [train_and_evaluate("pendulum", 0, advantage_estimator="reward")],
    }


@pytest.mark.slow
def test_gr2po_learns_to_swing_the_pendulum_up(scores):
    assert np.mean(scores["return"]) >= -650, scores
    assert min(scores["return"]) >= -900, scores


@pytest.mark.slow
def test_the_immediate_reward_baseline_does_not_but_gets_a_signal(scores):
    assert scores["reward"][0] < -1000, scores
    assert np.mean(scores["return"]) - scores["reward"][0] > 500, scores


def test_the_grpo_signal_on_pendulum_is_not_degenerate():
    """Unlike CartPole's: the per-index z-scores of Pendulum's immediate rewards are far from zero."""
    from stable_baselines3.common.env_util import make_vec_env

    from sb3_gr2po import GR2PO

    def grpo_advantages(env_id):
        model = GR2PO("MlpPolicy", make_vec_env(env_id, n_envs=8, seed=0), n_steps=64, advantage_estimator="reward", seed=0)
        model.learn(512)
        return np.abs(model.rollout_buffer.advantages)

    assert grpo_advantages("Pendulum-v1").mean() > 0.5
    assert grpo_advantages("CartPole-v1").max() == 0.0  # why the CartPole comparison meant nothing


def test_the_checks_pin_every_learning_setting():
    """The thresholds were measured with these settings: none may come from the constructor's defaults, which can move
    (a new constructor argument fails this until the checks pin it)."""
    import inspect

    from sb3_gr2po import GR2PO
    from sb3_gr2po.benchmark.learning_check import TASKS

    not_learning = {"self", "policy", "env", "n_envs", "advantage_estimator", "seed", "verbose", "device", "tensorboard_log"}
    not_learning |= {
        "stats_window_size",
        "_init_setup_model",
        "rollout_buffer_class",
        "rollout_buffer_kwargs",
        "sde_sample_freq",
    }
    arguments = set(inspect.signature(GR2PO.__init__).parameters) - not_learning
    for task, (_, _, settings) in TASKS.items():
        assert arguments <= set(settings), (task, arguments - set(settings))
        assert "net_arch" in settings["policy_kwargs"], task
    # Pendulum's initial std as the constructor's log_std_init=None gave it when the thresholds were measured
    assert np.exp(TASKS["pendulum"][2]["policy_kwargs"]["log_std_init"]) == pytest.approx(2 * np.exp(-1))
