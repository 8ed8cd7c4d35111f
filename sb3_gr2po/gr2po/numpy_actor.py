"""
The rollout's action sampling for the common CPU case, in numpy.

A rollout step runs the actor on one small batch (``n_envs`` observations). For an MLP of a
few thousand weights, PyTorch's per-operator dispatch costs several times the arithmetic, and
numpy's per-call overhead is far smaller. This module mirrors, for the ``FlattenExtractor`` (or
``NormalizingFlattenExtractor``) + MLP + diagonal-Gaussian actor only, ``ActorPolicy.sample_actions``;
every other policy samples through PyTorch. Only the *sampling* is done here: the log-probabilities
and all gradients come from the PyTorch policy (on the stored actions), so a rounding
difference between the two forwards cannot bias the update.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.preprocessing import is_image_space
from stable_baselines3.common.torch_layers import FlattenExtractor
from torch import nn

from sb3_gr2po.common.distributions import gaussian_sample
from sb3_gr2po.common.normalization import NormalizingFlattenExtractor

if TYPE_CHECKING:
    from sb3_gr2po.gr2po.policies import ActorPolicy

_ACTIVATIONS = {  # in place: the hidden arrays are fresh temporaries
    nn.Tanh: lambda x: np.tanh(x, out=x),
    nn.ReLU: lambda x: np.maximum(x, 0.0, out=x),
    nn.Identity: lambda x: x,
}


class NumpyGaussianActor:
    """
    Numpy copy of an :class:`~sb3_gr2po.gr2po.policies.ActorPolicy`'s Gaussian sampling path,
    taken at construction (build one per rollout: the policy is fixed during a rollout).

    :param policy: an actor for which :meth:`supports` is true
    :param rng: numpy generator for the exploration noise
    """

    def __init__(self, policy: ActorPolicy, rng: np.random.Generator):
        assert self.supports(policy), "policy not supported by NumpyGaussianActor"
        self.rng = rng
        #: the actor's own observation statistics (mean, 1/std, clip), if it normalises its observations
        self.normalization: tuple[np.ndarray, np.ndarray, float] | None = None
        if isinstance(policy.features_extractor, NormalizingFlattenExtractor):
            normalizer = policy.features_extractor.normalizer
            mean, inv_std = (buffer.detach().numpy().reshape(-1).copy() for buffer in (normalizer.mean, normalizer.inv_std))
            self.normalization = (mean, inv_std, normalizer.clip_obs)
        self.layers: list[tuple[np.ndarray, np.ndarray]] = []
        self.activations = []
        for module in policy.latent_pi:
            if isinstance(module, nn.Linear):
                self.layers.append(self._weights(module))
            else:
                self.activations.append(_ACTIVATIONS[type(module)])
        assert len(self.layers) == len(self.activations), "expected Linear/activation pairs (SB3's create_mlp)"
        self.head = self._weights(policy.action_net)  # type: ignore[arg-type]
        self.std = policy.log_std.detach().exp().numpy().astype(np.float32)
        self.action_shape: tuple[int, ...] = tuple(policy.action_space.shape or ())

    @staticmethod
    def _weights(linear: nn.Linear) -> tuple[np.ndarray, np.ndarray]:
        with th.no_grad():
            weight_t = np.ascontiguousarray(linear.weight.numpy().T, dtype=np.float32)
            bias = np.zeros(linear.out_features, np.float32) if linear.bias is None else linear.bias.numpy().copy()
        return weight_t, bias

    @staticmethod
    def supports(policy: ActorPolicy) -> bool:
        """
        :param policy: the actor
        :return: whether this numpy path reproduces its sampling: CPU, flat non-image Box
            observations (flattened, or normalised by the actor's own statistics), an MLP of
            Linear/Tanh/ReLU layers, and a plain diagonal Gaussian (no gSDE)
        """
        if policy.device.type != "cpu" or not isinstance(policy.action_dist, DiagGaussianDistribution):
            return False
        obs_space = policy.observation_space
        extractor = type(policy.features_extractor)
        if extractor not in (FlattenExtractor, NormalizingFlattenExtractor) or not isinstance(obs_space, spaces.Box):
            return False
        if is_image_space(obs_space) and policy.normalize_images:
            return False
        layers_ok = all(isinstance(m, nn.Linear) or type(m) in _ACTIVATIONS for m in policy.latent_pi)
        return layers_ok and type(policy.action_net) is nn.Linear

    def sample(self, observations: np.ndarray) -> np.ndarray:
        """
        :param observations: ``(n_envs, *obs_shape)`` observations
        :return: ``(n_envs, *action_shape)`` float32 actions ``μ + σ ε``, as ``ActorPolicy.sample_actions``
        """
        hidden = observations.reshape(observations.shape[0], -1).astype(np.float32)
        if self.normalization is not None:
            mean, inv_std, clip = self.normalization
            hidden = np.clip((hidden - mean) * inv_std, -clip, clip)
        for (weight_t, bias), activation in zip(self.layers, self.activations, strict=False):
            hidden = hidden @ weight_t
            hidden += bias
            hidden = activation(hidden)
        mean = hidden @ self.head[0]
        mean += self.head[1]
        actions = gaussian_sample(mean, self.std, self.rng.standard_normal(mean.shape, dtype=np.float32))
        return actions.reshape((-1, *self.action_shape))
