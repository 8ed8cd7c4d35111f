"""
Export a trained actor to one self-contained ONNX file: raw observation in, deterministic action out.

The graph holds everything between a robot's sensor reading and its command: VecNormalize's
observation statistics (mean, variance, epsilon, clip), SB3's observation preprocessing
(float cast, image scaling, one-hot for discrete observations), the actor, its deterministic
action head and ``predict``'s post-processing (clip to the Box bounds or unscale a squashed
action; argmax for categorical actions). No pickled Python travels with it.
"""

from __future__ import annotations

import importlib
import io
import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.distributions import (
    BernoulliDistribution,
    CategoricalDistribution,
    DiagGaussianDistribution,
    MultiCategoricalDistribution,
    StateDependentNoiseDistribution,
)
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.preprocessing import is_image_space, is_image_space_channels_first
from stable_baselines3.common.vec_env import VecNormalize
from torch import nn

from sb3_gr2po.common.normalization import NormalizingFlattenExtractor, ObservationNormalizer
from sb3_gr2po.common.version import package_version

DEFAULT_OPSET = 17


def _require(module: str) -> Any:
    """Import an optional export dependency, or say which extra brings it."""
    try:
        return importlib.import_module(module)
    except ImportError as error:
        raise ImportError(f'{module} is needed for the ONNX export: pip install "sb3-gr2po[onnx]"') from error


OBSERVATION_INPUT = "observation"
ACTION_OUTPUT = "action"


def observation_input_names(observation_space: spaces.Space) -> list[str]:
    """
    :param observation_space: the policy's observation space
    :return: the graph's input names: ``["observation"]``, or the Dict's keys in order
    """
    return list(observation_input_spaces(observation_space))


def observation_input_spaces(observation_space: spaces.Space) -> dict[str, spaces.Space]:
    """
    :param observation_space: the policy's observation space
    :return: each graph input's space, by input name
    """
    if isinstance(observation_space, spaces.Dict):
        return dict(observation_space.spaces)
    return {OBSERVATION_INPUT: observation_space}


def channels_first_images(observation_space: spaces.Space) -> list[str]:
    """
    :param observation_space: the policy's observation space
    :return: the inputs that are channel-first images (SB3's ``VecTransposeImage`` makes a channel-last env's so)
    """
    return [
        name
        for name, space in observation_input_spaces(observation_space).items()
        if is_image_space(space, check_channels=False) and is_image_space_channels_first(space)  # type: ignore[arg-type]
    ]


def check_vec_normalize(vec_normalize: VecNormalize, observation_space: spaces.Space) -> None:
    """
    :param vec_normalize: the statistics to fold into the graph
    :param observation_space: the policy's observation space
    :raises ValueError: when the statistics do not fit the observation space
    """
    if not isinstance(vec_normalize, VecNormalize):
        raise ValueError(f"vec_normalize must be a VecNormalize, got {type(vec_normalize).__name__}")
    if not vec_normalize.norm_obs:
        return
    if isinstance(observation_space, spaces.Dict):
        rms = vec_normalize.obs_rms
        keys = vec_normalize.norm_obs_keys or []
        if not isinstance(rms, dict) or not set(keys) <= set(observation_space.spaces):
            raise ValueError(
                f"vecnormalize statistics (keys {keys}) do not match the model's Dict observation space "
                f"(keys {list(observation_space.spaces)})"
            )
        pairs = [(f"observation[{k!r}]", rms[k].mean.shape, observation_space[k].shape) for k in keys]
    else:
        if isinstance(vec_normalize.obs_rms, dict):
            raise ValueError("vecnormalize statistics are per Dict key, but the model's observations are not a Dict")
        pairs = [("observation", vec_normalize.obs_rms.mean.shape, observation_space.shape)]
    for name, stats_shape, space_shape in pairs:
        if tuple(stats_shape) != tuple(space_shape or ()):
            raise ValueError(
                f"vecnormalize statistics of shape {tuple(stats_shape)} do not match the model's {name} "
                f"shape {tuple(space_shape or ())}: is this the vecnormalize.pkl of another run?"
            )


class DeterministicActor(nn.Module):
    """
    ``predict(normalize_obs(obs), deterministic=True)`` of an SB3 policy as a traceable module.

    :param policy: an actor with ``latent(obs)`` and ``action_net`` (GR2PO's :class:`ActorPolicy`)
        or an SB3 ``ActorCriticPolicy``
    :param vec_normalize: the observation statistics to fold in, if the model was trained under
        ``VecNormalize``
    :param channels_last: take the channel-first image inputs channel-last, (H, W, C)
    """

    low: th.Tensor
    high: th.Tensor

    def __init__(self, policy: BasePolicy, vec_normalize: VecNormalize | None = None, channels_last: bool = False):
        super().__init__()
        self.policy = policy
        self.observation_space = policy.observation_space
        self.action_space = policy.action_space
        self.input_names = observation_input_names(self.observation_space)
        #: image inputs the graph takes channel-last (H, W, C), as the camera gives them, and transposes
        self.transposed = channels_first_images(self.observation_space) if channels_last else []
        if channels_last and not self.transposed:
            raise ValueError(
                f"channels_last: the observation space {self.observation_space} has no channel-first image input to take "
                "channel-last"
            )
        self.normalizers = nn.ModuleDict()
        if vec_normalize is not None:
            check_vec_normalize(vec_normalize, self.observation_space)
            if vec_normalize.norm_obs:
                stats = vec_normalize.obs_rms
                keys = vec_normalize.norm_obs_keys if isinstance(stats, dict) else [OBSERVATION_INPUT]
                for key in keys or []:
                    rms = stats[key] if isinstance(stats, dict) else stats
                    self.normalizers[key] = ObservationNormalizer(
                        rms.mean, rms.var, vec_normalize.epsilon, vec_normalize.clip_obs
                    )
        self.uniform_bounds: tuple[float, float] | None = None
        if isinstance(self.action_space, spaces.Box):
            low, high = self.action_space.low.astype(np.float32), self.action_space.high.astype(np.float32)
            self.register_buffer("low", th.as_tensor(low))
            self.register_buffer("high", th.as_tensor(high))
            if np.all(low == low.flat[0]) and np.all(high == high.flat[0]):
                self.uniform_bounds = (float(low.flat[0]), float(high.flat[0]))

    def _latent(self, observation: th.Tensor | dict[str, th.Tensor]) -> th.Tensor:
        policy: Any = self.policy
        if hasattr(policy, "latent"):  # GR2PO's ActorPolicy
            return policy.latent(observation)
        features = policy.extract_features(observation, policy.pi_features_extractor)  # SB3 ActorCriticPolicy
        return policy.mlp_extractor.forward_actor(features)

    def forward(self, *observations: th.Tensor) -> th.Tensor:
        named = dict(zip(self.input_names, observations, strict=True))
        for key in self.transposed:
            named[key] = named[key].permute(0, 3, 1, 2)  # (N, H, W, C) -> the policy's (N, C, H, W)
        for key, normalizer in self.normalizers.items():
            named[key] = normalizer(named[key])
        observation = named if isinstance(self.observation_space, spaces.Dict) else named[OBSERVATION_INPUT]
        policy: Any = self.policy
        latent = self._latent(observation)  # SB3's preprocess_obs runs inside extract_features
        head = policy.action_net(latent)
        dist = policy.action_dist
        if isinstance(dist, (DiagGaussianDistribution, StateDependentNoiseDistribution)):
            action = head.reshape((-1, *(self.action_space.shape or ())))  # the Gaussian's mean, shaped as predict's
            if policy.squash_output:
                return self.low + 0.5 * (th.tanh(action) + 1.0) * (self.high - self.low)
            if self.uniform_bounds is not None:  # one Clip node instead of Min + Max
                return th.clamp(action, *self.uniform_bounds)
            return th.maximum(th.minimum(action, self.high), self.low)
        if isinstance(dist, CategoricalDistribution):
            return th.argmax(head, dim=1)
        if isinstance(dist, MultiCategoricalDistribution):
            return th.stack([th.argmax(logits, dim=1) for logits in th.split(head, list(dist.action_dims), dim=1)], dim=1)
        if isinstance(dist, BernoulliDistribution):
            return (head > 0).float()  # round(sigmoid(x)) with SB3's round-half-to-even at 0
        raise NotImplementedError(f"no deterministic ONNX head for {type(dist).__name__}")


def _normalization_metadata(vec_normalize: VecNormalize | None, policy: BasePolicy) -> dict[str, Any]:
    """What the graph normalises with: VecNormalize's statistics, the actor's own, both (in that order) or none."""
    extractor = getattr(policy, "features_extractor", None)
    own = extractor.normalizer if isinstance(extractor, NormalizingFlattenExtractor) else None
    wrapped = vec_normalize is not None and vec_normalize.norm_obs
    kinds = [name for name, present in (("VecNormalize", wrapped), ("policy", own is not None)) if present]
    metadata: dict[str, Any] = {"obs_normalization": "+".join(kinds) or "none"}
    if vec_normalize is not None and wrapped:
        metadata.update(
            epsilon=vec_normalize.epsilon, clip_obs=vec_normalize.clip_obs, norm_obs_keys=vec_normalize.norm_obs_keys
        )
    if own is not None:
        metadata.update(policy_epsilon=own.epsilon, policy_clip_obs=own.clip_obs)
    return metadata


