"""GR2PO: Group Relative Return Policy Optimization, a critic-free PPO-style algorithm."""

from __future__ import annotations

import copy
import io
import os
import pathlib
import warnings
from collections.abc import Callable, Iterable
from contextlib import AbstractContextManager, nullcontext
from typing import Any, ClassVar, Literal, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.utils import FloatSchedule, obs_as_tensor
from stable_baselines3.common.vec_env import VecEnv, VecNormalize, unwrap_vec_normalize
from threadpoolctl import threadpool_limits

from sb3_gr2po.common.advantages import ESTIMATOR_NAMES, GROUPINGS, STATE_BASELINE_ESTIMATORS, AdvantageEstimator, GroupBy
from sb3_gr2po.common.baselines import StateBaseline
from sb3_gr2po.common.buffers import (
    LOOKAHEAD_NEEDS_INDEX_GROUPS,
    DictGroupReturnRolloutBuffer,
    GroupReturnRolloutBuffer,
    check_return_arguments,
    index_observations,
)
from sb3_gr2po.common.files import new_temporary_file
from sb3_gr2po.common.group import LOCAL_GROUP, LocalGroup
from sb3_gr2po.common.normalization import NORMALIZE_OBSERVATIONS, NormalizingFlattenExtractor, policy_adds_normalizer
from sb3_gr2po.common.validation import check_float, check_int, check_schedule
from sb3_gr2po.gr2po.numpy_actor import NumpyGaussianActor
from sb3_gr2po.gr2po.policies import ActorPolicy, CnnActorPolicy, MultiInputActorPolicy

SelfGR2PO = TypeVar("SelfGR2PO", bound="GR2PO")
#: ``batch_size=None`` takes the largest divisor of the rollout size up to this.
DEFAULT_MAX_BATCH_SIZE = 4096
#: rows of the last minibatch on which the updated policy must still be finite (actions, log-probabilities): ``train``
_SCORED_ROWS = 256
#: GR2PO's arguments that it passes to its rollout buffer (not to be overridden by rollout_buffer_kwargs).
BUFFER_ARGUMENTS = ("advantage_estimator", "advantage_clip", "normalize_eps", "group_by", "return_lookahead")
#: what the algorithm passes the buffer from its own state: not to be set through ``rollout_buffer_kwargs`` either
ALGORITHM_BUFFER_ARGUMENTS = ("gamma", "gae_lambda", "n_envs", "device", "group")


FLOAT32_MAX = float(np.finfo(np.float32).max)


def _first_non_finite(tensors: Iterable[tuple[str, th.Tensor]]) -> str | None:
    """The name of the first floating-point tensor holding NaN or inf, ``None`` if all are finite."""
    return next((name for name, t in tensors if t.is_floating_point() and not bool(th.isfinite(t).all())), None)


def _fits_float32(values: np.ndarray | dict[str, np.ndarray]) -> bool:
    """Finite and within float32's range (the buffer's dtype); ``False`` on NaN. Integer arrays always fit."""
    arrays = values.values() if isinstance(values, dict) else (values,)
    return all(not np.issubdtype(array.dtype, np.floating) or bool(np.all(np.abs(array) <= FLOAT32_MAX)) for array in arrays)


def _first_bad_env(observations: np.ndarray | dict[str, np.ndarray], rewards: np.ndarray | None) -> tuple[str, int] | None:
    """``(field, env index)`` of the first value that does not fit float32, observations before rewards."""
    fields = (
        [(f"observation[{key!r}]", array) for key, array in observations.items()]
        if isinstance(observations, dict)
        else [("observation", observations)]
    )
    if rewards is not None:
        fields.append(("reward", rewards))
    for field, array in fields:
        if np.issubdtype(array.dtype, np.floating):
            rows = np.abs(array.reshape(array.shape[0], -1)) <= FLOAT32_MAX
            bad = np.flatnonzero(~rows.all(axis=1))
            if bad.size:
                return field, int(bad[0])
    return None


def _normalization_statistics(vec_normalize: VecNormalize) -> dict[str, Any]:
    """A copy of what one ``VecNormalize.step`` updates (a few small arrays)."""
    obs_rms = vec_normalize.obs_rms
    return {
        "obs_rms": {key: rms.copy() for key, rms in obs_rms.items()} if isinstance(obs_rms, dict) else obs_rms.copy(),
        "ret_rms": vec_normalize.ret_rms.copy(),
        "returns": vec_normalize.returns.copy(),
    }


def _restore_normalization_statistics(vec_normalize: VecNormalize, statistics: dict[str, Any]) -> None:
    vec_normalize.obs_rms = statistics["obs_rms"]
    vec_normalize.ret_rms = statistics["ret_rms"]
    vec_normalize.returns = statistics["returns"]


