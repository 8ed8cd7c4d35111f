"""Check an exported ``.onnx`` against the model's own ``predict`` with onnxruntime."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.vec_env import VecNormalize

from sb3_gr2po.common.normalization import NormalizingFlattenExtractor
from sb3_gr2po.export.loading import ExportError
from sb3_gr2po.export.onnx_export import channels_first_images, observation_input_names, ort_session


def sample_observations(observation_space: spaces.Space, n: int, rng: np.random.Generator, far: float) -> Any:
    """
    Observations to verify with: the space's own samples, and for unbounded Box spaces also values
    ``far`` times beyond the normalisation clip (to exercise the clipping folded into the graph).

    :param observation_space: the model's observation space
    :param n: how many observations
    :param rng: the random generator (it also seeds the space's sampler)
    :param far: the factor applied to about half the entries of unbounded Box spaces
    :return: a float32 batch of ``n`` observations, or a dict of them for Dict spaces
    """
    if isinstance(observation_space, spaces.Dict):
        return {key: sample_observations(space, n, rng, far) for key, space in observation_space.spaces.items()}
    observation_space.seed(int(rng.integers(2**31)))
    samples = np.stack([observation_space.sample() for _ in range(n)]).astype(np.float32)
    unbounded = _unbounded_entries(observation_space)
    if unbounded is not None:
        scale = rng.choice([1.0, far], size=samples.shape).astype(np.float32)
        samples = np.where(unbounded, samples * scale, samples).astype(np.float32)
    return samples


def in_raw_units(
    samples: Any, observation_space: spaces.Space, vec_normalize: VecNormalize | None, policy: BasePolicy | None = None
) -> Any:
    """
    Read the unbounded entries of :func:`sample_observations`' samples as normalised values and return
    the raw observations that normalise to them (``mean + value * std`` under ``vec_normalize``'s
    statistics, or, without them, the policy's own: ``normalize_observations``), so that the far ones
    land beyond the clip whatever the statistics' scale.

    :param samples: a batch of :func:`sample_observations` (a dict of them for Dict spaces)
    :param observation_space: the model's observation space
    :param vec_normalize: the statistics, or ``None``
    :param policy: the policy, whose own normaliser is used without ``vec_normalize`` (none: the samples
        are returned as they are)
    :return: the raw observations
    """
    if vec_normalize is None or not vec_normalize.norm_obs:
        extractor = getattr(policy, "features_extractor", None)
        if not isinstance(extractor, NormalizingFlattenExtractor):
            return samples
        own = extractor.normalizer
        stats = SimpleNamespace(mean=own.mean.cpu().numpy(), var=own.var.cpu().numpy())
        return _from_normalized(samples, observation_space, stats, own.epsilon)
    if isinstance(observation_space, spaces.Dict):
        keys = vec_normalize.norm_obs_keys or []
        return {key: _from_normalized(value, observation_space[key], vec_normalize.obs_rms[key], vec_normalize.epsilon)
                if key in keys else value for key, value in samples.items()}  # fmt: skip
    return _from_normalized(samples, observation_space, vec_normalize.obs_rms, vec_normalize.epsilon)


def _unbounded_entries(space: spaces.Space) -> np.ndarray | None:
    """The entries of a float Box without a finite bound on both sides (``None`` for other spaces)."""
    if not (isinstance(space, spaces.Box) and np.issubdtype(space.dtype, np.floating)):
        return None
    return ~(np.isfinite(space.low) & np.isfinite(space.high))


def _from_normalized(samples: np.ndarray, space: spaces.Space, stats: Any, epsilon: float) -> np.ndarray:
    unbounded = _unbounded_entries(space)
    if unbounded is None:
        return samples
    raw = stats.mean + samples * np.sqrt(stats.var + epsilon)  # VecNormalize's normalisation, inverted
    return np.where(unbounded, raw, samples).astype(np.float32)


def verify(
    model: BaseAlgorithm,
    onnx_path: str | Path,
    vec_normalize: VecNormalize | None,
    n: int = 256,
    seed: int = 0,
    channels_last: bool = False,
) -> float:
    """
    Run the exported graph and ``predict`` on the same sampled observations (:func:`sample_observations`;
    with VecNormalize statistics, or the policy's own, about half the entries of unbounded Box spaces 10
    ``clip_obs`` standard deviations from the mean, :func:`in_raw_units`, where the graph's clip acts).

    :param model: the model that was exported
    :param onnx_path: the ``.onnx`` file written from it
    :param vec_normalize: the statistics folded into the graph, or ``None``
    :param n: how many observations to compare on
    :param seed: seed of the observation sampler
    :param channels_last: the graph was exported with ``channels_last``: its images are fed (H, W, C)
    :return: the largest absolute difference between onnxruntime on raw observations and
        ``model.predict(vec_normalize.normalize_obs(obs), deterministic=True)``
    :raises ExportError: when the graph's action shape differs from ``predict``'s
    """
    rng = np.random.default_rng(seed)
    clip = vec_normalize.clip_obs if vec_normalize is not None else 10.0
    samples = sample_observations(model.observation_space, n, rng, far=10.0 * clip)
    raw = in_raw_units(samples, model.observation_space, vec_normalize, model.policy)
    normalized = vec_normalize.normalize_obs(raw) if vec_normalize is not None else raw
    expected, _ = model.predict(normalized, deterministic=True)
    session = ort_session(onnx_path)
    names = observation_input_names(model.observation_space)
    feeds = {name: raw[name] for name in names} if isinstance(raw, dict) else {names[0]: raw}
    for name in channels_first_images(model.observation_space) if channels_last else []:
        feeds[name] = np.ascontiguousarray(np.transpose(feeds[name], (0, 2, 3, 1)))  # what a camera gives
    (actual,) = session.run(None, feeds)
    if actual.shape != np.shape(expected):
        raise ExportError(f"onnx action shape {actual.shape} != predict's {np.shape(expected)}")
    return float(np.max(np.abs(actual.astype(np.float64) - np.asarray(expected, dtype=np.float64))))
