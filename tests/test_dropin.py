"""Code written for SB3's PPO works with GR2PO: arguments, saved state, callbacks, modes, devices, learning."""

from __future__ import annotations

import json
import zipfile

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from envs import ShapedBoxEnv
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.envs import IdentityEnv, IdentityEnvBox, IdentityEnvMultiBinary, IdentityEnvMultiDiscrete
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from sb3_gr2po import GR2PO
from sb3_gr2po.common.mujoco_warnings import MuJoCoWarning, route_mujoco_warnings
from sb3_gr2po.gr2po import policies


def test_setting_only_n_steps_gives_a_working_model():
    model = GR2PO("MlpPolicy", make_vec_env("CartPole-v1", n_envs=2), n_steps=16)
    assert model.batch_size == 32  # the whole rollout: it holds fewer than 4096 transitions
    model.learn(64)
    assert GR2PO("MlpPolicy", "CartPole-v1").batch_size == 4096  # the whole default rollout, 1024 * 4: one minibatch
    assert GR2PO("MlpPolicy", make_vec_env("CartPole-v1", n_envs=16)).batch_size == 4096  # 1024 * 16 / 4
    assert GR2PO("MlpPolicy", make_vec_env("CartPole-v1", n_envs=17)).batch_size == 2176  # 17 * 128 divides 17 * 1024
    assert GR2PO.default_batch_size(1018) == 1018 and GR2PO.default_batch_size(2 * 8192) == 4096
    assert GR2PO.default_batch_size(2 * 4099) == 4096  # 4099 is prime: no divisor near the cap, a shorter last minibatch


def test_a_batch_size_the_user_passed_is_checked_and_warned_about():
    with pytest.raises(ValueError, match=r"batch_size must be an integer in \[1, 32\], got 64"):
        GR2PO("MlpPolicy", make_vec_env("CartPole-v1", n_envs=2), n_steps=16, batch_size=64)
    with pytest.warns(UserWarning, match="batch_size=7 does not divide the rollout of .* 30 transitions"):
        model = GR2PO("MlpPolicy", make_vec_env("CartPole-v1", n_envs=3), n_steps=10, batch_size=7, n_epochs=1)
    steps = []
    step = model.policy.optimizer.step
    model.policy.optimizer.step = lambda *args, **kwargs: steps.append(1) or step(*args, **kwargs)
    model.learn(30)
    assert len(steps) == 5  # ceil(30 / 7) minibatches, the last one of 2 transitions


@pytest.mark.parametrize("name", ["advantage_clip", "normalize_eps", "advantage_estimator"])
def test_rollout_buffer_kwargs_cannot_override_gr2po_arguments(name):
    value = {"advantage_clip": 1.0, "normalize_eps": 1e-3, "advantage_estimator": "reward"}[name]
    with pytest.raises(ValueError, match=f"rollout_buffer_kwargs may not set \\['{name}'\\]"):
        GR2PO("MlpPolicy", "CartPole-v1", n_envs=2, rollout_buffer_kwargs={name: value})


@pytest.mark.parametrize("name", ["gamma", "gae_lambda", "n_envs", "device", "group"])
def test_rollout_buffer_kwargs_cannot_override_what_the_buffer_takes_from_the_algorithm(name):
    """Without the check these were a bare "got multiple values for keyword argument" TypeError, and ``group``
    silently replaced the algorithm's group."""
    with pytest.raises(ValueError, match=f"rollout_buffer_kwargs may not set \\['{name}'\\]: the buffer takes them"):
        GR2PO("MlpPolicy", "CartPole-v1", n_envs=2, rollout_buffer_kwargs={name: None})


def test_numpy_scalar_learning_rate_and_clip_range_are_taken_as_python_floats(tmp_path):
    """What an Optuna trial or a numpy computation gives: SB3's FloatSchedule refuses np.float32 with an
    AssertionError about "the learning rate schedule" (even for clip_range); GR2PO takes them as floats."""
    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=8, learning_rate=np.float32(1e-3), clip_range=np.float32(0.25))
    assert type(model.learning_rate) is float and model.lr_schedule(1.0) == pytest.approx(1e-3)
    assert model.clip_range(0.5) == pytest.approx(0.25)
    assert model.policy.optimizer.param_groups[0]["lr"] == pytest.approx(1e-3)
    model.learn(16)
    model.save(tmp_path / "m.zip")
    assert GR2PO.load(tmp_path / "m.zip", learning_rate=np.float32(2e-4)).lr_schedule(1.0) == pytest.approx(2e-4)


