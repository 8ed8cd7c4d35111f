"""The SB3 API as a new user meets it: env ids, VecEnvs, callbacks, logging, resume, reproducibility."""

import numpy as np
import pytest
import torch as th
from reference import (
    reference_clip,
    reference_gae_constant_baseline,
    reference_gae_index_baseline,
    reference_returns,
    reference_zscores,
)
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

from sb3_gr2po import GR2PO

SMALL = dict(n_steps=16, batch_size=32, n_epochs=2)


def test_env_id_builds_a_group():
    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=4, seed=0, **SMALL)
    assert model.n_envs == 4 and model.env.num_envs == 4
    model.learn(128)
    assert model.num_timesteps == 128


def test_default_env_id_quick_start():
    model = GR2PO("MlpPolicy", "CartPole-v1", seed=0)
    assert (model.n_envs, model.n_steps, model.batch_size) == (4, 1024, 4096)  # one minibatch of the whole rollout
    model.learn(model.n_steps * model.n_envs)
    assert model.num_timesteps == 4096


def test_subproc_vec_env():
    env = make_vec_env("CartPole-v1", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
    try:
        model = GR2PO("MlpPolicy", env, seed=0, **SMALL)
        model.learn(64)
        assert model.num_timesteps == 64
    finally:
        env.close()


def test_vec_normalize_and_callbacks(tmp_path):
    env = VecNormalize(make_vec_env("Pendulum-v1", n_envs=2, seed=0))
    eval_env = VecNormalize(make_vec_env("Pendulum-v1", n_envs=1, seed=1), training=False)
    callbacks = [
        CheckpointCallback(save_freq=16, save_path=str(tmp_path), name_prefix="ckpt", save_vecnormalize=True),
        EvalCallback(eval_env, eval_freq=16, n_eval_episodes=1, log_path=str(tmp_path)),
    ]
    model = GR2PO("MlpPolicy", env, seed=0, **SMALL)
    model.learn(96, callback=callbacks, progress_bar=True)
    assert sorted(p.name for p in tmp_path.glob("ckpt_*_steps.zip"))
    assert (tmp_path / "evaluations.npz").exists()
    assert env.obs_rms.count > 96  # statistics were updated during the rollouts


class LocalsProbe(BaseCallback):
    def __init__(self):
        super().__init__()
        self.keys = set()
        self.steps = 0
        self.rollout_ends = 0

    def _on_step(self):
        self.steps += 1
        self.keys |= set(self.locals)
        return True

    def _on_rollout_end(self):
        self.rollout_ends += 1


def test_callback_sees_sb3_locals_and_can_stop():
    probe = LocalsProbe()
    model = GR2PO("MlpPolicy", "CartPole-v1", n_envs=2, seed=0, **SMALL)
    model.learn(64, callback=probe)
    assert probe.steps == 32 and probe.rollout_ends == 2
    assert {"new_obs", "rewards", "dones", "infos", "actions", "clipped_actions"} <= probe.keys

    class StopAt5(BaseCallback):
        def _on_step(self):
            return self.n_calls < 5

    model.learn(640, callback=StopAt5())
    assert model.num_timesteps == 10


def test_logger_keys(tmp_path):
    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, seed=0, target_kl=0.5, **SMALL)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(64)
    header = (tmp_path / "progress.csv").read_text().splitlines()[0].split(",")
    for key in (
        "train/policy_gradient_loss",
        "train/entropy_loss",
        "train/approx_kl",
        "train/clip_fraction",
        "train/loss",
        "train/std",
        "train/n_updates",
        "train/clip_range",
        "train/return_std_mean",
        "train/return_mean",
        "train/advantage_clip_fraction",
        "time/fps",
    ):
        assert key in header, key
    assert not [k for k in header if "value" in k or "explained_variance" in k]


def test_resume_keeps_counting():
    model = GR2PO("MlpPolicy", "CartPole-v1", n_envs=2, seed=0, **SMALL)
    model.learn(64)
    model.learn(64, reset_num_timesteps=False)
    assert model.num_timesteps == 128
    assert model._n_updates == 4 * SMALL["n_epochs"]


def _trained_weights(seed):
    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=3, seed=seed, **SMALL)
    model.learn(96)
    return [p.detach().clone() for p in model.policy.parameters()]


def test_same_seed_bitwise_identical_weights():
    first, second, other = _trained_weights(7), _trained_weights(7), _trained_weights(8)
    assert all(th.equal(a, b) for a, b in zip(first, second, strict=True))
    assert not all(th.equal(a, b) for a, b in zip(first, other, strict=True))


def test_torch_sampling_path_matches_seeding_too():
    """Policies outside the numpy fast path (here gSDE) sample with torch; still reproducible."""

    def weights():
        model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, seed=3, use_sde=True, sde_sample_freq=4, **SMALL)
        model.learn(64)
        return [p.detach().clone() for p in model.policy.parameters()]

    assert all(th.equal(a, b) for a, b in zip(weights(), weights(), strict=True))


def test_no_clipping_ablation_and_schedules():
    model = GR2PO(
        "MlpPolicy",
        "Pendulum-v1",
        n_envs=2,
        clip_range=None,
        learning_rate=lambda p: 1e-3 * p,
        advantage_clip=None,
        seed=0,
        **SMALL,
    )
    learning_rates = []

    class LearningRates(BaseCallback):
        def _on_rollout_start(self):
            learning_rates.append(self.model.policy.optimizer.param_groups[0]["lr"])

        def _on_step(self):
            return True

    model.learn(64, callback=LearningRates())
    logged = model.logger.name_to_value
    assert logged["train/clip_fraction"] == 0.0 and "train/clip_range" not in logged  # no ratio clipping at all
    assert model.advantage_clip is None and model.rollout_buffer.advantage_clip_fraction == 0.0
    # the schedule is evaluated at each update's progress remaining: 0.5 after the first of two rollouts, then 0
    assert learning_rates == pytest.approx([1e-3, 1e-3 * 0.5])
    assert model.policy.optimizer.param_groups[0]["lr"] == 0.0
    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, clip_range=lambda p: 0.3 * p + 0.01, seed=0, **SMALL)
    model.learn(64)
    assert model.logger.name_to_value["train/clip_range"] == pytest.approx(0.01)


def test_kl_early_stopping_stops():
    model = GR2PO(
        "MlpPolicy",
        "Pendulum-v1",
        n_envs=4,
        n_steps=32,
        batch_size=16,
        n_epochs=20,
        learning_rate=0.05,
        target_kl=1e-6,
        seed=0,
    )
    model.learn(128)
    assert model._n_updates < 20


def test_dummy_vec_env_of_gym_envs():
    import gymnasium as gym

    env = DummyVecEnv([lambda: gym.make("CartPole-v1")] * 2)
    model = GR2PO("MlpPolicy", env, seed=1, **SMALL)
    model.learn(32)
    action, _ = model.predict(np.zeros(4, np.float32), deterministic=True)
    assert action.shape == ()


@pytest.mark.parametrize("estimator", ["return", "reward", "gae_group", "gae_group_index"])
def test_every_estimator_is_the_one_the_update_uses(estimator):
    """The advantages train() saw are the named estimator's (the naive reference), not another's."""
    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=3, advantage_estimator=estimator, seed=0, **SMALL)
    model.learn(48)
    buffer = model.rollout_buffer
    rewards, starts = buffer.rewards.tolist(), buffer.episode_starts.tolist()
    signal = {
        "return": lambda: reference_returns(rewards, starts, model.gamma),
        "reward": lambda: rewards,
        "gae_group": lambda: reference_gae_constant_baseline(rewards, starts, model.gamma, model.gae_lambda),
        "gae_group_index": lambda: reference_gae_index_baseline(rewards, starts, model.gamma, model.gae_lambda),
    }[estimator]()
    expected = reference_clip(reference_zscores(signal, model.normalize_eps), model.advantage_clip)
    np.testing.assert_allclose(buffer.advantages, np.array(expected), rtol=1e-5, atol=1e-5)
    assert all(th.isfinite(p).all() for p in model.policy.parameters())


def test_linear_schedules_survive_a_last_rollout_past_the_budget():
    """SB3's progress goes below 0 when the last rollout overshoots; the zoo's lin_<value> must not go negative."""
    model = GR2PO(
        "MlpPolicy", "Pendulum-v1", n_envs=2, learning_rate=lambda p: 1e-3 * p, clip_range=lambda p: 0.2 * p, **SMALL
    )
    model.learn(40)  # two rollouts of 32: the second ends at progress 1 - 64/40 < 0
    assert model.policy.optimizer.param_groups[0]["lr"] == 0.0 and model._current_progress_remaining == 0.0


def test_the_command_line_trains_saves_and_points_to_the_zoo(tmp_path, capsys):
    """`python -m sb3_gr2po`: trains, evaluates on its own env, saves where asked, names the next step."""
    from sb3_gr2po.__main__ import main

    main(["--timesteps", "256", "--n-envs", "2", "--n-steps", "64", "--batch-size", "64", "--eval-episodes", "2",
          "--save", str(tmp_path / "m.zip"), "--verbose"])  # fmt: skip
    out = capsys.readouterr().out
    assert "CartPole-v1: 256 transitions in" in out and "deterministic evaluation over 2 episodes:" in out
    assert f"model saved to {tmp_path / 'm.zip'}" in out
    assert "python -m rl_zoo3.train --algo gr2po --env CartPole-v1" in out
    loaded = GR2PO.load(tmp_path / "m.zip")
    assert (loaded.num_timesteps, loaded.n_steps, loaded.batch_size) == (256, 64, 64)
