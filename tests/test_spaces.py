"""Every action space, Box/image/Dict observations, and the actor-only parameter set."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.envs import (
    IdentityEnv,
    IdentityEnvBox,
    IdentityEnvMultiBinary,
    IdentityEnvMultiDiscrete,
    SimpleMultiObsEnv,
)

from sb3_gr2po import GR2PO
from sb3_gr2po.common.numpy_actor import NumpyGaussianActor

SMALL = dict(n_steps=16, batch_size=32, n_epochs=2, seed=0)


def vec(env_fn, n=2):
    return make_vec_env(env_fn, n_envs=n, seed=0)


@pytest.mark.parametrize(
    "env_fn",
    [
        lambda: IdentityEnvBox(ep_length=10),
        lambda: IdentityEnv(4, ep_length=10),
        lambda: IdentityEnvMultiDiscrete(3, ep_length=10),
        lambda: IdentityEnvMultiBinary(3, ep_length=10),
    ],
    ids=["Box", "Discrete", "MultiDiscrete", "MultiBinary"],
)
def test_action_spaces(env_fn):
    model = GR2PO("MlpPolicy", vec(env_fn), **SMALL)
    model.learn(64)
    obs = model.env.reset()
    actions, _ = model.predict(obs, deterministic=True)
    assert model.env.action_space.contains(actions[0].astype(model.env.action_space.dtype))


def test_dict_observations():
    model = GR2PO("MultiInputPolicy", vec(lambda: SimpleMultiObsEnv(random_start=True)), **SMALL)
    model.learn(64)
    assert isinstance(model.rollout_buffer.observations, dict)
    assert model.rollout_buffer.observations["vec"].shape[:2] == (16, 2)


class TinyImageEnv(gym.Env):
    observation_space = spaces.Box(0, 255, (36, 36, 1), np.uint8)
    action_space = spaces.Discrete(2)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), float(action), bool(self.np_random.random() < 0.1), False, {}


def test_image_observations_cnn_policy():
    model = GR2PO("CnnPolicy", vec(TinyImageEnv), policy_kwargs=dict(features_extractor_kwargs=dict(features_dim=16)), **SMALL)
    model.learn(32)
    assert model.rollout_buffer.observations.dtype == np.uint8


def test_gsde_and_squashed_gsde():
    for squash in (False, True):
        model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, use_sde=True, policy_kwargs=dict(squash_output=squash), **SMALL)
        model.learn(32)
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


def test_numpy_rollout_actor_matches_torch_mean():
    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, policy_kwargs=dict(net_arch=[16, 8]), **SMALL)
    actor = NumpyGaussianActor(model.policy, np.random.default_rng(0))
    actor.std[:] = 0.0  # the deterministic part: the Gaussian mean
    obs = np.random.default_rng(1).normal(size=(5, 3))
    with th.no_grad():
        expected = model.policy.get_distribution(th.as_tensor(obs, dtype=th.float32)).mode().numpy()
    np.testing.assert_allclose(actor.sample(obs), expected, rtol=1e-5, atol=1e-6)
    relu = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, policy_kwargs=dict(activation_fn=th.nn.ReLU), **SMALL)
    assert NumpyGaussianActor.supports(relu.policy)
    assert not NumpyGaussianActor.supports(GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, use_sde=True, **SMALL).policy)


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
    obs = th.as_tensor(np.stack([model.observation_space.sample() for _ in range(4)]), dtype=th.float32)
    dist = model.policy.get_distribution(obs)
    _, entropy = model.policy.evaluate_actions(obs, dist.get_actions())
    th.testing.assert_close(entropy, dist.entropy())  # summed, as SB3; the loss divides by entropy_dims


def test_fast_gaussian_log_prob_matches_sb3_distribution():
    model = GR2PO("MlpPolicy", "Pendulum-v1", n_envs=2, policy_kwargs=dict(log_std_init=-0.7), **SMALL)
    obs = th.randn(9, 3)
    actions = th.randn(9, 1) * 2
    log_prob, entropy = model.policy.evaluate_actions(obs, actions)
    dist = model.policy.get_distribution(obs)
    th.testing.assert_close(log_prob, dist.log_prob(actions))
    th.testing.assert_close(entropy, dist.entropy())