def test_the_noise_generator_is_not_saved_and_is_reseeded_at_load(tmp_path):
    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=16, seed=5)
    model.learn(32)
    model.save(tmp_path / "m.zip")
    with zipfile.ZipFile(tmp_path / "m.zip") as archive:
        data = json.loads(archive.read("data"))
    assert "_action_noise_rng" not in data and "seed" in data
    loaded = GR2PO.load(tmp_path / "m.zip", env=make_vec_env("Pendulum-v1", n_envs=2))
    assert loaded._action_noise_rng.random() == np.random.default_rng(5).random()  # reseeded from `seed`


def test_fused_adam_only_where_torch_has_it(monkeypatch):
    env = make_vec_env("Pendulum-v1", n_envs=2)
    assert GR2PO("MlpPolicy", env, n_steps=8).policy.optimizer.defaults.get("fused") is policies.FUSED_ADAM_ON_CPU
    monkeypatch.setattr(policies, "FUSED_ADAM_ON_CPU", False)  # an older torch
    model = GR2PO("MlpPolicy", env, n_steps=8)
    assert not model.policy.optimizer.defaults.get("fused") and model.policy.optimizer.defaults["eps"] == 1e-5
    model.learn(16)


def test_callbacks_read_ppo_rollout_locals():
    seen = {}

    class Probe(BaseCallback):
        def _on_step(self):
            for key in ("obs", "actions", "clipped_actions", "new_obs", "rewards", "dones", "infos", "n_steps"):
                seen.setdefault(key, self.locals[key])
            return True

    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=3, n_steps=8)
    model.learn(24, callback=Probe())
    assert seen["obs"].shape == (3, 3) and seen["actions"].shape == (3, 1) and seen["rewards"].shape == (3,)
    assert len(seen["infos"]) == 3 and seen["n_steps"] == 0


def test_load_with_another_group_size_then_learn(tmp_path):
    GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=16, seed=0).learn(32).save(tmp_path / "m.zip")
    model = GR2PO.load(tmp_path / "m.zip", env=make_vec_env("Pendulum-v1", n_envs=6))
    model.learn(96, reset_num_timesteps=False)
    assert model.rollout_buffer.n_envs == 6 and model.rollout_buffer.advantages.shape == (16, 6)
    assert model.batch_size == 96  # batch_size=None follows the rollout: the whole new one of 16 x 6
    assert all(th.isfinite(p).all() for p in model.policy.parameters())


def test_load_with_a_smaller_group_predicts_and_learn_says_why_not(tmp_path):
    GR2PO("MlpPolicy", "Pendulum-v1", n_envs=4, n_steps=16, batch_size=64).save(tmp_path / "m.zip")  # a chosen 64
    model = GR2PO.load(tmp_path / "m.zip", env=make_vec_env("Pendulum-v1", n_envs=2))  # evaluating: fine
    assert model.predict(np.zeros((2, 3), np.float32))[0].shape == (2, 1)
    with pytest.raises(ValueError, match=r"batch_size must be an integer in \[1, 32\], got 64"):
        model.learn(32)


class BatchNormDropoutExtractor(BaseFeaturesExtractor):
    """As sb3-contrib's test_train_eval_mode: layers whose behaviour depends on the mode."""

    def __init__(self, observation_space: gym.Space):
        super().__init__(observation_space, 8)
        self.net = nn.Sequential(
            nn.Flatten(), nn.Linear(int(np.prod(observation_space.shape)), 8), nn.BatchNorm1d(8), nn.Dropout(0.5)
        )

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return self.net(observations)


def test_rollouts_and_predict_in_eval_mode_updates_in_train_mode():
    kwargs = dict(features_extractor_class=BatchNormDropoutExtractor, net_arch=[8])
    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, n_steps=16, batch_size=16, policy_kwargs=kwargs, seed=0)
    batch_norm = model.policy.features_extractor.net[2]
    modes = []

    class Probe(BaseCallback):
        def _on_step(self):
            modes.append(self.model.policy.training)
            return True

    start = batch_norm.num_batches_tracked.item()
    model.learn(32, callback=Probe())
    assert modes and not any(modes)  # every rollout step in eval mode
    # batch-norm statistics move only in train()'s steps: 2 minibatches x n_epochs per rollout (the log-prob pass and
    # the update's final scoring of its rows run in eval mode: none)
    assert model.n_epochs == 5 and batch_norm.num_batches_tracked.item() - start == 2 * 5 * 1
    obs = np.random.default_rng(0).normal(size=(4, 3)).astype(np.float32)
    first, _ = model.predict(obs, deterministic=True)
    second, _ = model.predict(obs, deterministic=True)
    np.testing.assert_array_equal(first, second)  # dropout off in predict