def export_onnx(
    model: BaseAlgorithm | BasePolicy,
    path: str | Path,
    vec_normalize: VecNormalize | None = None,
    opset: int = DEFAULT_OPSET,
    channels_last: bool = False,
) -> Path:
    """
    Write the deterministic actor, with the observation normalisation folded in, to one ONNX file.

    The graph maps a *raw* float32 observation batch (dynamic batch axis; one named input per key
    for Dict observations) to what ``model.predict(vec_normalize.normalize_obs(obs),
    deterministic=True)`` returns: float32 Box actions clipped to the bounds (or unscaled when
    squashed), int64 indices for Discrete/MultiDiscrete, float32 bits for MultiBinary.

    :param model: a trained GR2PO (or any SB3 on-policy) model, or its policy
    :param path: where to write the ``.onnx`` file
    :param vec_normalize: the ``VecNormalize`` the model was trained under (its statistics are
        baked in as constants); ``None`` when observations were not normalised
    :param opset: ONNX opset version
    :param channels_last: for an image model, take the images channel-last, (H, W, C), as a camera (and
        a channel-last env) gives them: SB3 trains on such an env through ``VecTransposeImage``, so the
        policy, and by default the graph, take them channel-first, (C, H, W)
    :return: the path written
    :raises ValueError: for ``channels_last`` on a model without a channel-first image input
    """
    onnx = _require("onnx")
    version = package_version()

    # A CPU copy, rebuilt as SB3's BaseModel.load does: exporting must not move the caller's
    # (possibly CUDA) policy, and a deepcopy trips on the distribution's cached tensors.
    source = model.policy if isinstance(model, BaseAlgorithm) else model
    policy = type(source)(**source._get_constructor_parameters())
    policy.load_state_dict(source.state_dict())
    policy.set_training_mode(False)
    actor = DeterministicActor(policy, vec_normalize, channels_last).to("cpu").eval()
    shapes = {name: tuple(space.shape or ()) for name, space in observation_input_spaces(policy.observation_space).items()}
    for name in actor.transposed:
        channels, height, width = shapes[name]
        shapes[name] = (height, width, channels)
    dummy = tuple(th.zeros((1, *shapes[name]), dtype=th.float32) for name in actor.input_names)
    buffer = io.BytesIO()
    with warnings.catch_warnings():
        # The TorchScript exporter needs no optional package (the dynamo one needs onnxscript).
        warnings.filterwarnings("ignore", category=DeprecationWarning)
        warnings.filterwarnings("ignore", category=th.jit.TracerWarning)
        th.onnx.export(
            actor,
            dummy,
            buffer,  # type: ignore[arg-type]
            dynamo=False,
            input_names=actor.input_names,
            output_names=[ACTION_OUTPUT],
            dynamic_axes={name: {0: "batch"} for name in [*actor.input_names, ACTION_OUTPUT]},
            opset_version=opset,
            do_constant_folding=True,
        )
    graph = onnx.load_from_string(buffer.getvalue())
    metadata = {
        "producer": "sb3-gr2po",
        "sb3_gr2po_version": version,
        "policy_class": type(policy).__name__,
        "observation_space": repr(policy.observation_space),
        "action_space": repr(policy.action_space),
        "inputs": json.dumps(actor.input_names),
        "input_shapes": json.dumps({name: ["batch", *shape] for name, shape in shapes.items()}),  # images: their layout
        "normalization": json.dumps(_normalization_metadata(vec_normalize, policy)),
        "deterministic": "true",
    }
    for key, value in metadata.items():
        graph.metadata_props.add(key=key, value=value)
    graph.producer_name = "sb3-gr2po"
    graph.producer_version = version
    onnx.checker.check_model(graph)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    onnx.save(graph, str(path))
    return path


def ort_session(path: str | Path, threads: int = 1) -> Any:
    """
    An onnxruntime CPU session set up for batch-1 latency: one intra-op and one inter-op thread
    (a 64x64 MLP is far too small to split), sequential execution, all graph optimisations,
    no memory-pattern planning needed for a fixed tiny graph.

    :param path: the ``.onnx`` file
    :param threads: intra-op threads
    :return: an ``onnxruntime.InferenceSession``
    """
    ort = _require("onnxruntime")

    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    return ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