def check_hyperparameters(rollout_size: int | None = None, loading: bool = False, **values: Any) -> dict[str, Any]:
    """
    Every hyperparameter check of GR2PO, in one place (construction and ``load`` both call it).

    :param rollout_size: ``n_steps * n_envs`` when known, the upper bound of ``batch_size``
    :param loading: checking what ``load`` set: a learning rate or clip range of 0 is then allowed
        (RL Zoo's ``enjoy`` loads with ``learning_rate=0``; such a model predicts but does not move)
    :param values: the hyperparameters, by name
    :return: the values, numbers as Python ``int``/``float`` (numpy scalars are accepted, as PPO does)
    :raises ValueError: naming the first bad parameter and its allowed range
    """
    checked = dict(values)
    checked["n_steps"] = check_int("n_steps", values["n_steps"], 1)
    checked["n_epochs"] = check_int("n_epochs", values["n_epochs"], 1)
    if values["batch_size"] is not None:
        checked["batch_size"] = check_int("batch_size", values["batch_size"], 1, rollout_size)
    overridden = sorted(set(values["rollout_buffer_kwargs"] or {}) & set(BUFFER_ARGUMENTS))
    if overridden:
        raise ValueError(
            f"rollout_buffer_kwargs may not set {overridden}: they are GR2PO's own arguments "
            f"(GR2PO(..., {overridden[0]}=...)), which the buffer receives from the algorithm"
        )
    overridden = sorted(set(values["rollout_buffer_kwargs"] or {}) & set(ALGORITHM_BUFFER_ARGUMENTS))
    if overridden:
        raise ValueError(
            f"rollout_buffer_kwargs may not set {overridden}: the buffer takes them from the algorithm "
            "(its gamma, gae_lambda and device, the env's number of envs, the group it trains in)"
        )
    checked["gamma"], checked["gae_lambda"], checked["normalize_eps"], checked["advantage_clip"] = check_return_arguments(
        values["gamma"], values["gae_lambda"], values["normalize_eps"], values["advantage_clip"]
    )
    for name in ("learning_rate", "clip_range"):
        value = values[name]
        if loading:  # >= 0 and finite, as schedules are checked part-way (progress_remaining < 1)
            if callable(value):
                check_schedule(name, value, allow_none=True, progress_remaining=0.0)
            else:
                check_float(name, value, 0.0, allow_none=name == "clip_range")
        else:
            check_schedule(name, value, allow_none=name == "clip_range")
        if not callable(value) and value is not None:
            checked[name] = float(value)  # SB3's FloatSchedule takes only Python numbers (np.float32 fails there)
    checked["ent_coef"] = check_float("ent_coef", values["ent_coef"], 0.0)
    # inf is meaningful for these two: never stop early, never clip the gradient
    checked["target_kl"] = check_float(
        "target_kl", values["target_kl"], 0.0, low_inclusive=False, high_inclusive=True, allow_none=True
    )
    checked["max_grad_norm"] = check_float(
        "max_grad_norm", values["max_grad_norm"], 0.0, low_inclusive=False, high_inclusive=True
    )
    normalize_observations = values.get("normalize_observations", "auto")
    if not (
        isinstance(normalize_observations, bool)
        or (isinstance(normalize_observations, str) and normalize_observations == "auto")
    ):
        raise ValueError(
            f"normalize_observations must be one of {NORMALIZE_OBSERVATIONS}, got {values['normalize_observations']!r}"
        )
    # each name against its own allowed values first, then the combinations
    if values["advantage_estimator"] not in ESTIMATOR_NAMES:
        raise ValueError(f"advantage_estimator must be one of {ESTIMATOR_NAMES}, got {values['advantage_estimator']!r}")
    if values.get("group_by", "rollout_index") not in GROUPINGS:
        raise ValueError(f"group_by must be one of {GROUPINGS}, got {values['group_by']!r}")
    if values.get("state_baseline", False) not in (True, False):
        raise ValueError(f"state_baseline must be True or False, got {values['state_baseline']!r}")
    if values.get("state_baseline", False) and values["advantage_estimator"] not in STATE_BASELINE_ESTIMATORS:
        raise ValueError(
            f"state_baseline=True needs advantage_estimator in {tuple(STATE_BASELINE_ESTIMATORS)}, "
            f"got {values['advantage_estimator']!r}"
        )
    if values["advantage_estimator"] == "gae_state" and not values.get("state_baseline", False):
        raise ValueError("advantage_estimator='gae_state' needs state_baseline=True (its V_t is the fitted state baseline)")
    checked["return_lookahead"] = check_int("return_lookahead", values.get("return_lookahead", 0), 0, checked["n_steps"])
    if checked["return_lookahead"] and values.get("group_by", "rollout_index") != "rollout_index":
        raise ValueError(LOOKAHEAD_NEEDS_INDEX_GROUPS)
    if values.get("state_baseline", False) and checked["return_lookahead"]:
        # a carried row's return would reach the regressor (through the rows before it) before the row is scored
        raise ValueError("state_baseline=True and return_lookahead > 0 cannot be combined; use one of them")
    return checked


