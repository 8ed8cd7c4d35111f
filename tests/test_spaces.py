"""Every action space, Box/image/Dict observations, and the actor-only parameter set."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from envs import ShapedBoxEnv, TinyImageEnv
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.envs import (
    IdentityEnv,
    IdentityEnvBox,
    IdentityEnvMultiBinary,
    IdentityEnvMultiDiscrete,
    SimpleMultiObsEnv,
)
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_gr2po import GR2PO
from sb3_gr2po.common.distributions import FastDiagGaussianDistribution
from sb3_gr2po.gr2po.numpy_actor import NumpyGaussianActor

SMALL = dict(n_steps=16, batch_size=32, n_epochs=2, seed=0)


def vec(env_fn, n=2):
    return make_vec_env(env_fn, n_envs=n, seed=0)


SPACES = [
    lambda: IdentityEnvBox(ep_length=10),
    ShapedBoxEnv,
    lambda: IdentityEnv(4, ep_length=10),
    lambda: IdentityEnvMultiDiscrete(3, ep_length=10),
    lambda: IdentityEnvMultiBinary(3, ep_length=10),
]
SPACE_IDS = ["Box", "ShapedBox", "Discrete", "MultiDiscrete", "MultiBinary"]


@pytest.mark.parametrize("env_fn", SPACES, ids=SPACE_IDS)
def test_action_shapes_are_sb3_ppo_shapes(env_fn):
    """predict, the rollout's env actions and the stored actions have exactly the shapes PPO gives."""
    model = GR2PO("MlpPolicy", vec(env_fn, n=3), n_steps=16, batch_size=24, n_epochs=2, seed=0)
    ppo = PPO("MlpPolicy", vec(env_fn, n=3), n_steps=16, batch_size=24, n_epochs=1, seed=0)
    seen = []

    class Probe(BaseCallback):
        def _on_step(self):
            seen.append((self.locals["actions"].shape, self.locals["clipped_actions"].shape))
            return True

    model.learn(48, callback=Probe())
    ppo.learn(48, callback=Probe())
    gr2po_shapes, ppo_shapes = seen[: len(seen) // 2], seen[len(seen) // 2 :]
    assert gr2po_shapes[0] == ppo_shapes[0] and len(set(gr2po_shapes)) == 1
    # SB3's layout: (n_steps, n_envs, action_dim); PPO's buffer is flattened in place by its get()
    assert model.rollout_buffer.actions.shape == (16, 3, *ppo.rollout_buffer.actions.shape[1:])
    obs = model.env.reset()
    for batch in (obs, obs[0]):
        actions, _ = model.predict(batch, deterministic=False)
        expected, _ = ppo.predict(batch, deterministic=False)
        assert actions.shape == expected.shape and actions.dtype == expected.dtype


def test_shaped_box_actions_learn():
    """Box(2, 2) actions: the whole path (rollout, clipping, buffer, update, predict) with SB3's shapes."""
    model = GR2PO("MlpPolicy", vec(ShapedBoxEnv, n=8), n_steps=20, batch_size=160, learning_rate=3e-3, seed=0)
    before = evaluate_policy(model, vec(ShapedBoxEnv, n=1), n_eval_episodes=5)[0]
    model.learn(8 * 20 * 25)
    after = evaluate_policy(model, vec(ShapedBoxEnv, n=1), n_eval_episodes=5)[0]
    # a random policy scores about -20 * 4 * (1/3 + 0.21) = -44; the learnt mean must close most of the gap
    assert after > max(before, -44.0) / 2, (before, after)


class VectorShapedReward(gym.Wrapper):
    """SimpleMultiObsEnv pays -0.1 a step until the goal: a flat group. Here the reward also reads the dict's
    vector, so the envs' returns differ and the advantages carry a signal."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, float(reward) - float(np.abs(obs["vec"]).sum()), terminated, truncated, info


def test_dict_observations():
    model = GR2PO("MultiInputPolicy", vec(lambda: VectorShapedReward(SimpleMultiObsEnv(random_start=True))), **SMALL)
    model.learn(64)
    assert isinstance(model.rollout_buffer.observations, dict)
    assert model.rollout_buffer.observations["vec"].shape[:2] == (16, 2)
    _assert_the_advantages_are_the_rollouts(model)


def _assert_the_advantages_are_the_rollouts(model) -> None:
    """Eqs. (3)-(7) of the buffer's own rewards and episode starts, by the naive reference: the observation space
    changes the storage, not the math."""
    from reference import reference_clip, reference_returns, reference_zscores

    buffer = model.rollout_buffer
    returns = reference_returns(buffer.rewards.tolist(), buffer.episode_starts.tolist(), model.gamma)
    expected = reference_clip(reference_zscores(returns, model.normalize_eps), model.advantage_clip)
    np.testing.assert_allclose(buffer.advantages, np.array(expected), rtol=1e-5, atol=1e-5)
    assert np.abs(buffer.advantages).max() > 0.1  # a real signal, not a flat group's zeros


def test_image_observations_cnn_policy():
    model = GR2PO("CnnPolicy", vec(TinyImageEnv), policy_kwargs=dict(features_extractor_kwargs=dict(features_dim=16)), **SMALL)
    model.learn(32)
    assert model.rollout_buffer.observations.dtype == np.uint8
    _assert_the_advantages_are_the_rollouts(model)


def test_gsde_and_squashed_gsde():
    """gSDE is SB3's: its state-dependent noise (one exploration matrix, different noise for different states, the
    same for the same state), trained by the update, and with squash_output its samples inside (-1, 1)."""
    from stable_baselines3.common.distributions import StateDependentNoiseDistribution

    obs = th.as_tensor(np.random.default_rng(0).normal(size=(256, 3)), dtype=th.float32)
    for squash in (False, True):
        model = GR2PO(
            "MlpPolicy",
            "Pendulum-v1",
            n_envs=2,
            use_sde=True,
            policy_kwargs=dict(squash_output=squash, log_std_init=-1.0),
            **SMALL,
        )
        assert isinstance(model.policy.action_dist, StateDependentNoiseDistribution)
        before = model.policy.log_std.detach().clone()
        model.learn(32)
        assert not th.equal(before, model.policy.log_std.detach())  # the update trains the exploration matrix
        assert all(th.isfinite(parameter).all() for parameter in model.policy.parameters())
        with th.no_grad():
            model.policy.reset_noise(1)
            dist = model.policy.get_distribution(obs)
            noise = dist.sample() - dist.distribution.mean if not squash else None
            again = model.policy.get_distribution(obs[:1].repeat(2, 1)).sample()
        th.testing.assert_close(again[0], again[1])  # the same state, the same noise: the noise is a function of it
        if squash:
            samples = model.policy.get_distribution(obs).sample()
            assert samples.abs().max() <= 1.0 and samples.std() > 0.05  # tanh-squashed, and not collapsed
            assert th.isfinite(dist.log_prob(samples)).all()
        else:
            assert noise is not None and noise.std() > 0.1  # different states, different noise
        action, _ = model.predict(np.zeros(3, np.float32))
        assert -2.0 <= action[0] <= 2.0


def test_no_critic_parameters_and_both_net_arch_forms():
    a = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, policy_kwargs=dict(net_arch=[32, 32]), **SMALL)
    with pytest.warns(UserWarning, match="vf"):
        b = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, policy_kwargs=dict(net_arch=dict(pi=[32, 32], vf=[64, 64])), **SMALL)
    names = [name for name, _ in a.policy.named_parameters()]
    assert names == [name for name, _ in b.policy.named_parameters()]
    assert not [n for n in names if "value" in n or "vf" in n or "critic" in n]
    # 3 -> 32 -> 32 -> 1 Gaussian mean + log_std
    assert sum(p.numel() for p in a.policy.parameters()) == (3 * 32 + 32) + (32 * 32 + 32) + (32 + 1) + 1


def test_numpy_rollout_actor_samples_the_policy_distribution():
    """Mean and std per action dimension of 20,000 numpy draws against the policy's Gaussian."""
    model = GR2PO("MlpPolicy", vec(ShapedBoxEnv), policy_kwargs=dict(net_arch=[16, 8], log_std_init=-0.5), **SMALL)
    with th.no_grad():
        model.policy.log_std.copy_(th.tensor([-1.0, -0.5, 0.0, 0.3]))  # a different std per dimension
    actor = NumpyGaussianActor(model.policy, np.random.default_rng(0))
    obs = np.random.default_rng(1).uniform(-1, 1, size=(1, 4)).astype(np.float32)
    draws = np.concatenate([actor.sample(np.repeat(obs, 1000, axis=0)) for _ in range(20)])
    assert draws.shape == (20_000, 2, 2)
    with th.no_grad():
        dist = model.policy.get_distribution(th.as_tensor(obs))
        mean, std = dist.mode().numpy().reshape(2, 2), model.policy.log_std.exp().numpy().reshape(2, 2)
    n = draws.shape[0]
    # 5 standard errors: a mean or std off by a few percent (a wrong scale, a missing noise term) fails
    np.testing.assert_array_less(np.abs(draws.mean(axis=0) - mean), 5 * std / np.sqrt(n))
    np.testing.assert_array_less(np.abs(draws.std(axis=0, ddof=1) - std), 5 * std / np.sqrt(2 * n))
    # The whole distribution, not only two moments: Kolmogorov-Smirnov of the standardised draws against
    # N(0, 1) per dimension, and no correlation between dimensions (a diagonal Gaussian). The same test
    # rejects draws whose std is 10 % off, so it has the power to see a plausible bug.
    from scipy import stats

    standardised = ((draws - mean) / std).reshape(n, 4)
    for dimension in range(4):
        assert stats.kstest(standardised[:, dimension], "norm").pvalue > 1e-3
        assert stats.kstest(standardised[:, dimension] * 1.1, "norm").pvalue < 1e-3
    correlation = np.corrcoef(standardised, rowvar=False)[np.triu_indices(4, 1)]
    np.testing.assert_array_less(np.abs(correlation), 5 / np.sqrt(n))
    relu = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, policy_kwargs=dict(activation_fn=th.nn.ReLU), **SMALL)
    assert NumpyGaussianActor.supports(relu.policy)
    assert not NumpyGaussianActor.supports(GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, use_sde=True, **SMALL).policy)


