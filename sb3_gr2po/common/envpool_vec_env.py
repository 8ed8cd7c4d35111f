"""
An SB3 ``VecEnv`` over EnvPool (the paper's sampler), with SB3's episode-end semantics.

EnvPool steps all envs in C++ threads, but it resets a finished env on the *next* step (that step's
action is ignored and its reward is 0). SB3 expects the step that ends an episode to return the
*new* episode's first observation, the last one in ``infos[i]["terminal_observation"]``, and
``infos[i]["TimeLimit.truncated"]`` for time limits. This adapter resets the finished envs
immediately (``reset(env_ids)``, only on steps where some env finished), so every transition the
learner sees is real and no step is wasted on a silent reset.

``step_async`` sends the actions to EnvPool's threads and returns at once; ``step_wait`` receives.

Requires the optional ``envpool`` package (``pip install "sb3-gr2po[envpool]"``).
"""

from __future__ import annotations

import os
import re
import warnings
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn

from sb3_gr2po.common.validation import check_int


def _box(space: spaces.Box, dtype: np.dtype) -> spaces.Box:
    return spaces.Box(space.low.astype(dtype), space.high.astype(dtype), space.shape, dtype)


class EnvPoolVecEnv(VecEnv):
    """
    :param env_id: an EnvPool task id (``envpool.list_all_envs()``), e.g. ``"Hopper-v5"``
    :param num_envs: number of envs (the GR2PO group size)
    :param seed: EnvPool seed (env ``i`` gets ``seed + i``; taken modulo the int32 range EnvPool accepts)
    :param num_threads: EnvPool worker threads (default: EnvPool's, one per core up to ``num_envs``)
    :param observation_dtype: dtype of the observations returned (and of the observation space):
        float32 by default; the RL Zoo integration passes gymnasium's (float64 for MuJoCo), so a model
        trained on EnvPool runs on gymnasium's env with the same space
    :param envpool_kwargs: further keyword arguments of ``envpool.make`` (e.g. ``max_episode_steps``,
        or the task's options such as ``terminate_when_unhealthy``)
    """

    def __init__(
        self,
        env_id: str,
        num_envs: int,
        seed: int = 0,
        num_threads: int | None = None,
        observation_dtype: Any = np.float32,
        **envpool_kwargs: Any,
    ):
        try:
            import envpool
        except ImportError as error:  # pragma: no cover - exercised only without the extra
            raise ImportError('EnvPoolVecEnv needs envpool: pip install "sb3-gr2po[envpool]"') from error
        num_envs = check_int("num_envs", num_envs, 1)
        if envpool_kwargs.get("batch_size", 0) not in (0, num_envs):  # 0: EnvPool's own default, all envs
            # EnvPool's async mode answers each step with only batch_size envs: this adapter steps them all at once
            raise ValueError(
                f"EnvPoolVecEnv steps every env each step (EnvPool's sync mode): batch_size must be num_envs "
                f"({num_envs}), 0 or left out, got {envpool_kwargs['batch_size']!r}"
            )
        self.env_id = env_id
        self._envpool = envpool
        self._closed = False
        self._make_kwargs = dict(envpool_kwargs)
        if num_threads is not None:
            self._make_kwargs["num_threads"] = num_threads
        self._seed = seed
        self._observation_dtype = np.dtype(observation_dtype)
        self.pool = self._make_pool(num_envs, seed)
        observation_space = self.pool.observation_space
        action_space = self.pool.action_space
        # float32 by default, what the buffer stores (EnvPool reports float64 spaces); integer observations
        # (Atari's uint8 frames) keep their dtype, as the image policies expect it
        if isinstance(observation_space, spaces.Box) and np.issubdtype(observation_space.dtype, np.floating):
            observation_space = _box(observation_space, self._observation_dtype)
        elif isinstance(observation_space, spaces.Box):
            self._observation_dtype = np.dtype(observation_space.dtype)
        if isinstance(action_space, spaces.Box):
            action_space = _box(action_space, np.dtype(np.float32))
        self.render_mode = None
        self._pending_seed: int | None = None
        self._actions: np.ndarray | None = None
        super().__init__(num_envs, observation_space, action_space)

    def _make_pool(self, num_envs: int, seed: int) -> Any:
        # EnvPool takes int32 seeds; SB3/the zoo draw seeds up to 2**32 - 1.
        int32_seed = seed % (2**31 - num_envs)
        try:
            return self._envpool.make(
                self.env_id, env_type="gymnasium", num_envs=num_envs, seed=int32_seed, **self._make_kwargs
            )
        except (TypeError, ValueError, KeyError) as error:
            known = (
                sorted(self._envpool.make_spec(self.env_id).config._fields)
                if self.env_id in self._envpool.list_all_envs()
                else []
            )
            raise ValueError(
                f"EnvPool cannot make {self.env_id} with {sorted(self._make_kwargs)} ({error}); its options are {known}"
            ) from error

    def reset(self) -> VecEnvObs:
        self._check_open("reset")
        if self._pending_seed is not None:
            self.pool.close()
            self.pool = self._make_pool(self.num_envs, self._pending_seed)
            self._seed, self._pending_seed = self._pending_seed, None
        observations, info = self.pool.reset()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._observations(observations, info["env_id"])

    def _observations(self, observations: np.ndarray, env_ids: np.ndarray) -> np.ndarray:
        ordered = np.empty((self.num_envs, *observations.shape[1:]), self._observation_dtype)
        ordered[env_ids] = observations
        return ordered

    def step_async(self, actions: np.ndarray) -> None:
        # Checked here: EnvPool's C++ side answers a wrong shape with a failed CHECK and SIGABRT.
        self._check_open("step")
        actions = np.asarray(actions)
        expected = (self.num_envs, *(self.action_space.shape or ()))
        if actions.shape != expected:
            raise ValueError(f"actions must have shape {expected} (one row per env), got {actions.shape}")
        self.pool.send(actions, np.arange(self.num_envs, dtype=np.int32))

    def step_wait(self) -> VecEnvStepReturn:
        observations, rewards, terminated, truncated, info = self.pool.recv()
        env_ids = info["env_id"]
        obs = self._observations(observations, env_ids)
        reward = np.empty(self.num_envs, np.float32)
        reward[env_ids] = rewards
        done_term, done_trunc = np.empty(self.num_envs, bool), np.empty(self.num_envs, bool)
        done_term[env_ids], done_trunc[env_ids] = terminated, truncated
        dones = done_term | done_trunc
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if dones.any():
            ended = np.flatnonzero(dones)
            for i in ended:
                infos[i]["terminal_observation"] = obs[i].copy()
                # SB3's convention: a time limit that was not also a termination
                infos[i]["TimeLimit.truncated"] = bool(done_trunc[i] and not done_term[i])
            # Reset now (EnvPool would do it on the next step, ignoring that step's action).
            first_obs, reset_info = self.pool.reset(ended.astype(np.int32))
            obs[reset_info["env_id"]] = first_obs
        return obs, reward, dones, infos

    def close(self) -> None:
        if not self._closed:
            self.pool.close()
            self._closed = True

    def _check_open(self, what: str) -> None:
        if self._closed:
            raise RuntimeError(f"cannot {what} a closed EnvPoolVecEnv ({self.env_id})")

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """
        EnvPool seeds at construction, so the pool is rebuilt with ``seed`` at the next ``reset()``
        (SB3's semantics: seeds apply at the next reset). Env ``i`` gets ``seed + i``.
        """
        if seed is None:
            return [None] * self.num_envs
        self._pending_seed = int(seed)
        return [int(seed) + i for i in range(self.num_envs)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """Attributes of the pool (shared by every env): ``spec``, ``render_mode``, ``config``, ..."""
        if attr_name == "render_mode":
            value: Any = None
        elif attr_name == "spec":
            value = gym.spec(self.env_id) if self.env_id in gym.registry else self.pool.spec  # gymnasium's, with .id
        else:
            value = getattr(self.pool, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(f"EnvPool envs are C++ objects: cannot set {attr_name!r} on them")

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any) -> list:
        raise AttributeError(f"EnvPool envs are C++ objects: no per-env method {method_name!r}")

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None for _ in range(self.num_envs)]


