"""Bad input fails early and clearly; nothing is silently corrupted."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_gr2po import GR2PO


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(clip_range=0.0), r"clip_range must be a number in \(0.0"),
        (dict(clip_range=-0.1), "clip_range"),
        (dict(clip_range=lambda _: 0.0), "clip_range"),
        (dict(batch_size=0), r"batch_size must be an integer in \[1"),
        (dict(batch_size=8 * 2 + 1, n_steps=8), r"batch_size must be an integer in \[1, 16\]"),
        (dict(n_steps=0), r"n_steps must be an integer in \[1"),
        (dict(n_steps=2.5), "n_steps"),
        (dict(n_epochs=0), "n_epochs"),
        (dict(advantage_clip=0.0), r"advantage_clip must be a number in \(0.0"),
        (dict(advantage_clip=-1.0), "advantage_clip"),
        (dict(advantage_estimator="td"), "advantage_estimator must be one of"),
        (dict(group_by="episode"), r"group_by must be one of \(.rollout_index., .episode_step., .rollout.\)"),
        (dict(return_lookahead=9, n_steps=8), r"return_lookahead must be an integer in \[0, 8\]"),
        (dict(return_lookahead=-1), r"return_lookahead must be an integer in \[0"),
        (dict(state_baseline="yes"), "state_baseline must be True or False, got 'yes'"),
        (dict(state_baseline=True, advantage_estimator="reward"), "state_baseline=True needs advantage_estimator in"),
        (dict(advantage_estimator="gae_state"), "advantage_estimator='gae_state' needs state_baseline=True"),
        (dict(return_lookahead=4, group_by="rollout"), "return_lookahead > 0 needs group_by='rollout_index'"),
        # a misspelt name is named with its allowed values, before any check of how it combines with others
        (dict(return_lookahead=4, group_by="rolout_index"), "group_by must be one of"),
        (dict(state_baseline=True, advantage_estimator="retrun"), "advantage_estimator must be one of"),
        (dict(return_lookahead=4, state_baseline=True), "state_baseline=True and return_lookahead > 0 cannot be combined"),
        (dict(gamma=1.5), r"gamma must be a number in \[0.0, 1.0\]"),
        (dict(gae_lambda=-0.1), "gae_lambda"),
        (dict(normalize_eps=0.0), "normalize_eps"),
        (dict(ent_coef=-0.01), "ent_coef"),
        (dict(target_kl=0.0), "target_kl"),
        (dict(max_grad_norm=0.0), "max_grad_norm"),
        (dict(learning_rate=-1e-3), "learning_rate"),
        (dict(gamma=float("nan")), "gamma"),
    ],
)
def test_bad_hyperparameters_raise_at_construction(kwargs, match):
    env = make_vec_env("CartPole-v1", n_envs=2)
    with pytest.raises(ValueError, match=match):
        GR2PO("MlpPolicy", env, **kwargs)


def test_single_env_refused():
    with pytest.raises(ValueError, match="at least 2 parallel envs"):
        GR2PO("MlpPolicy", make_vec_env("CartPole-v1", n_envs=1))
    with pytest.raises(ValueError, match="at least 2 parallel envs"):
        GR2PO("MlpPolicy", gym.make("CartPole-v1"))
    with pytest.raises(ValueError, match=r"n_envs must be an integer in \[2"):
        GR2PO("MlpPolicy", "CartPole-v1", n_envs=1)


def test_model_loaded_with_one_env_predicts_but_refuses_to_learn(tmp_path):
    GR2PO("MlpPolicy", "CartPole-v1", n_envs=2, n_steps=8, batch_size=16).save(tmp_path / "m")
    model = GR2PO.load(tmp_path / "m", env=make_vec_env("CartPole-v1", n_envs=1))
    model.predict(np.zeros(4, np.float32))
    with pytest.raises(ValueError, match="at least 2 parallel envs"):
        model.learn(100)


class BadAfter(gym.Wrapper):
    """Returns a NaN reward (or observation) at one step of one env."""

    def __init__(self, env, at, what):
        super().__init__(env)
        self.t, self.at, self.what = 0, at, what

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.t += 1
        if self.t == self.at:
            if self.what == "reward":
                reward = float("nan")
            else:
                obs = np.full_like(obs, np.inf)
        return obs, reward, terminated, truncated, info


@pytest.mark.parametrize("what", ["reward", "observation"])
def test_non_finite_rollout_raises_before_any_update(what):
    envs = [lambda: gym.make("Pendulum-v1"), lambda: BadAfter(gym.make("Pendulum-v1"), 6, what)]
    model = GR2PO("MlpPolicy", DummyVecEnv(envs), n_steps=16, batch_size=32, seed=0)
    before = [p.detach().clone() for p in model.policy.parameters()]
    step = 5  # refused on the step that returned it, before a NaN observation picks an action
    with pytest.raises(ValueError, match=f"non-finite {what} from env index 1 at rollout step {step}"):
        model.learn(64)
    assert all(th.equal(a, b) for a, b in zip(before, model.policy.parameters(), strict=True))


@pytest.mark.parametrize(
    "policy_kwargs,match",
    [
        (dict(log_std_init=float("nan")), r"log_std_init must be a number in \[-20.0, 20.0\] or None"),
        (dict(log_std_init=float("inf")), "log_std_init"),
        (dict(log_std_init=100.0), "log_std_init"),  # exp() overflows float32 past 88: an infinite std
        (dict(log_std_init=-21.0), "log_std_init"),
        (dict(net_arch=dict(pi=[0])), "net_arch must be a list of positive layer sizes"),  # a zero-width actor
        (dict(net_arch=dict(pi=[-1])), "net_arch must be a list of positive layer sizes"),
        (dict(net_arch=[dict(pi=[64, 0])]), "net_arch must be a list of positive layer sizes"),
        (dict(net_arch=64), "net_arch must be a list of positive layer sizes"),
        (dict(net_arch=[True]), "net_arch must be a list of positive layer sizes"),
    ],
)
def test_bad_policy_kwargs_raise_at_construction(policy_kwargs, match):
    env = make_vec_env("Pendulum-v1", n_envs=2)
    with pytest.raises(ValueError, match=match):
        GR2PO("MlpPolicy", env, policy_kwargs=policy_kwargs)


def test_numpy_layer_sizes_and_the_log_std_bounds_are_accepted():
    """PPO takes numpy integers as layer sizes (a value from an Optuna trial or a yml); the bounds are inclusive."""
    env = make_vec_env("Pendulum-v1", n_envs=2)
    model = GR2PO("MlpPolicy", env, policy_kwargs=dict(net_arch=dict(pi=[np.int64(16), np.int32(8)]), log_std_init=-20.0))
    assert [layer.out_features for layer in model.policy.latent_pi if isinstance(layer, th.nn.Linear)] == [16, 8]
    assert model.policy.log_std.detach().tolist() == [-20.0]
    assert GR2PO("MlpPolicy", env, policy_kwargs=dict(log_std_init=20)).policy.log_std.detach().tolist() == [20.0]


def test_a_buffer_class_that_computes_no_group_returns_is_refused():
    from stable_baselines3.common.buffers import RolloutBuffer

    with pytest.raises(ValueError, match="rollout_buffer_class must be GroupReturnRolloutBuffer or a subclass of it"):
        GR2PO("MlpPolicy", make_vec_env("CartPole-v1", n_envs=2), rollout_buffer_class=RolloutBuffer)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(advantage_clip=-1.0), r"advantage_clip must be a number in \(0.0"),  # np.clip(a, 1, -1) would give -1 everywhere
        (dict(normalize_eps=0.0), r"normalize_eps must be a number in \(0.0"),
        (dict(gamma=1.5), r"gamma must be a number in \[0.0, 1.0\]"),
        (dict(gae_lambda=float("nan")), "gae_lambda"),
    ],
)
def test_the_buffer_checks_its_own_arguments(kwargs, match):
    """The buffer is public: built directly, it checks what GR2PO would have checked for it."""
    from sb3_gr2po.common.buffers import GroupReturnRolloutBuffer

    env = gym.make("Pendulum-v1")
    with pytest.raises(ValueError, match=match):
        GroupReturnRolloutBuffer(8, env.observation_space, env.action_space, n_envs=2, **kwargs)
