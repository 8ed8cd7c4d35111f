"""Actor-only policies for GR2PO: SB3's actor-critic policies without the critic."""

from __future__ import annotations

import numbers
import warnings
from functools import partial
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import (
    BernoulliDistribution,
    CategoricalDistribution,
    DiagGaussianDistribution,
    Distribution,
    MultiCategoricalDistribution,
    StateDependentNoiseDistribution,
    make_proba_distribution,
)
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import (
    BaseFeaturesExtractor,
    CombinedExtractor,
    FlattenExtractor,
    NatureCNN,
    create_mlp,
)
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn

from sb3_gr2po.common.distributions import FastDiagGaussianDistribution
from sb3_gr2po.common.validation import check_float

#: ``log_std_init=None`` (the default): the Gaussian's initial std is ``exp(-1) ≈ 0.37`` of each action
#: dimension's half-range (``(high - low) / 2``; of 1 where the range is unbounded or wider than 1e4). See
#: :func:`initial_log_std` for why. The benchmark's configuration hash includes it for every configuration that
#: relies on it (``sb3_gr2po.benchmark.configs.NEUTRAL_RELATIVE_LOG_STD_INIT``), so changing it marks their rows stale.
RELATIVE_LOG_STD_INIT = -1.0
#: wider (finite) half-ranges are treated as unbounded: a Box of +-float32 max would otherwise start at std 1e38
MAX_SCALED_HALF_RANGE = 1e4

#: torch >= 2.4 has a fused Adam kernel for CPU tensors.
FUSED_ADAM_ON_CPU = tuple(int(part) for part in th.__version__.split("+")[0].split(".")[:2]) >= (2, 4)


def initial_log_std(action_space: spaces.Box, log_std_init: float | None) -> np.ndarray:
    """
    The Gaussian's initial log std per action dimension.

    A float is SB3's ``log_std_init``: that log std for every dimension, whatever the action range.
    ``None`` scales the noise to the action space: ``RELATIVE_LOG_STD_INIT + log((high - low) / 2)``,
    i.e. an std of 0.37 on MuJoCo's ``[-1, 1]`` joints and 0.74 on Pendulum's ``[-2, 2]`` torque. Why
    not SB3's std 1: with std-1 actions clipped to ``[-1, 1]``, an untrained policy pays more in
    control cost than it earns by staying alive on Ant-v5 (2.07 against 0.99 a step), so the
    Monte-Carlo return teaches GR2PO to end its episodes; and on three tuning seeds at 1M transitions
    the smaller noise learned HalfCheetah and Ant far better, Walker2d about the same, Hopper somewhat worse
    (``docs/experiments.md``, "Why GR2PO lags PPO"). Relative to the range, so that a task whose actions
    span ``[-2, 2]`` keeps as much exploration as one on ``[-1, 1]``.

    :param action_space: the Box action space
    :param log_std_init: a log std, or ``None`` for the scaled default
    :return: ``(action_dim,)`` float32 initial log standard deviations
    """
    dims = get_action_dim(action_space)
    if log_std_init is not None:
        return np.full(dims, log_std_init, dtype=np.float32)
    half_range = (action_space.high.astype(np.float64) - action_space.low.astype(np.float64)).reshape(-1) / 2.0
    # unbounded (or float32-max "unbounded") dimensions, and degenerate ones, get exp(-1) itself
    scale = np.where(np.isfinite(half_range) & (half_range > 0) & (half_range <= MAX_SCALED_HALF_RANGE), half_range, 1.0)
    return (RELATIVE_LOG_STD_INIT + np.log(scale)).astype(np.float32)