def make_envpool_vec_env(
    env_id: str, n_envs: int, seed: int = 0, monitor: bool = True, monitor_file: str | None = None, **kwargs: Any
) -> VecEnv:
    """
    The EnvPool counterpart of ``make_vec_env``: an :class:`EnvPoolVecEnv` under ``VecMonitor``
    (episode returns and lengths for the ``rollout/`` logs).

    :param env_id: EnvPool task id
    :param n_envs: number of envs
    :param seed: seed of env 0 (env ``i`` gets ``seed + i``)
    :param monitor: wrap in ``VecMonitor``
    :param monitor_file: with ``monitor``, the ``VecMonitor``'s ``filename``: every episode is written to
        ``<monitor_file>.monitor.csv`` (``None``: no file)
    :param kwargs: further :class:`EnvPoolVecEnv` keyword arguments
    :return: the VecEnv
    """
    env: VecEnv = EnvPoolVecEnv(env_id, n_envs, seed=seed, **kwargs)
    return VecMonitor(env, filename=monitor_file) if monitor else env


def zoo_envpool_vec_env(
    env_id: str,
    n_envs: int,
    seed: int,
    observation_dtype: Any,
    options: dict[str, Any],
    monitor_dir: str | None,
    info_keywords: Sequence[str] = (),
) -> VecMonitor:
    """
    A zoo run's EnvPool envs, for both of its routes (GR2PO's ``envpool: true`` entry key and
    :func:`replace_with_envpool`): one pool of the task with the zoo's seed, options (``env_kwargs``)
    and gymnasium's observation dtype, under a ``VecMonitor`` that writes every episode to
    ``<monitor_dir>/envpool.monitor.csv`` (what the zoo's ``plot_train`` reads). EnvPool's worker
    threads follow torch's (the zoo's ``--num-threads``), so ``--num-threads 1`` keeps a run on one core,
    as two runs sharing a machine need.

    :param env_id: the task
    :param n_envs: number of envs
    :param seed: seed of env 0
    :param observation_dtype: gymnasium's observation dtype for the task
    :param options: the task's options, by EnvPool's names (an unknown one is refused by EnvPool)
    :param monitor_dir: the run's folder, or ``None`` for no monitor file
    :param info_keywords: the zoo's ``monitor_kwargs["info_keywords"]``: must be empty
    :raises ValueError: on ``info_keywords`` (EnvPool's infos carry none of the keys a ``Monitor`` could log)
    """
    if info_keywords:
        raise ValueError(
            f"monitor_kwargs info_keywords {tuple(info_keywords)} with EnvPool ({env_id}): EnvPool's step infos have none of "
            "these keys, so no episode could be logged; drop info_keywords or train on gymnasium's envs"
        )
    import torch as th

    kwargs = {"num_threads": min(th.get_num_threads(), n_envs), **options}
    filename = None
    if monitor_dir is not None:
        os.makedirs(monitor_dir, exist_ok=True)
        filename = os.path.join(monitor_dir, "envpool")
    venv = make_envpool_vec_env(env_id, n_envs, seed, monitor_file=filename, observation_dtype=observation_dtype, **kwargs)
    assert isinstance(venv, VecMonitor)
    return venv