def test_learn_takes_the_numpy_path(monkeypatch):
    calls = []
    original = NumpyGaussianActor.sample
    monkeypatch.setattr(NumpyGaussianActor, "sample", lambda self, obs: calls.append(obs.shape) or original(self, obs))
    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, **SMALL)
    model.learn(64)
    assert calls == [(2, 3)] * 32  # every rollout step sampled in numpy


@pytest.mark.parametrize(
    "env_fn,dims",
    [
        (lambda: IdentityEnvBox(ep_length=10), 1),
        (lambda: IdentityEnvMultiDiscrete(3, ep_length=10), 2),
        (lambda: IdentityEnvMultiBinary(3, ep_length=10), 3),
    ],
)
def test_entropy_is_averaged_over_action_dims(env_fn, dims):
    model = GR2PO("MlpPolicy", vec(env_fn), **SMALL)
    assert model.policy.entropy_dims == dims


def test_entropy_loss_divides_by_the_action_dims():
    """The logged entropy loss is -H/dims: -(log σ + ½ + ½ log 2π) for σ constant over 4 dims (not 4x that)."""
    model = GR2PO(
        "MlpPolicy", vec(ShapedBoxEnv), learning_rate=1e-12, ent_coef=0.1, policy_kwargs=dict(log_std_init=-0.7), **SMALL
    )
    model.learn(32)
    expected = -(-0.7 + 0.5 + 0.5 * np.log(2 * np.pi))
    assert model.logger.name_to_value["train/entropy_loss"] == pytest.approx(expected, abs=1e-6)