def actor_net_arch(net_arch: list[int] | dict[str, list[int]] | list[dict[str, list[int]]] | None) -> list[int] | None:
    """
    The actor's hidden layers from any ``net_arch`` SB3's ``ActorCriticPolicy`` accepts, so PPO
    configurations port unchanged: ``[64, 64]``, ``dict(pi=[64, 64], vf=[...])`` (``vf`` is
    ignored with a warning: there is no critic) and the pre-1.8 ``[dict(pi=..., vf=...)]``.

    :param net_arch: the ``net_arch`` policy keyword
    :return: the actor's layer sizes, ``None`` for the default
    """
    if isinstance(net_arch, list) and len(net_arch) > 0 and isinstance(net_arch[0], dict):
        net_arch = net_arch[0]
    if isinstance(net_arch, dict):
        unknown = set(net_arch) - {"pi", "vf"}
        if unknown:
            raise ValueError(f"net_arch accepts the keys 'pi' (and 'vf', ignored); got unknown keys {sorted(unknown)}")
        if "vf" in net_arch:
            warnings.warn("GR2PO has no critic: net_arch['vf'] is ignored", UserWarning, stacklevel=3)
        net_arch = net_arch.get("pi", [])
    if net_arch is None:
        return None
    sizes_ok = isinstance(net_arch, (list, tuple)) and all(
        isinstance(size, numbers.Integral) and not isinstance(size, bool) and size > 0 for size in net_arch
    )
    if not sizes_ok:
        raise ValueError(f"net_arch must be a list of positive layer sizes or dict(pi=[...]), got {net_arch!r}")
    return [int(size) for size in net_arch]  # type: ignore[arg-type]  # each checked to be an Integral above


class ActorPolicy(BasePolicy):
    """
    Stochastic actor for GR2PO. It is SB3's ``ActorCriticPolicy`` with the value head, the value
    network and every critic computation removed: ``named_parameters()`` holds the features
    extractor, the actor MLP (``latent_pi``), the action head (``action_net``) and, for Box
    actions, ``log_std``. Observation and action handling (features extractors, action
    distributions, gSDE, ``predict``) are SB3's own.

    :param observation_space: observation space
    :param action_space: action space (Box, Discrete, MultiDiscrete or MultiBinary)
    :param lr_schedule: learning-rate schedule (``lr_schedule(1)`` is the initial learning rate)
    :param net_arch: actor hidden layers, ``[64, 64]`` or ``dict(pi=[64, 64])``; default ``[64, 64]``
        (``[]`` after a ``NatureCNN``)
    :param activation_fn: activation function of the actor MLP
    :param ortho_init: orthogonal initialisation (gains of SB3's PPO: sqrt(2), 0.01 for the head)
    :param use_sde: use generalised State-Dependent Exploration (Box actions only)
    :param log_std_init: initial log standard deviation of the Gaussian: ``None`` (default) for an std
        of 0.37 of each action dimension's half-range (0.37 on ``[-1, 1]``; see :func:`initial_log_std`
        for why this is not SB3's std 1), or a float, SB3's meaning: that log std in every dimension.
        With gSDE, ``None`` is SB3's 0 (the log std of its exploration matrix, not of the action)
    :param full_std: gSDE only: ``(n_features x n_actions)`` std parameters instead of ``(n_features,)``
    :param use_expln: gSDE only: ``expln()`` instead of ``exp()`` to keep the std positive
    :param squash_output: gSDE only: squash actions with ``tanh``
    :param features_extractor_class: features extractor
    :param features_extractor_kwargs: keyword arguments of the features extractor
    :param share_features_extractor: accepted for PPO-config compatibility; without a critic there
        is nothing to share with, so it has no effect
    :param normalize_images: divide image observations by 255
    :param optimizer_class: optimizer, ``th.optim.Adam`` by default
    :param optimizer_kwargs: optimizer keyword arguments other than the learning rate
        (default for Adam: ``eps=1e-5`` as in SB3's PPO)
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        activation_fn: type[nn.Module] = nn.Tanh,
        ortho_init: bool = True,
        use_sde: bool = False,
        log_std_init: float | None = None,
        full_std: bool = True,
        use_expln: bool = False,
        squash_output: bool = False,
        features_extractor_class: type[BaseFeaturesExtractor] = FlattenExtractor,
        features_extractor_kwargs: dict[str, Any] | None = None,
        share_features_extractor: bool = True,
        normalize_images: bool = True,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
    ):
        if optimizer_kwargs is None:
            # eps as SB3's PPO; the fused kernel (CPU support since torch 2.4) makes the small-minibatch
            # update markedly cheaper. Older torch gets the plain Adam.
            optimizer_kwargs = {"eps": 1e-5} if optimizer_class == th.optim.Adam else {}
            if optimizer_class == th.optim.Adam and FUSED_ADAM_ON_CPU:
                optimizer_kwargs["fused"] = True
        if squash_output and not use_sde:
            raise ValueError("squash_output=True is only available with use_sde=True")
        if use_sde and not isinstance(action_space, spaces.Box):
            raise ValueError(f"use_sde=True needs a Box action space, got {action_space}")
        super().__init__(
            observation_space,
            action_space,
            features_extractor_class,
            features_extractor_kwargs,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            squash_output=squash_output,
            normalize_images=normalize_images,
        )
        pi_arch = actor_net_arch(net_arch)
        if pi_arch is None:
            pi_arch = [] if features_extractor_class == NatureCNN else [64, 64]
        self.net_arch = pi_arch
        self.activation_fn = activation_fn
        self.ortho_init = ortho_init
        # beyond +-20 (an std of 2e-9 to 5e8) float32 log-probabilities are meaningless, and past 88 exp() overflows
        self.log_std_init = check_float("log_std_init", log_std_init, -20.0, 20.0, high_inclusive=True, allow_none=True)
        self.use_sde = use_sde
        self.share_features_extractor = share_features_extractor
        self.dist_kwargs = (
            {"full_std": full_std, "squash_output": squash_output, "use_expln": use_expln, "learn_features": False}
            if use_sde
            else None
        )
        # Entropy is averaged over action dimensions (the paper's H-bar in eq. 8): SB3's entropies
        # sum over them, so the loss divides by this.
        self.entropy_dims = get_action_dim(action_space)
        self.action_dist = make_proba_distribution(action_space, use_sde=use_sde, dist_kwargs=self.dist_kwargs)
        if type(self.action_dist) is DiagGaussianDistribution:  # the same distribution, in closed form
            self.action_dist = FastDiagGaussianDistribution(get_action_dim(action_space))
        self._build(lr_schedule)

    def _build(self, lr_schedule: Schedule) -> None:
        self.features_extractor = self.make_features_extractor()
        features_dim = self.features_extractor.features_dim
        self.latent_pi = nn.Sequential(*create_mlp(features_dim, -1, self.net_arch, self.activation_fn))
        latent_dim = self.net_arch[-1] if self.net_arch else features_dim

        if isinstance(self.action_dist, DiagGaussianDistribution):
            assert isinstance(self.action_space, spaces.Box)
            self.action_net, self.log_std = self.action_dist.proba_distribution_net(latent_dim, 0.0)
            with th.no_grad():
                self.log_std.copy_(th.as_tensor(initial_log_std(self.action_space, self.log_std_init)))
        elif isinstance(self.action_dist, StateDependentNoiseDistribution):
            log_std_init = 0.0 if self.log_std_init is None else self.log_std_init
            self.action_net, self.log_std = self.action_dist.proba_distribution_net(
                latent_dim=latent_dim, latent_sde_dim=latent_dim, log_std_init=log_std_init
            )
        elif isinstance(self.action_dist, (CategoricalDistribution, MultiCategoricalDistribution, BernoulliDistribution)):
            self.action_net = self.action_dist.proba_distribution_net(latent_dim=latent_dim)
        else:
            raise NotImplementedError(f"Unsupported distribution '{self.action_dist}'.")

        if self.ortho_init:
            for module, gain in ((self.features_extractor, np.sqrt(2)), (self.latent_pi, np.sqrt(2)), (self.action_net, 0.01)):
                module.apply(partial(self.init_weights, gain=gain))

        self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)  # type: ignore[call-arg]

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        dist_kwargs = self.dist_kwargs or {}
        data.update(
            dict(
                net_arch=self.net_arch,
                activation_fn=self.activation_fn,
                use_sde=self.use_sde,
                log_std_init=self.log_std_init,
                squash_output=dist_kwargs.get("squash_output", False),
                full_std=dist_kwargs.get("full_std", True),
                use_expln=dist_kwargs.get("use_expln", False),
                lr_schedule=self._dummy_schedule,
                ortho_init=self.ortho_init,
                optimizer_class=self.optimizer_class,
                optimizer_kwargs=self.optimizer_kwargs,
                features_extractor_class=self.features_extractor_class,
                features_extractor_kwargs=self.features_extractor_kwargs,
            )
        )
        return data

    def reset_noise(self, n_envs: int = 1) -> None:
        """
        Sample new weights for the gSDE exploration matrix.

        :param n_envs: number of parallel noise matrices (one per env)
        """
        assert isinstance(self.action_dist, StateDependentNoiseDistribution), "reset_noise() is only available with gSDE"
        self.action_dist.sample_weights(self.log_std, batch_size=n_envs)

    def latent(self, obs: PyTorchObs) -> th.Tensor:
        """
        :param obs: preprocessed-or-raw observation batch (SB3's ``preprocess_obs`` is applied)
        :return: the actor's last hidden layer
        """
        return self.latent_pi(self.extract_features(obs, self.features_extractor))

    def distribution_from_latent(self, latent_pi: th.Tensor) -> Distribution:
        """
        :param latent_pi: the actor's last hidden layer
        :return: the action distribution
        """
        mean_actions = self.action_net(latent_pi)
        if isinstance(self.action_dist, DiagGaussianDistribution):
            return self.action_dist.proba_distribution(mean_actions, self.log_std)
        if isinstance(self.action_dist, StateDependentNoiseDistribution):
            return self.action_dist.proba_distribution(mean_actions, self.log_std, latent_pi)
        return self.action_dist.proba_distribution(action_logits=mean_actions)  # type: ignore[call-arg]

    def get_distribution(self, obs: PyTorchObs) -> Distribution:
        """
        :param obs: observation batch
        :return: the action distribution
        """
        return self.distribution_from_latent(self.latent(obs))

    def sample_actions(self, obs: PyTorchObs) -> th.Tensor:
        """
        Rollout hot path: one stochastic action per observation and nothing else (no log-probability:
        the policy is fixed during a rollout, so GR2PO computes those in one batched pass after it).

        :param obs: observation batch
        :return: actions, shaped like the action space, batch first
        """
        actions = self.get_distribution(obs).get_actions()
        return actions.reshape((-1, *self.action_space.shape))  # type: ignore[misc]

    def forward(self, obs: PyTorchObs, deterministic: bool = False) -> tuple[th.Tensor, th.Tensor]:
        """
        :param obs: observation batch
        :param deterministic: take the distribution's mode instead of sampling
        :return: actions and their log-probabilities
        """
        distribution = self.get_distribution(obs)
        actions = distribution.get_actions(deterministic=deterministic)
        log_prob = distribution.log_prob(actions)
        return actions.reshape((-1, *self.action_space.shape)), log_prob  # type: ignore[misc]

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self.get_distribution(observation).get_actions(deterministic=deterministic)

    def evaluate_actions(self, obs: PyTorchObs, actions: th.Tensor) -> tuple[th.Tensor, th.Tensor | None]:
        """
        :param obs: observation batch
        :param actions: actions taken (long indices for Discrete)
        :return: log-likelihood of the actions and the distribution's entropy, summed over action
            dimensions as SB3 returns it (``None`` where it has no closed form: squashed gSDE)
        """
        distribution = self.get_distribution(obs)  # the Gaussian's closed forms: common/distributions.py
        return distribution.log_prob(actions), distribution.entropy()


class CnnActorPolicy(ActorPolicy):
    """
    :class:`ActorPolicy` with SB3's ``NatureCNN`` features extractor by default, for image
    observations. Parameters as :class:`ActorPolicy`.
    """

    def __init__(self, observation_space: spaces.Space, action_space: spaces.Space, lr_schedule: Schedule, **kwargs: Any):
        kwargs.setdefault("features_extractor_class", NatureCNN)
        super().__init__(observation_space, action_space, lr_schedule, **kwargs)


class MultiInputActorPolicy(ActorPolicy):
    """
    :class:`ActorPolicy` with SB3's ``CombinedExtractor`` by default, for ``Dict`` observations.
    Parameters as :class:`ActorPolicy`.
    """

    def __init__(self, observation_space: spaces.Space, action_space: spaces.Space, lr_schedule: Schedule, **kwargs: Any):
        kwargs.setdefault("features_extractor_class", CombinedExtractor)
        super().__init__(observation_space, action_space, lr_schedule, **kwargs)


MlpPolicy = ActorPolicy
CnnPolicy = CnnActorPolicy
MultiInputPolicy = MultiInputActorPolicy