def replace_with_envpool(venv: VecEnv) -> VecEnv:
    """
    RL Zoo route: as the ``vec_env_wrapper`` hyperparameter, swap the zoo's ``DummyVecEnv`` for an
    EnvPool one of the same task, size, seed, options and observation dtype::

        Hopper-v5:
          n_envs: 64
          vec_env_wrapper: sb3_gr2po.common.envpool_vec_env.replace_with_envpool

    The zoo builds its gymnasium envs first (a one-off cost), then this closes them. The task's
    options are those the zoo's ``env_kwargs`` gave gymnasium (what the env's spec holds beyond the
    registered ones, ``render_mode`` aside; EnvPool must know them by the same names). Each of the
    zoo's envs had a ``Monitor`` writing ``<rank>.monitor.csv`` in the run's folder: those files,
    still empty (no step taken, a header only), are removed, and the pool writes every episode to one
    ``envpool.monitor.csv`` there (:func:`zoo_envpool_vec_env`). The monitors of a ``SubprocVecEnv``,
    in other processes, are out of reach: a warning says so, their files stay, and the pool writes none.

    A time limit other than the registered one (``env_kwargs: {max_episode_steps: ...}``) is passed on
    as EnvPool's ``max_episode_steps``. A gymnasium wrapper of the entry's (``env_wrapper``) cannot wrap
    EnvPool's C++ envs: it is refused, named, rather than dropped. Envs made to render are returned as
    they are, since EnvPool does not render: the zoo makes its training envs with no ``render_mode`` and
    re-applies this wrapper in ``enjoy`` (``"human"``) and ``record_video`` (``"rgb_array"``), whose
    playback so runs on gymnasium's implementation of the task. (Outside the zoo, SB3's ``make_vec_env``
    of an env id gives ``"rgb_array"``: pass ``env_kwargs={"render_mode": None}`` to get the pool.)

    :param venv: the VecEnv the zoo made (``make_vec_env`` of gymnasium envs)
    :return: the pool under its ``VecMonitor``, with the same env id, ``num_envs``, seed, options and dtype
        (``venv`` itself for envs that render)
    :raises ValueError: on an env wrapped in anything but gymnasium's ``make`` wrappers and the ``Monitor``
    """
    spec = venv.get_attr("spec")[0]
    render_mode = venv.get_attr("render_mode")[0]
    if render_mode is not None:
        print(f"replace_with_envpool: {spec.id} with render_mode={render_mode!r}: kept on gymnasium (EnvPool does not render)")
        return venv
    _refuse_other_wrappers(venv, spec.id)
    registered_spec = gym.spec(spec.id)
    registered = registered_spec.kwargs
    options = {  # render_mode: make_vec_env's own (EnvPool does not render), not a task option
        key: value
        for key, value in spec.kwargs.items()
        if key != "render_mode" and (key not in registered or registered[key] != value)
    }
    if spec.max_episode_steps != registered_spec.max_episode_steps:  # gymnasium keeps it beside kwargs, not in them
        options["max_episode_steps"] = spec.max_episode_steps
    # make_vec_env stores the seeds for the first reset (VecEnv.seed); env 0's is the base seed.
    first_seed = getattr(venv, "_seeds", [None])[0]
    num_envs, dtype = venv.num_envs, venv.observation_space.dtype
    monitors = _monitors(venv)
    if not hasattr(venv, "envs"):
        warnings.warn(
            f"replace_with_envpool: the zoo's envs are a {type(venv).__name__}, whose Monitors live in other processes: "
            "the pool's episodes reach the logs but no monitor file (use the zoo's default --vec-env dummy)",
            stacklevel=2,
        )
    files = [monitor.results_writer.file_handler.name for monitor in monitors if monitor.results_writer is not None]
    info_keywords = monitors[0].info_keywords if monitors else ()
    fresh = all(monitor.get_total_steps() == 0 for monitor in monitors)
    venv.close()
    monitor_dir = None
    if files:
        monitor_dir = os.path.dirname(files[0])
        for path in files:
            with open(path) as file:
                header_only = sum(1 for _ in file) <= 2  # Monitor's JSON line and the column names
            if fresh and header_only:
                os.remove(path)
            else:  # a monitor that logged episodes (appending to an older file, or stepped before): kept
                warnings.warn(f"replace_with_envpool: {path} holds episodes; kept", stacklevel=2)
    seed = 0 if first_seed is None else int(first_seed)
    return zoo_envpool_vec_env(spec.id, num_envs, seed, dtype, options, monitor_dir, info_keywords)