@pytest.mark.parametrize(
    "env_fn,per_dim",
    [
        (lambda: IdentityEnvMultiDiscrete(3, ep_length=10), np.log(3)),  # two sub-actions of 3 choices, near uniform
        (lambda: IdentityEnvMultiBinary(3, ep_length=10), np.log(2)),  # three bits, near p = 1/2
    ],
)
def test_entropy_loss_divides_by_the_sub_actions(env_fn, per_dim):
    """For MultiDiscrete and MultiBinary too: the near-uniform untrained policy (head gain 0.01) logs -H/dims, the
    entropy of one sub-action (log 3, log 2), not the sum over them (2 log 3, 3 log 2)."""
    model = GR2PO("MlpPolicy", vec(env_fn), learning_rate=1e-12, ent_coef=0.1, **SMALL)
    model.learn(32)
    assert model.logger.name_to_value["train/entropy_loss"] == pytest.approx(-per_dim, abs=1e-3)


def test_fast_gaussian_log_prob_matches_sb3_distribution():
    model = GR2PO("MlpPolicy", vec(ShapedBoxEnv), policy_kwargs=dict(log_std_init=-0.7), **SMALL)
    obs = th.randn(9, 4)
    actions = th.randn(9, 4) * 2
    log_prob, entropy = model.policy.evaluate_actions(obs, actions)
    fast = model.policy.get_distribution(obs)
    assert isinstance(fast, FastDiagGaussianDistribution)
    with th.no_grad():
        mean = model.policy.action_net(model.policy.latent(obs))
    reference = DiagGaussianDistribution(4).proba_distribution(mean, model.policy.log_std)  # SB3's, via torch Normal
    th.testing.assert_close(log_prob, reference.log_prob(actions))
    th.testing.assert_close(entropy, reference.entropy())
    th.testing.assert_close(fast.mode(), reference.mode())
    th.testing.assert_close(fast.distribution.stddev, reference.distribution.stddev)  # code reading .distribution works
    th.manual_seed(0)
    samples = th.stack([fast.sample() for _ in range(4000)])
    th.testing.assert_close(samples.mean(0), mean, atol=0.05, rtol=0)
    th.testing.assert_close(samples.std(0), reference.distribution.stddev, atol=0.03, rtol=0)


