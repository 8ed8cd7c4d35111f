"""
Observation normalisation as part of the actor: VecNormalize's ``normalize_obs`` as a module.

:class:`ObservationNormalizer` is the formula with fixed statistics (what ONNX export folds in from a
``vecnormalize.pkl``). :class:`RunningObservationNormalizer` keeps the statistics itself, updated from
each rollout once the update on that rollout is done, so that the rollout, its update and every
evaluation in between see the same, frozen, statistics. :class:`NormalizingFlattenExtractor` puts it in
front of SB3's ``FlattenExtractor`` (``policy_kwargs=dict(features_extractor_class=...)``): the
statistics then travel in the policy's ``state_dict`` (``save``/``load``), in its ONNX graph and across
the processes of a distributed group, with no ``VecNormalize`` wrapper to keep beside the model.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.preprocessing import is_image_space
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn
from torch.nn import functional as F

#: VecNormalize's defaults
EPSILON = 1e-8
CLIP_OBS = 10.0


class ObservationNormalizer(nn.Module):
    """
    VecNormalize's ``normalize_obs`` as a module: ``clip((x - mean) / sqrt(var + eps), -clip, clip)``.

    Flat observations use inference-mode batch normalisation, which is exactly that formula and
    exports as a single ``BatchNormalization`` node (fewer nodes: lower batch-1 latency).

    :param mean: running mean of the observations
    :param var: running variance of the observations
    :param epsilon: VecNormalize's epsilon
    :param clip_obs: VecNormalize's clip
    """

    mean: th.Tensor
    var: th.Tensor
    inv_std: th.Tensor

    def __init__(self, mean: np.ndarray, var: np.ndarray, epsilon: float = EPSILON, clip_obs: float = CLIP_OBS):
        super().__init__()
        self.register_buffer("mean", th.as_tensor(mean, dtype=th.float32))
        self.register_buffer("var", th.as_tensor(var, dtype=th.float32))
        self.register_buffer("inv_std", th.as_tensor(self._inv_std(var, epsilon), dtype=th.float32))
        self.epsilon = float(epsilon)
        self.clip_obs = float(clip_obs)

    @staticmethod
    def _inv_std(var: np.ndarray, epsilon: float) -> np.ndarray:
        return 1.0 / np.sqrt(np.asarray(var, dtype=np.float64) + epsilon)  # in float64: one rounding, not two

    def forward(self, obs: th.Tensor) -> th.Tensor:
        if self.mean.dim() == 1:
            normalized = F.batch_norm(obs, self.mean, self.var, training=False, eps=self.epsilon)
        else:
            normalized = (obs - self.mean) * self.inv_std
        return th.clamp(normalized, -self.clip_obs, self.clip_obs)


class Reduction(Protocol):
    """What the update needs of a group (``common.group.LocalGroup`` or a distributed one)."""

    def sum(self, array: np.ndarray) -> np.ndarray: ...


class RunningObservationNormalizer(ObservationNormalizer):
    """
    :class:`ObservationNormalizer` whose statistics it keeps itself: the mean and variance of every
    observation passed to :meth:`update`, combined exactly (Chan et al.'s parallel formula, in float64).
    Before the first update they are mean 0 and variance 1: observations pass unchanged (clipped).
    The exact statistics are float64 buffers, so the module does not move to a device without float64
    (Apple's MPS); CPU and CUDA work.

    :param shape: the observation shape
    :param epsilon: added to the variance, as VecNormalize's
    :param clip_obs: the normalised observation's clip, as VecNormalize's
    """

    count: th.Tensor
    running_mean: th.Tensor
    running_var: th.Tensor

    def __init__(self, shape: tuple[int, ...], epsilon: float = EPSILON, clip_obs: float = CLIP_OBS):
        super().__init__(np.zeros(shape), np.ones(shape), epsilon, clip_obs)
        # the exact statistics, in float64 (the float32 buffers above are what forward uses)
        self.register_buffer("count", th.zeros((), dtype=th.float64))
        self.register_buffer("running_mean", th.zeros(shape, dtype=th.float64))
        self.register_buffer("running_var", th.ones(shape, dtype=th.float64))

    def update(self, observations: np.ndarray, group: Reduction) -> None:
        """
        Add a batch of observations to the statistics.

        :param observations: ``(batch, *shape)``: this process's observations
        :param group: where the batch's other observations are (all processes get the same statistics)
        """
        shape = tuple(self.running_mean.shape)
        batch = np.asarray(observations, dtype=np.float64).reshape(-1, *shape)
        if not np.all(np.isfinite(batch)):
            raise ValueError("observations must be finite to update the observation statistics, got NaN or inf")
        totals = group.sum(np.concatenate([[batch.shape[0]], batch.sum(axis=0).ravel()]))
        batch_count = float(totals[0])
        if batch_count == 0:
            return
        batch_mean = totals[1:].reshape(shape) / batch_count
        batch_var = group.sum(((batch - batch_mean) ** 2).sum(axis=0).ravel()).reshape(shape) / batch_count
        count, mean, var = float(self.count), self.running_mean.cpu().numpy(), self.running_var.cpu().numpy()
        total = count + batch_count
        delta = batch_mean - mean
        new_mean = mean + delta * batch_count / total
        new_var = (var * count + batch_var * batch_count + delta**2 * count * batch_count / total) / total
        with th.no_grad():
            self.count.fill_(total)
            self.running_mean.copy_(th.as_tensor(new_mean))
            self.running_var.copy_(th.as_tensor(new_var))
            self.mean.copy_(th.as_tensor(new_mean, dtype=th.float32))
            self.var.copy_(th.as_tensor(new_var, dtype=th.float32))
            self.inv_std.copy_(th.as_tensor(self._inv_std(new_var, self.epsilon), dtype=th.float32))


class NormalizingFlattenExtractor(BaseFeaturesExtractor):
    """
    SB3's ``FlattenExtractor`` behind a :class:`RunningObservationNormalizer`: the actor normalises its
    own observations (GR2PO updates the statistics after each update). Not the paper's method, which
    says nothing of normalisation; the alternative to ``VecNormalize(norm_obs=True)``, not an addition
    to it.

    :param observation_space: a non-image Box (normalised per element, then flattened)
    :param epsilon: added to the variance, as VecNormalize's
    :param clip_obs: the normalised observation's clip, as VecNormalize's
    """

    def __init__(self, observation_space: spaces.Space, epsilon: float = EPSILON, clip_obs: float = CLIP_OBS):
        if not isinstance(observation_space, spaces.Box) or is_image_space(observation_space):
            raise ValueError(
                "NormalizingFlattenExtractor normalises non-image Box observations; got "
                f"{observation_space} (for images or Dict observations use VecNormalize)"
            )
        if not (epsilon > 0 and clip_obs > 0):
            raise ValueError(f"epsilon and clip_obs must be > 0, got epsilon={epsilon!r}, clip_obs={clip_obs!r}")
        super().__init__(observation_space, int(np.prod(observation_space.shape)))
        self.normalizer = RunningObservationNormalizer(tuple(observation_space.shape), epsilon, clip_obs)
        self.flatten = nn.Flatten()

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return self.flatten(self.normalizer(observations))


#: the values of GR2PO's ``normalize_observations``
NORMALIZE_OBSERVATIONS = ("auto", True, False)


def policy_adds_normalizer(
    setting: bool | str,
    observation_space: spaces.Space,
    policy_kwargs: dict | None,
    env_normalizes: bool,
    policy_is_flat: bool = True,
) -> bool:
    """
    What GR2PO's ``normalize_observations`` decides: whether it puts :class:`NormalizingFlattenExtractor` in
    front of the actor (one rule for the algorithm and for the benchmark's configuration hash). An extractor
    that ``policy_kwargs`` names itself is the user's choice, not this option's: ``"auto"`` then decides ``False``.

    :param setting: ``"auto"``, ``True`` or ``False``
    :param observation_space: the policy's observation space
    :param policy_kwargs: the policy's keyword arguments (``features_extractor_class`` is looked at)
    :param env_normalizes: the env is a ``VecNormalize`` with ``norm_obs=True``
    :param policy_is_flat: the policy is the flat ``MlpPolicy`` (not ``CnnPolicy``/``MultiInputPolicy``)
    :raises ValueError: for ``True`` with another extractor, an image or non-Box space, or another policy
    """
    named = (policy_kwargs or {}).get("features_extractor_class")
    flat_box = isinstance(observation_space, spaces.Box) and not is_image_space(observation_space)
    if setting == "auto":
        return named is None and flat_box and policy_is_flat and not env_normalizes
    if setting is not True:
        return False
    if named not in (None, NormalizingFlattenExtractor):
        raise ValueError(
            "normalize_observations=True puts NormalizingFlattenExtractor in front of the actor, but policy_kwargs "
            f"names features_extractor_class={getattr(named, '__name__', named)}; use one of them"
        )
    if not (flat_box and policy_is_flat):
        raise ValueError(
            "normalize_observations=True needs MlpPolicy and a non-image Box observation space, got "
            f"{observation_space} (for images or Dict observations use VecNormalize)"
        )
    return True


#: the names GR2PO adds to those a zoo yml's ``policy_kwargs`` string may use (the zoo evaluates the string)
POLICY_KWARGS_NAMES: dict[str, type] = {"NormalizingFlattenExtractor": NormalizingFlattenExtractor}