class GR2PO(OnPolicyAlgorithm):
    """
    Group Relative Return Policy Optimization (GR2PO): PPO's clipped surrogate on critic-free
    advantages. The ``N`` parallel envs of the VecEnv form the group: at every rollout time index,
    each env's Monte-Carlo return is z-scored against the other envs' (eqs. 3-5), truncated to
    ``[-c, c]`` (eq. 7), and the actor alone is trained (eq. 8). There is no value network, so nothing
    bootstraps: an episode cut by a time limit ends its return as a terminated one does, and the rollout's last
    steps see a zero tail (``docs/gr2po.md``; ``return_lookahead`` is an option beyond the paper).

    Paper: P. Wang, Q. Zhang, S. Shen and J. Ma, "GR2PO: Group Relative Return Policy Optimization
    for Continuous Robot Control" (HKUST); equation numbers are the paper's ("Methodology").
    Defaults and the choices the paper leaves open are discussed in ``docs/gr2po.md``. The defaults are
    one configuration for every task, as the paper uses one: the Hopper-v5 study's best trial at 1M
    transitions (rounded; ``docs/experiments.md``, the diagnosis's point 7), measured against PPO's defaults on four
    MuJoCo tasks; the initial noise is the policy's (:func:`~sb3_gr2po.gr2po.policies.initial_log_std`).

    :param policy: the policy model to use (``MlpPolicy``, ``CnnPolicy``, ``MultiInputPolicy``)
    :param env: the environment to learn from: a VecEnv with at least 2 envs (the group), or a
        registered env id, from which a ``DummyVecEnv`` of ``n_envs`` envs is built
    :param learning_rate: learning rate, a constant or a schedule of the progress remaining (1 to 0)
    :param n_steps: rollout length ``T`` per env (a rollout holds ``n_steps * n_envs`` transitions)
    :param batch_size: minibatch size, in ``[1, n_steps * n_envs]``; ``None`` (default) adapts it to
        the rollout: the largest divisor of ``n_steps * n_envs`` that is at most 4096 (the whole
        default 1024 x 4 rollout, one minibatch per epoch; 4096 for a 1024 x 16 one; see
        :meth:`default_batch_size` for rollouts without a good divisor), worked out again when a
        ``load()`` brings another number of envs. A
        ``batch_size`` that does not divide the rollout is allowed, with a warning (as PPO): the
        last minibatch of each epoch is then smaller.
    :param n_epochs: passes over the rollout per update
    :param gamma: discount factor γ of the Monte-Carlo return (eq. 3), in [0, 1]
    :param clip_range: ratio clip ε of the surrogate (eq. 8), a constant or a schedule;
        ``None`` removes the ratio clipping (the paper's no-clipping ablation)
    :param advantage_clip: advantage truncation ``c`` (eq. 7); ``None`` disables it
    :param normalize_eps: ``δ`` added to the group standard deviation (eq. 5), > 0
    :param ent_coef: entropy coefficient β; the entropy is averaged over action dimensions (eq. 8)
    :param target_kl: stop the update's epochs early once a minibatch's approximate KL divergence
        to the rollout policy exceeds ``1.5 * target_kl`` (SB3's PPO rule); ``None`` never stops
    :param max_grad_norm: gradient-norm clip
    :param advantage_estimator: ``"return"`` (GR2PO), ``"reward"`` (the paper's GRPO baseline:
        immediate reward z-scored per timestep), ``"gae_group"`` (the paper's GAE variant as we read
        it: a constant baseline, the rollout's mean return, in GAE(λ), then z-scored per timestep) or
        ``"gae_group_index"`` (its other reading: the per-index group mean return ``μ_t`` as ``V_t``);
        with ``state_baseline=True`` also ``"gae_state"`` (**not the paper's method**: GAE(λ) with the
        fitted state baseline ``V(s_t)`` as ``V_t``, zero tail as eq. 3, then z-scored per timestep)
    :param state_baseline: ``False`` (default) is the paper's critic-free method. ``True`` is **not the
        paper's method**, an option that adds a critic: a regressor of the return on the observation and
        the rollout index (:class:`~sb3_gr2po.common.baselines.StateBaseline`, a 64 x 64 tanh MLP, Adam
        1e-3, fitted with the update's ``batch_size`` and ``n_epochs`` on Monte-Carlo returns, kept on the
        CPU) is subtracted from each return (or is GAE's ``V_t``, ``advantage_estimator="gae_state"``)
        before the group statistics of eqs. (4)-(5). A rollout is
        scored by the regressor fitted on the earlier rollouts, then the regressor is fitted on it, so
        the baseline never depends on the actions it scores. Needs ``advantage_estimator`` ``"return"`` or ``"gae_state"`` and
        flat ``Box`` observations; not across processes (``sb3_gr2po.distributed``) yet
    :param group_by: how the group of eqs. (4)-(5) is formed: ``"rollout_index"`` (the paper's: the
        envs' transitions at the same rollout index, whatever their episodes' phase) or
        ``"episode_step"`` (**not the paper's method**, an option: the transitions at the same step
        within their episodes, over every env and rollout index, as the time-indexed baselines of GPG
        and A-GRPO; a step only one transition reached gets zero advantage) or ``"rollout"`` (**not
        the paper's method**: one group of all ``n_steps * n_envs`` transitions, one mean and std, as
        PPO normalises its advantages, per rollout instead of per minibatch)
    :param return_lookahead: ``H``, in ``[0, n_steps]``. 0 (default) is the paper's rollout: every
        transition is trained on in the update after it was collected, so the zero tail (eq. 3) leaves
        the returns of a rollout's last steps with only 1 to ``~1/(1-γ)`` rewards. ``H > 0`` is **not the
        paper's method**, an option: each rollout's last ``H`` steps are trained on in the *next*
        update, once ``H`` more steps of rewards complete their returns, so every trained return sums at
        least ``H`` rewards (or reaches its episode's end). Each update still trains on ``n_steps *
        n_envs`` transitions, each transition once (a carried one with the log-probability of the policy
        that collected it, one update old); the first rollout after the envs are reset (a ``learn``
        that resets them) collects ``H`` extra steps per env. Only with ``group_by="rollout_index"``,
        and not with ``state_baseline``
    :param n_envs: group size used when ``env`` is an env id (ignored for a VecEnv)
    :param use_sde: use generalised State-Dependent Exploration (Box actions)
    :param sde_sample_freq: with gSDE, sample a new noise matrix every n steps (-1: once per rollout)
    :param rollout_buffer_class: rollout buffer class; by default :class:`GroupReturnRolloutBuffer`
        (or its Dict variant)
    :param rollout_buffer_kwargs: extra keyword arguments of the rollout buffer (GR2PO's own
        ``advantage_estimator``, ``advantage_clip``, ``normalize_eps``, ``group_by`` and
        ``return_lookahead`` are refused here: pass them as arguments of GR2PO)
    :param stats_window_size: episodes averaged in the ``rollout/`` logs
    :param tensorboard_log: tensorboard log folder (``None``: no tensorboard)
    :param policy_kwargs: keyword arguments of the policy (``net_arch=[64, 64]`` or ``dict(pi=[...])``)
    :param verbose: 0 silent, 1 info, 2 debug
    :param seed: seed of the random generators (and of the envs)
    :param device: PyTorch device; ``"auto"`` picks CUDA when present
    :param _init_setup_model: whether to build the networks at construction
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpPolicy": ActorPolicy,
        "CnnPolicy": CnnActorPolicy,
        "MultiInputPolicy": MultiInputActorPolicy,
    }
    policy: ActorPolicy  # type: ignore[assignment]
    rollout_buffer: GroupReturnRolloutBuffer
    #: where the group's envs are: all in ``env`` (the default), or spread over processes (``sb3_gr2po.distributed``)
    group: LocalGroup = LOCAL_GROUP

    def __init__(
        self,
        policy: str | type[ActorPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 5e-4,
        n_steps: int = 1024,
        batch_size: int | None = None,
        n_epochs: int = 5,
        gamma: float = 0.9999,
        clip_range: float | Schedule | None = 0.3,
        advantage_clip: float | None = 1.0,
        normalize_eps: float = 1e-8,
        ent_coef: float = 0.0065,
        target_kl: float | None = 0.1,
        max_grad_norm: float = 0.5,
        advantage_estimator: AdvantageEstimator = "return",
        group_by: GroupBy = "rollout_index",
        return_lookahead: int = 0,
        state_baseline: bool = False,
        normalize_observations: bool | Literal["auto"] = "auto",
        gae_lambda: float = 0.95,
        n_envs: int = 4,
        use_sde: bool = False,
        sde_sample_freq: int = -1,
        rollout_buffer_class: type[RolloutBuffer] | None = None,
        rollout_buffer_kwargs: dict[str, Any] | None = None,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ):
        if _init_setup_model:
            # Checked before any env is built, so a typo costs nothing (and again in _setup_model,
            # the one place that load() goes through too).
            checked = check_hyperparameters(
                n_steps=n_steps,
                batch_size=batch_size,
                n_epochs=n_epochs,
                gamma=gamma,
                gae_lambda=gae_lambda,
                learning_rate=learning_rate,
                clip_range=clip_range,
                advantage_clip=advantage_clip,
                normalize_eps=normalize_eps,
                ent_coef=ent_coef,
                target_kl=target_kl,
                max_grad_norm=max_grad_norm,
                advantage_estimator=advantage_estimator,
                group_by=group_by,
                return_lookahead=return_lookahead,
                state_baseline=state_baseline,
                normalize_observations=normalize_observations,
                rollout_buffer_kwargs=rollout_buffer_kwargs,
            )
            n_steps, n_epochs, batch_size = checked["n_steps"], checked["n_epochs"], checked["batch_size"]
            gamma, gae_lambda, advantage_clip = checked["gamma"], checked["gae_lambda"], checked["advantage_clip"]
            normalize_eps, ent_coef, target_kl = checked["normalize_eps"], checked["ent_coef"], checked["target_kl"]
            max_grad_norm, return_lookahead = checked["max_grad_norm"], checked["return_lookahead"]
            if isinstance(env, str):
                n_envs = check_int("n_envs", n_envs, 2)
                env = make_vec_env(env, n_envs=n_envs)
            self._check_group(env, self.group.world_size)

        super().__init__(
            policy,  # type: ignore[arg-type]
            env,
            learning_rate=learning_rate,
            n_steps=n_steps,
            gamma=gamma,
            gae_lambda=gae_lambda,
            ent_coef=ent_coef,
            vf_coef=0.0,
            max_grad_norm=max_grad_norm,
            use_sde=use_sde,
            sde_sample_freq=sde_sample_freq,
            rollout_buffer_class=rollout_buffer_class,
            rollout_buffer_kwargs=rollout_buffer_kwargs,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            device=device,
            seed=seed,
            _init_setup_model=False,
            supported_action_spaces=(spaces.Box, spaces.Discrete, spaces.MultiDiscrete, spaces.MultiBinary),
        )
        adaptive = _init_setup_model and batch_size is None
        if _init_setup_model and self.env is not None:
            rollout_size = n_steps * self.env.num_envs * self.group.world_size  # the whole group's rollout
            if batch_size is None:
                batch_size = self._group_default_batch_size()
            check_int("batch_size", batch_size, 1, rollout_size)
            if rollout_size % batch_size:
                warnings.warn(
                    f"batch_size={batch_size} does not divide the rollout of n_steps * n_envs = {n_steps} * "
                    f"{self.env.num_envs} = {rollout_size} transitions: every epoch ends with a minibatch of "
                    f"{rollout_size % batch_size}. (Info: n_steps={n_steps}, n_envs={self.env.num_envs})",
                    UserWarning,
                    stacklevel=2,
                )
        self.batch_size: int = batch_size  # type: ignore[assignment]  # None only until load() sets the saved one
        # batch_size=None follows the rollout: the value it chose, worked out again by learn() for the env and group
        # a load() brings, while batch_size is still that value (one set by hand since is kept). None: a chosen
        # batch_size (load() builds the model with _init_setup_model=False: the file's value, or load()'s, decides)
        self._adaptive_batch_size: int | None = batch_size if adaptive else None
        self.n_epochs = n_epochs
        self.clip_range = clip_range
        self.advantage_clip = advantage_clip
        self.normalize_eps = normalize_eps
        self.target_kl = target_kl
        self.advantage_estimator = advantage_estimator
        self.group_by = group_by
        self.return_lookahead = return_lookahead
        self.state_baseline = state_baseline
        # load() (SB3 builds the model with _init_setup_model=False) replaces this with the file's decision; a
        # file saved before the option existed has none, and its policy was built without it: False
        self.normalize_observations: bool | Literal["auto"] = normalize_observations if _init_setup_model else False
        self.baseline: StateBaseline | None = None
        self._baseline_inputs: th.Tensor | None = None  # the rollout's regressor inputs, scored and then fitted on
        # The optimizer steps the last update took: n_epochs x minibatches, fewer when the KL stop ended it
        # (also logged as train/gradient_steps); None before the first update.
        self.last_update_gradient_steps: int | None = None

        if _init_setup_model:
            self._setup_model()

    def _group_default_batch_size(self) -> int:
        """What ``batch_size=None`` is for this model's rollout (the whole group's)."""
        return self.default_batch_size(self.n_steps * self.n_envs * self.group.world_size)

    @staticmethod
    def default_batch_size(rollout_size: int) -> int:
        """
        The minibatch size of ``batch_size=None``: the largest divisor of the rollout that is at most
        :data:`DEFAULT_MAX_BATCH_SIZE`, so every minibatch of an epoch has the same size; when that
        divisor is below a quarter of ``min(rollout_size, 4096)`` (a rollout with no good divisor, e.g.
        2 x 4099), ``min(rollout_size, 4096)`` itself, with a shorter last minibatch.

        :param rollout_size: ``n_steps * n_envs``
        """
        cap = min(rollout_size, DEFAULT_MAX_BATCH_SIZE)
        divisor = max(size for size in range(1, cap + 1) if rollout_size % size == 0)
        return divisor if 4 * divisor >= cap else cap

    def save(
        self,
        path: str | pathlib.Path | io.BufferedIOBase,
        exclude: Iterable[str] | None = None,
        include: Iterable[str] | None = None,
    ) -> None:
        """
        SB3's ``save``, atomic for a file path: the zip is written to a temporary file in the same
        folder and moved into place only once complete, so a save that fails (or a process killed
        mid-save) leaves the previous file whole instead of a truncated one.

        :param path: where to save (``.zip`` is appended when there is no suffix, as SB3), or a file object
        :param exclude: names of attributes to leave out, on top of the default ones
        :param include: names of attributes to save that are left out by default
        """
        if isinstance(path, io.BufferedIOBase):
            return super().save(path, exclude=exclude, include=include)
        final = pathlib.Path(path)
        if final.suffix == "":
            final = final.with_suffix(".zip")  # SB3's open_path convention
        if final.is_symlink():  # written through, as a plain open writes (the rename would replace the link)
            final = pathlib.Path(os.path.realpath(final))
        final.parent.mkdir(parents=True, exist_ok=True)
        tmp_name = str(new_temporary_file(final.parent, final.name))  # SB3 saves to a name with a suffix: .tmp
        try:
            super().save(tmp_name, exclude=exclude, include=include)
            os.replace(tmp_name, final)
        except BaseException:
            pathlib.Path(tmp_name).unlink(missing_ok=True)
            raise

    def _warn_if_normalised_twice(self) -> None:
        """At construction, load and learn (a ``set_env`` in between may bring a VecNormalize)."""
        vec_normalize = None if self.env is None else unwrap_vec_normalize(self.env)
        normalizing = isinstance(self.policy.features_extractor, NormalizingFlattenExtractor)
        if normalizing and vec_normalize is not None and vec_normalize.norm_obs:
            warnings.warn(
                "the policy normalises its observations (NormalizingFlattenExtractor) and the env is a "
                "VecNormalize with norm_obs=True: the observations are normalised twice; use one of them",
                UserWarning,
                stacklevel=3,
            )

    def _add_observation_normalizer(self) -> None:
        """Decide ``normalize_observations`` (``"auto"`` becomes True or False); name the extractor in ``policy_kwargs``."""
        vec_normalize = None if self.env is None else unwrap_vec_normalize(self.env)
        normalizes = policy_adds_normalizer(
            self.normalize_observations,
            self.observation_space,
            self.policy_kwargs,
            env_normalizes=vec_normalize is not None and bool(vec_normalize.norm_obs),
            policy_is_flat=self.policy_class is ActorPolicy,
        )
        if normalizes:  # saved with the model, so load() builds the same policy whatever env it is given
            self.policy_kwargs = {**self.policy_kwargs, "features_extractor_class": NormalizingFlattenExtractor}
        self.normalize_observations = normalizes

    def _setup_learn(self, total_timesteps: int, callback: MaybeCallback = None, reset_num_timesteps: bool = True,
                     tb_log_name: str = "run", progress_bar: bool = False) -> tuple[int, BaseCallback]:  # fmt: skip
        self._warn_if_normalised_twice()
        resets_env = reset_num_timesteps or self._last_obs is None  # SB3's condition for env.reset()
        result = super()._setup_learn(total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar)
        if resets_env and getattr(self, "rollout_buffer", None) is not None:
            self.rollout_buffer.forget_episodes()  # no rows carried, no step counts continued, across a reset
        return result

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts, variables = super()._get_torch_save_params()
        if self.baseline is not None:  # the state_baseline option's regressor and its optimizer
            state_dicts = [*state_dicts, "baseline", "baseline.optimizer"]
        return state_dicts, variables

    @classmethod
    def load(  # type: ignore[override]
        cls: type[SelfGR2PO],
        path: str | pathlib.Path | io.BufferedIOBase,
        env: GymEnv | None = None,
        device: th.device | str = "auto",
        custom_objects: dict[str, Any] | None = None,
        print_system_info: bool = False,
        force_reset: bool = True,
        **kwargs: Any,
    ) -> SelfGR2PO:
        """
        SB3's ``load``; a ``batch_size`` given here replaces the file's, ``None`` making it follow the rollout again
        (as at construction: :meth:`default_batch_size` of the new ``n_steps * n_envs``).

        :param path: the saved model (``.zip``)
        :param env: the env to learn or predict with (``n_envs`` may differ from the saved model's)
        :param device: where to put the policy
        :param custom_objects: objects to use instead of the saved ones (SB3's meaning)
        :param print_system_info: print the system info of the save and of this machine
        :param force_reset: reset the env before the next ``learn`` (SB3's default)
        :param kwargs: attributes to set on the loaded model, checked as at construction (``normalize_observations``
            only if it agrees with the file: the saved policy decides it)
        :return: the loaded model
        :raises ValueError: for a ``normalize_observations`` that contradicts the saved policy, or an ``n_envs``
            other than the env's (SB3 would set it and fail at the first step)
        """
        if "n_envs" in kwargs:  # the constructor's n_envs makes an env id's envs; here the env given decides
            given = env.num_envs if isinstance(env, VecEnv) else (None if env is None else 1)
            if kwargs["n_envs"] != given:
                raise ValueError(
                    f"n_envs={kwargs['n_envs']} at load: the env given decides how many envs there are "
                    f"({'none given' if given is None else given}); pass env= a VecEnv of that many envs instead"
                )
            del kwargs["n_envs"]
        if "batch_size" in kwargs:
            kwargs["_adaptive_batch_size"] = None  # a number given here is kept; None makes learn() work it out
        # the saved policy decides whether it normalises (its statistics are in the file); RL Zoo's --trained-agent
        # passes the yml's hyperparameters here, so a value that agrees with the file (or "auto") is accepted
        asked = kwargs.pop("normalize_observations", "auto")
        if asked not in NORMALIZE_OBSERVATIONS:
            raise ValueError(f"normalize_observations must be one of {NORMALIZE_OBSERVATIONS}, got {asked!r}")
        try:
            with warnings.catch_warnings():  # said when the model was made: its saved policy_kwargs keep the user's dict
                warnings.filterwarnings("ignore", message=r"GR2PO has no critic: net_arch\['vf'\] is ignored")
                model = super().load(path, env, device, custom_objects, print_system_info, force_reset, **kwargs)
        except ValueError as error:
            # policy_kwargs as given at construction, where normalize_observations added the extractor to the saved
            # ones: SB3 compares them with the file's, so they are compared with that addition
            passed = kwargs.get("policy_kwargs")
            if "policy kwargs do not equal" not in str(error) or passed is None or "features_extractor_class" in passed:
                raise
            kwargs["policy_kwargs"] = {**passed, "features_extractor_class": NormalizingFlattenExtractor}
            if isinstance(path, io.BufferedIOBase):
                path.seek(0)
            model = super().load(path, env, device, custom_objects, print_system_info, force_reset, **kwargs)
        normalizes = isinstance(model.policy.features_extractor, NormalizingFlattenExtractor)
        if asked != "auto" and asked != normalizes:
            raise ValueError(
                f"normalize_observations={asked!r} contradicts the saved policy, which "
                f"{'normalises' if normalizes else 'does not normalise'} its observations (a NormalizingFlattenExtractor "
                "and its statistics are in the file, or not): load without it"
            )
        return model

    def _excluded_save_params(self) -> list[str]:
        # The rollout's numpy noise generator: reseeded from ``seed`` at load (``_setup_model``), as
        # SB3 treats its other generators; pickling it would only store state that is thrown away.
        # ``group`` says where this run's group lives (a process-local fact, like ``env``).
        # ``_baseline_inputs`` is the last rollout's regressor inputs, rebuilt by every rollout.
        return [*super()._excluded_save_params(), "_action_noise_rng", "group", "_baseline_inputs"]

    @staticmethod
    def _check_group(env: GymEnv | None, world_size: int = 1) -> None:
        """:raises ValueError: unless ``env`` is a VecEnv of at least 2 envs (the group), counting every process's."""
        if env is None:
            return
        num_envs = env.num_envs if isinstance(env, VecEnv) else 1
        if num_envs * world_size < 2:
            raise ValueError(
                f"GR2PO needs a group of at least 2 parallel envs (its advantages are z-scores across them), "
                f"got a {'VecEnv with 1 env' if isinstance(env, VecEnv) else 'single, non-vectorised env'}. "
                "Pass an env id with n_envs >= 2, or make_vec_env(env_id, n_envs=16)."
            )

    def _setup_model(self) -> None:
        if not issubclass(self.policy_class, ActorPolicy):
            raise ValueError(
                f"GR2PO cannot use the policy {self.policy_class.__name__}: a file saved by another algorithm "
                f"(this one has an actor-critic or other policy) must be loaded with that algorithm, e.g. PPO.load()"
            )
        # Construction and load() both come here: hyperparameters given to load() are checked as at construction.
        checked = check_hyperparameters(
            n_steps=self.n_steps,
            batch_size=self.batch_size,
            n_epochs=self.n_epochs,
            gamma=self.gamma,
            gae_lambda=self.gae_lambda,
            learning_rate=self.learning_rate,
            clip_range=self.clip_range,
            advantage_clip=self.advantage_clip,
            normalize_eps=self.normalize_eps,
            ent_coef=self.ent_coef,
            target_kl=self.target_kl,
            max_grad_norm=self.max_grad_norm,
            advantage_estimator=self.advantage_estimator,
            group_by=self.group_by,
            return_lookahead=self.return_lookahead,
            state_baseline=self.state_baseline,
            normalize_observations=self.normalize_observations,
            rollout_buffer_kwargs=self.rollout_buffer_kwargs,
            loading=True,  # batch_size against the (possibly new) group: checked by learn(), not here
        )
        self.learning_rate, self.clip_range = checked["learning_rate"], checked["clip_range"]
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        if self.rollout_buffer_class is None:
            is_dict = isinstance(self.observation_space, spaces.Dict)
            self.rollout_buffer_class = DictGroupReturnRolloutBuffer if is_dict else GroupReturnRolloutBuffer
        if not (
            isinstance(self.rollout_buffer_class, type) and issubclass(self.rollout_buffer_class, GroupReturnRolloutBuffer)
        ):
            # SB3's RolloutBuffer computes no group returns; it would fail later on an unknown keyword
            raise ValueError(
                "rollout_buffer_class must be GroupReturnRolloutBuffer or a subclass of it (it computes the group's "
                f"returns and advantages), got {self.rollout_buffer_class!r}"
            )
        # A model loaded with a single env (to evaluate or record it) needs no buffer; learn() refuses it.
        if self.n_envs * self.group.world_size >= 2:
            self.rollout_buffer = self.rollout_buffer_class(  # type: ignore[assignment]
                self.n_steps,
                self.observation_space,  # type: ignore[arg-type]
                self.action_space,
                device=self.device,
                gamma=self.gamma,
                gae_lambda=self.gae_lambda,
                n_envs=self.n_envs,
                **{
                    "advantage_estimator": self.advantage_estimator,
                    "group_by": self.group_by,
                    "return_lookahead": self.return_lookahead,
                    "normalize_eps": self.normalize_eps,
                    "advantage_clip": self.advantage_clip,
                    "group": self.group,
                    **self.rollout_buffer_kwargs,
                },
            )
        self._add_observation_normalizer()
        self.policy = self.policy_class(  # type: ignore[assignment]
            self.observation_space, self.action_space, self.lr_schedule, use_sde=self.use_sde, **self.policy_kwargs
        )
        self.policy = self.policy.to(self.device)
        self._maybe_recommend_cpu("ActorPolicy")
        self._warn_if_normalised_twice()
        if self.state_baseline:
            if not isinstance(self.observation_space, spaces.Box):
                raise ValueError(
                    f"state_baseline=True needs a flat Box observation space, got {type(self.observation_space).__name__}"
                )
            self.baseline = StateBaseline(int(np.prod(self.observation_space.shape)))
        if self.clip_range is not None:
            self.clip_range = FloatSchedule(self.clip_range)

    def collect_rollouts(
        self,
        env: VecEnv,
        callback: BaseCallback,
        rollout_buffer: RolloutBuffer,
        n_rollout_steps: int,
    ) -> bool:
        """
        Collect ``n_rollout_steps`` group transitions with the current policy, then compute the
        old log-probabilities (one batched pass), the returns and the advantages.

        The per-step loop does only what a step needs: one actor forward, the env step, the
        buffer write and the callback; the critic forward, the per-step log-probability and the
        per-env timeout-bootstrap loop of SB3's version are gone.

        :param env: the training environment
        :param callback: called at every step, and at the start and end of the rollout
        :param rollout_buffer: buffer to fill (a :class:`GroupReturnRolloutBuffer`)
        :param n_rollout_steps: steps per env that the update trains on (``n_steps``); with
            ``return_lookahead`` ``H``, the first rollout collects ``H`` more (later ones carry them)
        :return: ``True`` if the rollout completed, ``False`` if a callback stopped it
        """
        assert isinstance(rollout_buffer, GroupReturnRolloutBuffer), "GR2PO needs a GroupReturnRolloutBuffer"
        assert self._last_obs is not None, "No previous observation was provided"
        assert n_rollout_steps == rollout_buffer.trained_steps, "the rollout buffer was made for another n_steps"
        self.policy.set_training_mode(False)
        self._refuse_non_finite_policy()
        n_rollout_steps = rollout_buffer.start_rollout()
        if self.use_sde:
            self.policy.reset_noise(env.num_envs)
        callback.on_rollout_start()

        sampling_policy = [tensor.detach().clone() for tensor in self.policy.state_dict().values()]
        sample_actions, blas_limit = self._action_sampler()
        with blas_limit:
            if not self._run_steps(env, callback, rollout_buffer, n_rollout_steps, sample_actions):
                return False
        self._refuse_a_policy_changed_during_the_rollout(sampling_policy)

        rollout_buffer.set_log_probs(self._rollout_log_probs(rollout_buffer))
        state_values = None
        if self.baseline is not None:  # fitted on earlier rollouts only: independent of this rollout's actions
            self._baseline_inputs = StateBaseline.features(rollout_buffer.observations)  # fitted on in train()
            state_values = self.baseline.predict(self._baseline_inputs)
        rollout_buffer.compute_returns_and_advantage(state_values=state_values)

        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    def _run_steps(
        self,
        env: VecEnv,
        callback: BaseCallback,
        rollout_buffer: GroupReturnRolloutBuffer,
        n_rollout_steps: int,
        sample_actions: Callable[[np.ndarray | dict[str, np.ndarray]], np.ndarray],
    ) -> bool:
        """The per-step loop of :meth:`collect_rollouts`; ``False`` if a callback stopped it."""
        action_space = self.action_space
        clip_actions = isinstance(action_space, spaces.Box) and not self.policy.squash_output
        unscale_actions = isinstance(action_space, spaces.Box) and self.policy.squash_output
        resample_sde = self.use_sde and self.sde_sample_freq > 0
        vec_normalize = (
            self._vec_normalize_env if self._vec_normalize_env is not None and self._vec_normalize_env.training else None
        )
        self._refuse_non_finite(self._last_obs, None, 0, None)  # type: ignore[arg-type]  # e.g. a NaN from reset()
        step_transitions = env.num_envs * self.group.world_size  # num_timesteps counts the whole group's

        for n_steps in range(n_rollout_steps):
            if resample_sde and n_steps % self.sde_sample_freq == 0:
                self.policy.reset_noise(env.num_envs)
            obs = self._last_obs  # callbacks read SB3's rollout locals; this is PPO's obs_tensor, as numpy
            actions = sample_actions(obs)  # type: ignore[arg-type]
            clipped_actions = actions
            if clip_actions:
                clipped_actions = np.clip(actions, action_space.low, action_space.high)  # type: ignore[attr-defined]
            elif unscale_actions:
                clipped_actions = self.policy.unscale_action(actions)

            statistics = _normalization_statistics(vec_normalize) if vec_normalize is not None else None
            new_obs, rewards, dones, infos = env.step(clipped_actions)
            # Refused here, before the observation picks an action: NaN, inf, or beyond float32 (the buffer's dtype).
            if not (_fits_float32(new_obs) and _fits_float32(rewards)):  # type: ignore[arg-type]
                self._refuse_non_finite(new_obs, rewards, n_steps, statistics)  # type: ignore[arg-type]
            self.num_timesteps += step_transitions

            callback.update_locals(locals())
            if not callback.on_step():
                return False
            if dones.any():
                # Episode statistics only exist on the steps that end an episode.
                ended = np.flatnonzero(dones)
                self._update_info_buffer([infos[i] for i in ended], dones[ended])

            rollout_buffer.add(obs, actions, rewards, self._last_episode_starts)  # type: ignore[arg-type]
            self._last_obs = new_obs  # type: ignore[assignment]
            self._last_episode_starts = dones
        return True

    def _action_sampler(self) -> tuple[Callable[[np.ndarray | dict[str, np.ndarray]], np.ndarray], AbstractContextManager]:
        """
        The rollout's ``observations -> actions`` function, numpy for a CPU MLP Gaussian, else
        torch, and the context to run the rollout in: for numpy, BLAS limited to one thread. A
        ``(n_envs, 64)`` matmul gains nothing from threads, and OpenBLAS's spinning workers would
        compete with the env's own (EnvPool's threads, SubprocVecEnv's processes): with EnvPool,
        512 envs and 2 cores, OpenBLAS's default threads make the rollout 1.46x slower
        (sb3_gr2po/benchmark/blas_threads.py).
        """
        if NumpyGaussianActor.supports(self.policy):
            actor = NumpyGaussianActor(self.policy, self._action_noise_rng)
            return actor.sample, threadpool_limits(limits=1, user_api="blas")  # type: ignore[return-value]

        def sample_with_torch(observations: np.ndarray | dict[str, np.ndarray]) -> np.ndarray:
            with th.no_grad():
                return self.policy.sample_actions(obs_as_tensor(observations, self.device)).cpu().numpy()

        return sample_with_torch, nullcontext()

    def set_random_seed(self, seed: int | None = None) -> None:
        """
        Seed Python, numpy, torch, the action space, the env and the rollout's exploration noise.

        :param seed: the seed; ``None``: the noise is seeded from numpy's global state, so that a run seeded
            globally (SB3's ``set_random_seed(0)`` before the model) is reproduced, as PPO's torch sampling is
        """
        super().set_random_seed(seed)
        self._action_noise_rng = np.random.default_rng(seed if seed is not None else np.random.randint(2**62, dtype=np.int64))

    def _refuse_a_policy_changed_during_the_rollout(self, sampling_policy: list[th.Tensor]) -> None:
        """
        The old log-probabilities are computed after the rollout's last step (one batched pass), from the
        policy it was sampled with: a change in between (a callback's ``on_step`` annealing ``log_std``,
        ``set_parameters``) would give them for another policy, and the update a wrong ratio.

        :param sampling_policy: the policy's state (``state_dict`` values) when the rollout started
        :raises ValueError: naming the first tensor that changed
        """
        for (name, tensor), before in zip(self.policy.state_dict().items(), sampling_policy, strict=True):
            if not th.equal(tensor, before):
                raise ValueError(
                    f"the policy's {name} changed during the rollout (a callback's on_step, or set_parameters?): GR2PO "
                    "computes a rollout's old log-probabilities after its last step, from the policy it sampled with; "
                    "change the policy in on_rollout_start or on_rollout_end instead"
                )

    def _refuse_non_finite_policy(self) -> None:
        """
        ``train`` undoes an update that leaves a non-finite weight, so one here came from outside (``load``,
        ``set_parameters``, a callback): refused before such a policy samples actions for the env.

        :raises ValueError: naming the first non-finite parameter or buffer (e.g. the normaliser's statistics)
        """
        name = _first_non_finite((*self.policy.named_parameters(), *self.policy.named_buffers()))
        if name is not None:
            raise ValueError(
                f"the policy's {name} holds NaN or inf (set by load(), set_parameters() or a callback: GR2PO's "
                "own updates undo any that would): refused before it sampled an action, the env was not stepped"
            )

    def _refuse_non_finite(
        self,
        observations: np.ndarray | dict[str, np.ndarray],
        rewards: np.ndarray | None,
        step: int,
        statistics: dict[str, Any] | None,
    ) -> None:
        """
        :raises ValueError: naming the env and step of a NaN/inf (or float32-overflowing) observation or
            reward, after restoring the VecNormalize statistics of before that step
        """
        vec_normalize = self._vec_normalize_env
        if statistics is None and _fits_float32(observations) and (rewards is None or _fits_float32(rewards)):
            return
        raw_observations, raw_rewards = observations, rewards
        if vec_normalize is not None and statistics is not None:
            # Normalisation spreads one env's NaN to every env (through the shared statistics): the
            # unnormalised values say which env it came from.
            raw_observations, raw_rewards = vec_normalize.get_original_obs(), vec_normalize.get_original_reward()
        bad = _first_bad_env(raw_observations, raw_rewards) or _first_bad_env(observations, rewards)
        if bad is None:
            return
        restored = ""
        if vec_normalize is not None and statistics is not None:
            _restore_normalization_statistics(vec_normalize, statistics)
            restored = " and the VecNormalize statistics are those of before that step"
        field, env_index = bad
        raise ValueError(
            f"non-finite {field} from env index {env_index} at rollout step {step} (NaN, inf, or beyond float32; "
            f"around total timestep {self.num_timesteps}), refused before it was used: no weight was changed{restored}. "
            "Check the environment (or wrap it with VecCheckNan to find the cause)."
        )

    def _rollout_log_probs(self, rollout_buffer: GroupReturnRolloutBuffer) -> th.Tensor:
        """log π_θold(a|s) of every action this rollout collected: the denominator of the ratio, eq. (6)."""
        flat = rollout_buffer.flat_tensors()
        first, size = rollout_buffer.first_new_row * rollout_buffer.n_envs, rollout_buffer.buffer_size * rollout_buffer.n_envs
        chunk = max(self.batch_size, 4096)  # bounded memory for image observations
        with th.no_grad():
            return th.cat(
                [
                    self.policy.evaluate_actions(index_observations(flat.observations, rows), flat.actions[rows])[0]
                    for rows in (slice(start, start + chunk) for start in range(first, size, chunk))
                ]
            )

    def train(self) -> None:
        """
        Update the actor on the current rollout: ``n_epochs`` passes of shuffled minibatches over the
        clipped surrogate with entropy bonus (eq. 8), stopped early on the KL divergence.
        """
        self.policy.set_training_mode(True)
        # SB3 computes 1 - num_timesteps / total, negative at a last rollout that overshoots the budget:
        # a linear schedule (the zoo's lin_<value>) would go negative there. Clamped to the schedule's end.
        self._current_progress_remaining = max(self._current_progress_remaining, 0.0)
        progress = self._current_progress_remaining
        # Schedules are checked where they are used: a NaN or negative value part-way is refused.
        check_schedule("learning_rate", self.lr_schedule, progress_remaining=progress)
        check_schedule("clip_range", self.clip_range, allow_none=True, progress_remaining=progress)
        # What the update may be undone to: a non-finite loss or gradient must not reach the weights.
        before = (copy.deepcopy(self.policy.state_dict()), copy.deepcopy(self.policy.optimizer.state_dict()), self._n_updates)
        self._update_learning_rate(self.policy.optimizer)
        clip_range = None if self.clip_range is None else self.clip_range(progress)  # type: ignore[operator]

        pg_losses: list[th.Tensor] = []
        entropy_losses: list[th.Tensor] = []
        clip_fractions: list[th.Tensor] = []
        continue_training = True
        gradient_steps = 0
        # A group spread over several processes: each draws its share of every minibatch.
        minibatch_size = self.batch_size // self.group.world_size
        for epoch in range(self.n_epochs):
            approx_kl_divs: list[th.Tensor] = []  # per epoch, as SB3's PPO: the logged KL is the last epoch's
            for rollout_data in self.rollout_buffer.get(minibatch_size):
                try:
                    log_prob, entropy = self.policy.evaluate_actions(rollout_data.observations, rollout_data.actions)
                except ValueError as error:  # torch's own argument checks (a Categorical of NaN logits, gSDE's Normal)
                    self._undo_update(before, f"a policy that torch refuses ({str(error).splitlines()[0]})")
                advantages = rollout_data.advantages  # the truncated group advantage, eq. (7)

                log_ratio = log_prob - rollout_data.old_log_prob
                ratio = th.exp(log_ratio)  # eq. (6)
                surrogate = advantages * ratio
                if clip_range is not None:
                    surrogate = th.min(surrogate, advantages * th.clamp(ratio, 1 - clip_range, 1 + clip_range))
                policy_loss = -surrogate.mean()  # eq. (8), first term

                if entropy is None:  # no closed form (squashed gSDE): Monte-Carlo estimate
                    entropy = -log_prob
                entropy_loss = -(entropy / self.policy.entropy_dims).mean()  # eq. (8): H-bar, mean over action dims
                loss = policy_loss + self.ent_coef * entropy_loss

                with th.no_grad():
                    # Schulman's k3 estimator of KL(old || new); see SB3's PPO (#417).
                    approx_kl_div = th.mean((ratio - 1) - log_ratio)
                    approx_kl_divs.append(approx_kl_div)
                    pg_losses.append(policy_loss.detach())
                    entropy_losses.append(entropy_loss.detach())
                    if clip_range is not None:
                        clip_fractions.append(th.mean((th.abs(ratio - 1) > clip_range).float()))
                # A host sync only when early stopping is on (on the whole group's KL, so that every process stops
                # at the same minibatch); the finite check after backward() is the minibatch's other one.
                if self.target_kl is not None and (group_kl := self.group.mean(approx_kl_div).item()) > 1.5 * self.target_kl:
                    continue_training = False
                    if self.verbose >= 1:
                        print(f"Early stopping at step {epoch} due to reaching max kl: {group_kl:.2f}")
                    break

                self.policy.optimizer.zero_grad()
                loss.backward()
                self.group.average_gradients(self.policy.parameters())  # the whole minibatch's gradient
                grad_norm = th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
                if not bool(th.isfinite(loss) & th.isfinite(grad_norm)):
                    what = "loss" if not th.isfinite(loss) else "gradient"
                    self._undo_update(before, f"non-finite {what} (loss {loss.item()}, gradient norm {grad_norm.item()})")
                self.policy.optimizer.step()
                gradient_steps += 1

            self._n_updates += 1
            if not continue_training:
                break
        if _first_non_finite(self.policy.named_parameters()) is not None:
            self._undo_update(before, "non-finite weights after the optimizer step (learning rate too large?)")
        # Finite weights can still make a broken policy: one huge step (learning_rate=1e30) that the KL stop ends
        # after it, or that the entropy bonus's gradient keeps finite, leaves an infinite std (exp of a finite
        # log-std). On a few rows of the last minibatch the updated policy must still sample finite actions and give
        # finite log-probabilities to the ones it was trained on (in eval mode, so that no batch-norm statistic
        # moves; every process agrees, so all undo or none).
        self.policy.set_training_mode(False)
        # fork_rng: the check's samples leave the random streams of training (gSDE, dropout, torch sampling) as they were
        try:
            with th.no_grad(), th.random.fork_rng(devices=[self.device] if self.device.type == "cuda" else []):
                rows = slice(0, _SCORED_ROWS)
                distribution = self.policy.get_distribution(index_observations(rollout_data.observations, rows))
                sampled, scored = distribution.get_actions(), distribution.log_prob(rollout_data.actions[rows])
                finite = th.isfinite(sampled).all() & th.isfinite(scored).all()
        except (ValueError, RuntimeError):  # torch refuses the distribution's parameters: as broken as a NaN
            finite = th.tensor(False)
        finally:
            self.policy.set_training_mode(True)
        broken = self.group.mean((~finite).float(), "the vote that the updated policy is finite")  # every rank votes
        if broken.item() > 0:
            self._undo_update(
                before, "a policy with non-finite actions or log-probabilities after the update (learning rate too large?)"
            )

        buffer = self.rollout_buffer
        if isinstance(self.policy.features_extractor, NormalizingFlattenExtractor):
            # After the update, not before: the rollout was sampled, and its log-probabilities are compared,
            # under the statistics of before it. The next rollout is the first to see it in them. Only the
            # rows trained on: with return_lookahead the last H move to the next rollout (counted there).
            trained = buffer.observations[: buffer.trained_steps]  # type: ignore[attr-defined]
            self.policy.features_extractor.normalizer.update(trained, self.group)

        if self.baseline is not None:  # fitted on this rollout, after scoring it (no lookahead: all rows are trained)
            inputs = self._baseline_inputs  # the features the rollout was scored with
            assert inputs is not None
            baseline_loss = self.baseline.fit(inputs, buffer.returns.reshape(-1), self.batch_size, self.n_epochs)
            self.logger.record("train/baseline_loss", baseline_loss)
            self.logger.record("train/baseline_explained_variance", buffer.baseline_explained_variance)
        self.logger.record("train/policy_gradient_loss", th.stack(pg_losses).mean().item())
        self.logger.record("train/entropy_loss", th.stack(entropy_losses).mean().item())
        self.logger.record("train/approx_kl", th.stack(approx_kl_divs).mean().item())
        self.logger.record("train/clip_fraction", th.stack(clip_fractions).mean().item() if clip_fractions else 0.0)
        self.logger.record("train/loss", loss.item())
        self.logger.record("train/return_mean", buffer.return_mean)
        self.logger.record("train/return_std_mean", float(buffer.return_std.mean()))
        self.logger.record("train/advantage_clip_fraction", buffer.advantage_clip_fraction)
        if hasattr(self.policy, "log_std"):
            self.logger.record("train/std", th.exp(self.policy.log_std).mean().item())
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/gradient_steps", gradient_steps)
        self.last_update_gradient_steps = gradient_steps
        if clip_range is not None:
            self.logger.record("train/clip_range", clip_range)

    def _undo_update(self, before: tuple[dict[str, Any], dict[str, Any], int], reason: str) -> None:
        """:raises ValueError: after restoring the weights, optimizer state and update count of before the update."""
        self.policy.load_state_dict(before[0])
        self.policy.optimizer.load_state_dict(before[1])
        self._n_updates = before[2]
        raise ValueError(
            f"{reason} in the update after {self.num_timesteps} transitions: the update was undone, the weights "
            f"and optimizer state are those of before it. Check learning_rate, ent_coef, max_grad_norm and the "
            f"scale of the observations and rewards."
        )

    def learn(
        self: SelfGR2PO,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 1,
        tb_log_name: str = "GR2PO",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfGR2PO:
        """
        Train the actor for ``total_timesteps`` environment transitions (all envs counted).

        :param total_timesteps: transitions to collect
        :param callback: callback(s) called at every step
        :param log_interval: log every ``log_interval`` rollouts
        :param tb_log_name: tensorboard run name
        :param reset_num_timesteps: restart the timestep count (``False`` to resume)
        :param progress_bar: show a tqdm/rich progress bar
        :return: the trained model
        """
        self._check_group(self.env, self.group.world_size)
        # a loaded model may have a new group: batch_size=None adapts to it, a number must fit it
        rollout_size = self.n_steps * self.n_envs * self.group.world_size
        if self.batch_size is None or self.batch_size == self._adaptive_batch_size:
            self.batch_size = self._adaptive_batch_size = self._group_default_batch_size()
        check_int("batch_size", self.batch_size, 1, rollout_size)
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )
