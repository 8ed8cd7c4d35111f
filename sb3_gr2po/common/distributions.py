"""
The diagonal Gaussian of GR2PO's actor: the one owner of its math.

:class:`FastDiagGaussianDistribution` is SB3's ``DiagGaussianDistribution`` with the same
parameters (``action_net`` and a state-independent ``log_std``) and the same results, computed in
closed form instead of through a ``torch.distributions.Normal`` built and validated for every batch:

- ``log π(a|s) = Σ_d [ -½ ((a_d − μ_d)/σ_d)² − log σ_d − ½ log 2π ]``
- ``H = Σ_d [ log σ_d + ½ + ½ log 2π ]``
- a sample is ``μ + σ ε`` with ``ε ~ N(0, I)`` (:func:`gaussian_sample`, shared with the numpy
  rollout actor, so numpy and torch sample the same distribution by construction).

Like SB3's, it works on flat ``(batch, action_dim)`` actions; reshaping to the action space's shape
is the policy's job (``BasePolicy.predict`` and ``ActorPolicy.sample_actions`` do it).
"""

from __future__ import annotations

import math
from typing import Any, TypeVar

import numpy as np
import torch as th
from stable_baselines3.common.distributions import DiagGaussianDistribution
from torch.distributions import Normal

HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)
ArrayT = TypeVar("ArrayT", np.ndarray, th.Tensor)
SelfFastDiagGaussian = TypeVar("SelfFastDiagGaussian", bound="FastDiagGaussianDistribution")


def gaussian_sample(mean: ArrayT, std: ArrayT, noise: ArrayT) -> ArrayT:
    """
    ``μ + σ ε``: a sample of the diagonal Gaussian, for numpy arrays or torch tensors alike.

    :param mean: ``(batch, action_dim)`` means
    :param std: ``(action_dim,)`` standard deviations
    :param noise: standard normal draws shaped like ``mean``
    """
    return mean + std * noise


class FastDiagGaussianDistribution(DiagGaussianDistribution):
    """
    SB3's ``DiagGaussianDistribution`` in closed form (same constructor, same methods, same values).

    ``distribution`` (the ``torch.distributions.Normal``) is still available for code that reads it,
    but is only built when something asks for it.

    :param action_dim: number of (flattened) action dimensions
    """

    def __init__(self, action_dim: int):
        super().__init__(action_dim)
        self.mean_actions: th.Tensor | None = None
        self.log_std: th.Tensor | None = None

    @property  # type: ignore[override]
    def distribution(self) -> Normal | None:  # type: ignore[override]
        if self.mean_actions is None or self.log_std is None:
            return None
        return Normal(self.mean_actions, th.ones_like(self.mean_actions) * self.log_std.exp())

    @distribution.setter
    def distribution(self, value: Any) -> None:  # SB3's __init__ assigns None; the parameters are the state
        if value is not None:
            raise AttributeError("FastDiagGaussianDistribution is defined by mean_actions and log_std")

    def proba_distribution(self: SelfFastDiagGaussian, mean_actions: th.Tensor, log_std: th.Tensor) -> SelfFastDiagGaussian:
        """
        :param mean_actions: ``(batch, action_dim)`` means ``μ``
        :param log_std: ``(action_dim,)`` log standard deviations
        """
        self.mean_actions, self.log_std = mean_actions, log_std
        return self

    def _parameters(self) -> tuple[th.Tensor, th.Tensor]:
        assert self.mean_actions is not None and self.log_std is not None, "call proba_distribution() first"
        return self.mean_actions, self.log_std

    def log_prob(self, actions: th.Tensor) -> th.Tensor:
        """:return: ``log π(a|s)`` summed over action dimensions, ``(batch,)``"""
        mean, log_std = self._parameters()
        z = (actions - mean) * th.exp(-log_std)
        return (-0.5 * z.square() - log_std).sum(dim=-1) - self.action_dim * HALF_LOG_2PI

    def entropy(self) -> th.Tensor:
        """:return: the entropy summed over action dimensions, ``(batch,)``"""
        mean, log_std = self._parameters()
        return (log_std.sum() + self.action_dim * (0.5 + HALF_LOG_2PI)).expand(mean.shape[0])

    def sample(self) -> th.Tensor:
        mean, log_std = self._parameters()
        return gaussian_sample(mean, log_std.exp(), th.randn_like(mean))

    def mode(self) -> th.Tensor:
        return self._parameters()[0]