#: the wrappers gymnasium's ``make`` puts around an env, and SB3's ``Monitor``: EnvPool has their behaviour. By
#: name: rl_zoo3, once imported, replaces gymnasium's TimeLimit with its own subclass, ``PatchedTimeLimit``
MAKE_WRAPPERS = frozenset({"Monitor", "TimeLimit", "PatchedTimeLimit", "OrderEnforcing", "PassiveEnvChecker"})


def _wrapper_names(venv: VecEnv) -> list[tuple[str, ...]]:
    """Per wrapper around env 0 (``make_vec_env`` wraps every env alike), outermost first: its class's names."""
    if hasattr(venv, "envs"):
        names, env = [], venv.envs[0]
        while isinstance(env, gym.Wrapper):
            names.append(tuple(cls.__name__ for cls in type(env).__mro__))  # a subclass of TimeLimit is one
            env = env.env
        return names
    # a SubprocVecEnv's envs live in other processes: gymnasium's str(), <Outer<Inner<...<Env<id>>>>, names them
    described = venv.env_method("__str__", indices=[0])[0]
    return [(name,) for name in re.findall(r"<(\w+)", described)[:-2]]  # the env's class and its id close the chain


def _refuse_other_wrappers(venv: VecEnv, env_id: str) -> None:
    """Refuse envs wrapped in anything else (the zoo's ``env_wrapper``): EnvPool would train without it."""
    for names in _wrapper_names(venv):
        if not MAKE_WRAPPERS & set(names):
            raise ValueError(
                f"replace_with_envpool: {env_id} is wrapped in {names[0]} (the entry's env_wrapper?): EnvPool's C++ "
                "envs cannot be wrapped by gymnasium wrappers, so it would train without it; drop env_wrapper or "
                "vec_env_wrapper"
            )


def _monitors(venv: VecEnv) -> list[Monitor]:
    """The ``Monitor`` of each env of a ``DummyVecEnv`` (under the zoo's wrappers); none for other VecEnvs."""
    found = []
    for env in getattr(venv, "envs", []):
        while isinstance(env, gym.Wrapper) and not isinstance(env, Monitor):
            env = env.env
        if isinstance(env, Monitor):
            found.append(env)
    return found