@pytest.mark.skipif(not th.cuda.is_available(), reason="needs a CUDA GPU (runs wherever one is present)")
def test_learns_on_cuda(tmp_path):
    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=4, n_steps=32, device="cuda", seed=0)
    model.learn(256)
    assert next(model.policy.parameters()).is_cuda
    model.save(tmp_path / "m.zip")
    assert GR2PO.load(tmp_path / "m.zip", device="cpu").predict(np.zeros(3, np.float32))[0].shape == (1,)


def test_no_mujoco_log_file_in_the_working_folder(tmp_path, monkeypatch):
    """gymnasium's half_cheetah.xml uses the deprecated settotalmass; MuJoCo's warning must not become a file."""
    monkeypatch.chdir(tmp_path)
    assert route_mujoco_warnings()  # what conftest and the package's command-line tools do
    with pytest.warns(MuJoCoWarning, match="settotalmass"):
        env = gym.make("HalfCheetah-v5")
    env.close()
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


# SB3's test_identity, one small identity env per action space, 20-step episodes, 8 envs, seed 0.
# Reached with seeds 0-2 at these budgets: 20.0 on every discrete space, 19.7-20.0 on Box (eps 0.5),
# -5.6 to -3.8 on the (2, 2) Box (untrained about -16); the thresholds sit below that, far above chance.
IDENTITY = [
    # (env, chance, threshold, budget)
    (lambda: IdentityEnv(4, ep_length=20), 5.0, 18.0, 8192),
    (lambda: IdentityEnvMultiDiscrete(3, ep_length=20), 20 / 9, 18.0, 8192),
    (lambda: IdentityEnvMultiBinary(3, ep_length=20), 20 / 8, 18.0, 8192),
    # P(|a - s| <= 0.5) for a, s uniform on [-1, 1] is 1 - 1.5² / 4
    (lambda: IdentityEnvBox(eps=0.5, ep_length=20), 20 * (1 - 1.5**2 / 4), 18.0, 8192),
    (ShapedBoxEnv, -16.0, -8.0, 16384),
]


@pytest.mark.slow
@pytest.mark.parametrize(
    "env_fn,chance,threshold,budget", IDENTITY, ids=["Discrete", "MultiDiscrete", "MultiBinary", "Box", "ShapedBox"]
)
def test_identity(env_fn, chance, threshold, budget):
    model = GR2PO("MlpPolicy", make_vec_env(env_fn, n_envs=8, seed=0), n_steps=64, learning_rate=3e-3, seed=0)
    model.learn(budget)
    mean, _ = evaluate_policy(model, make_vec_env(env_fn, n_envs=1, seed=100), n_eval_episodes=10)
    assert mean >= threshold > chance, mean


def test_a_globally_seeded_run_without_seed_is_reproduced_as_ppo_s_is():
    """SB3's set_random_seed(0) before GR2PO(...) with no seed=: the numpy actor's noise follows numpy's global state."""
    from stable_baselines3.common.utils import set_random_seed

    runs = []
    for _ in range(2):
        set_random_seed(0)
        model = GR2PO("MlpPolicy", make_vec_env("Pendulum-v1", n_envs=4, seed=0), n_steps=32, batch_size=64, n_epochs=1)
        model.learn(128)  # a Box-action MLP on CPU: sampled by the numpy actor
        runs.append(np.concatenate([p.detach().numpy().ravel() for p in model.policy.parameters()]))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_load_takes_the_policy_kwargs_given_at_construction(tmp_path):
    """normalize_observations="auto" names its extractor in the saved policy_kwargs: load(policy_kwargs=<the user's>) works."""
    kwargs = dict(net_arch=[32, 32])
    GR2PO("MlpPolicy", make_vec_env("Pendulum-v1", n_envs=2), n_steps=16, policy_kwargs=kwargs).save(tmp_path / "m.zip")
    model = GR2PO.load(tmp_path / "m.zip", policy_kwargs=kwargs)
    assert model.policy.features_extractor.__class__.__name__ == "NormalizingFlattenExtractor"
    with open(tmp_path / "m.zip", "rb") as stream:  # a stream is read again from its start
        assert GR2PO.load(stream, policy_kwargs=kwargs).normalize_observations is True
    with pytest.raises(ValueError, match="policy kwargs do not equal"):  # other kwargs are still told apart
        GR2PO.load(tmp_path / "m.zip", policy_kwargs=dict(net_arch=[64]))


def test_load_with_an_n_envs_other_than_the_env_s_is_refused_at_once(tmp_path):
    """SB3's load sets kwargs as attributes: n_envs=8 beside 4 envs failed at the first step with a reshape error."""
    GR2PO("MlpPolicy", make_vec_env("Pendulum-v1", n_envs=2), n_steps=16).save(tmp_path / "m.zip")
    with pytest.raises(ValueError, match=r"n_envs=8 at load: the env given decides how many envs there are \(4\)"):
        GR2PO.load(tmp_path / "m.zip", env=make_vec_env("Pendulum-v1", n_envs=4), n_envs=8)
    with pytest.raises(ValueError, match=r"n_envs=8 at load: .*\(none given\)"):
        GR2PO.load(tmp_path / "m.zip", n_envs=8)
    assert GR2PO.load(tmp_path / "m.zip", env=make_vec_env("Pendulum-v1", n_envs=4), n_envs=4).n_envs == 4  # agrees


def test_save_through_a_symlink_writes_its_target(tmp_path):
    (tmp_path / "runs").mkdir()
    (tmp_path / "latest.zip").symlink_to(tmp_path / "runs" / "target.zip")  # dangling until the first save
    model = GR2PO("MlpPolicy", make_vec_env("Pendulum-v1", n_envs=2), n_steps=16)
    model.save(tmp_path / "latest.zip")
    assert (tmp_path / "latest.zip").is_symlink() and (tmp_path / "runs" / "target.zip").stat().st_size > 1000
    assert GR2PO.load(tmp_path / "latest.zip").n_steps == 16


def test_a_policy_changed_during_a_rollout_is_refused_and_one_changed_at_its_start_is_sampled():
    """Old log-probabilities come after the rollout: a callback annealing log_std at a step would break the ratio."""
    import torch as th
    from stable_baselines3.common.callbacks import BaseCallback

    class Anneal(BaseCallback):
        def __init__(self, at_start: bool):
            super().__init__()
            self.at_start = at_start

        def _on_rollout_start(self) -> None:
            if self.at_start:
                with th.no_grad():
                    self.model.policy.log_std.fill_(-6.0)

        def _on_step(self) -> bool:
            if not self.at_start and self.n_calls == 2:
                with th.no_grad():
                    self.model.policy.log_std.data.fill_(-6.0)  # .data: no version counter would see it
            return True

    model = GR2PO("MlpPolicy", make_vec_env("Pendulum-v1", n_envs=2), n_steps=16, batch_size=32, n_epochs=1)
    with pytest.raises(ValueError, match=r"the policy's log_std changed during the rollout .*on_rollout_start"):
        model.learn(32, callback=Anneal(at_start=False))
    model = GR2PO("MlpPolicy", make_vec_env("Pendulum-v1", n_envs=2), n_steps=16, batch_size=32, n_epochs=1, seed=0)
    model.learn(32, callback=Anneal(at_start=True))
    # sampled with the annealed std (e^-6) and scored under it: a log-density near +4.6, where the initial std gives -0.5
    assert 3.0 < model.rollout_buffer.log_probs.mean() < 6.0


def test_the_ignored_critic_net_arch_is_said_once_not_at_every_load(tmp_path):
    import warnings

    with pytest.warns(UserWarning, match=r"net_arch\['vf'\] is ignored"):
        model = GR2PO("MlpPolicy", make_vec_env("Pendulum-v1", n_envs=2), n_steps=16,
                      policy_kwargs=dict(net_arch=dict(pi=[32], vf=[64])))  # fmt: skip
    model.save(tmp_path / "m.zip")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning at all
        assert GR2PO.load(tmp_path / "m.zip").policy.net_arch == [32]