def test_the_initial_std_is_a_share_of_each_action_range_unless_given(tmp_path):
    """log_std_init=None: std exp(-1) of each dimension's half-range (of 1 where unbounded); a float: SB3's meaning."""
    from sb3_gr2po.gr2po.policies import initial_log_std

    box = gym.spaces.Box(low=np.array([-1.0, -3.0, 0.0, -np.inf]), high=np.array([1.0, 3.0, 0.5, np.inf]), dtype=np.float32)
    np.testing.assert_allclose(np.exp(initial_log_std(box, None)), np.exp(-1.0) * np.array([1.0, 3.0, 0.25, 1.0]), rtol=1e-6)
    np.testing.assert_array_equal(initial_log_std(box, 0.5), np.full(4, 0.5, dtype=np.float32))
    huge = gym.spaces.Box(low=-np.finfo(np.float32).max, high=np.finfo(np.float32).max, shape=(2,), dtype=np.float32)
    np.testing.assert_allclose(initial_log_std(huge, None), -1.0)  # "unbounded" as float32 max: not std 1e38
    pendulum = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, **SMALL)  # torque in [-2, 2]
    assert pendulum.policy.log_std.detach().exp().item() == pytest.approx(2 * np.exp(-1.0), rel=1e-6)
    hopper_like = GR2PO("MlpPolicy", vec(ShapedBoxEnv), **SMALL)  # actions in [-1, 1]: exactly log_std_init=-1
    np.testing.assert_allclose(hopper_like.policy.log_std.detach().numpy(), -1.0, rtol=1e-6)
    given = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, policy_kwargs=dict(log_std_init=0.0), **SMALL)
    assert given.policy.log_std.item() == 0.0  # SB3's default, when asked for
    sde = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, use_sde=True, **SMALL)
    assert th.all(sde.policy.log_std == 0.0)  # gSDE's exploration matrix: SB3's 0
    pendulum.save(tmp_path / "model")
    loaded = GR2PO.load(tmp_path / "model")
    assert loaded.policy.log_std_init is None
    assert loaded.policy.log_std.item() == pytest.approx(pendulum.policy.log_std.item())
