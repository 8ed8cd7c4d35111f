"""
GR2PO's RL Zoo experiment manager: rl_zoo3's ``ExperimentManager`` with ``super()`` overrides.

:mod:`zoo_plugins.registration` binds this class to the name ``rl_zoo3.exp_manager.ExperimentManager``
before ``rl_zoo3.train`` imports it, so ``python -m rl_zoo3.train`` builds one. Every override starts
with ``if self.algo != ALGO: return super()...``: other algorithms run exactly the zoo's code.

Two overrides are about GR2PO itself (its default ``--conf-file``, its MuJoCo warnings, Optuna
drawing its group size). The other three correct zoo behaviour that is not specific to GR2PO, each
small and on its own so that it could be proposed upstream:

- :meth:`GR2POExperimentManager.create_callbacks` and :meth:`GR2POExperimentManager._maybe_normalize`:
  checkpoints carry their VecNormalize statistics and ``-i rl_model_<N>_steps.zip`` restores them;
- :meth:`GR2POExperimentManager.learn`: ``-i`` continues the timestep count;
- :meth:`GR2POExperimentManager.hyperparameters_optimization`: RDB studies get heartbeats.

Written against rl_zoo3 2.9.2 (``tests/test_zoo.py`` runs every override through ``python -m rl_zoo3.train``);
if a zoo release renames a method this class overrides, :func:`check_zoo_interface` fails at registration.
"""

from __future__ import annotations

import contextlib
import importlib.resources
import os
import re
import warnings
from pathlib import Path
from typing import Any
from unittest import mock

import gymnasium as gym
import optuna
from rl_zoo3 import exp_manager as zoo_exp_manager
from rl_zoo3.exp_manager import ExperimentManager
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback, EvalCallback
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecFrameStack, VecMonitor, VecNormalize

from sb3_gr2po.common.checkpoints import BEST_VECNORMALIZE, checkpoint_vecnormalize
from zoo_plugins.hyperparams_opt import (
    GROUP_SIZES,
    MIN_ROLLOUT_LENGTH,
    MIN_UPDATES_PER_TRIAL,
    suggest_group_size,
    suggest_rollout_length,
)

ALGO = "gr2po"

#: Heartbeat settings of RDB (PostgreSQL, SQLite, MySQL) Optuna storages of GR2PO studies: a worker
#: killed mid-trial stops beating, and the next worker to ask for a trial marks it FAIL and
#: re-enqueues its parameters once. Overridable (seconds) with SB3_GR2PO_HEARTBEAT_INTERVAL and
#: SB3_GR2PO_HEARTBEAT_GRACE.
HEARTBEAT_INTERVAL_S = 30
GRACE_PERIOD_S = 90
MAX_RETRY = 1

#: the zoo methods this class overrides; their absence from a zoo release is an error at registration
OVERRIDDEN = (
    "__init__",
    "_preprocess_hyperparams",
    "create_envs",
    "objective",
    "hyperparameters_optimization",
    "create_callbacks",
    "_maybe_normalize",
    "learn",
)


def default_config_path() -> Path:
    """
    The package's own ``gr2po.yml``: the repository's ``hyperparams/`` folder, shipped in the wheel
    as the data package ``zoo_plugins.hyperparams`` (and mapped to the source folder by an
    editable install, hence ``importlib.resources`` rather than a path next to this file).
    """
    return Path(str(importlib.resources.files("zoo_plugins.hyperparams") / "gr2po.yml"))


def entry_comments(path: Path | None = None) -> dict[str, str]:
    """
    The comment right above each top-level entry of a zoo yml, its lines joined by spaces (what
    ``hyperparams/gr2po.yml`` says about how an entry was tuned and validated).

    :param path: the yml (default: :func:`default_config_path`)
    """
    found: dict[str, str] = {}
    block: list[str] = []
    for line in (path or default_config_path()).read_text().splitlines():
        if line.startswith("#"):
            block.append(line.lstrip("# ").rstrip())
            continue
        if re.match(r"^[\w.-]+:$", line):
            found[line[:-1]] = " ".join(block)
        block = []  # a comment belongs to the entry on the line right below it
    return found


def envpool_available(env_id: str) -> bool:
    """
    Whether EnvPool is installed and has ``env_id``; if not, say so in one line (the run goes on with
    the zoo's gymnasium envs).
    """
    try:
        import envpool
    except ImportError:
        print(f"envpool: true, but EnvPool is not installed (pip install 'sb3-gr2po[envpool]'): {env_id} uses gymnasium's")
        return False
    if env_id not in envpool.list_all_envs():
        print(f"envpool: true, but EnvPool has no {env_id}: it runs on gymnasium's envs")
        return False
    return True


def is_rdb_url(storage: str | None) -> bool:
    """Whether the zoo's ``--storage`` names an RDB (SQLAlchemy URL) rather than a journal ``.log`` file."""
    return isinstance(storage, str) and "://" in storage and not storage.endswith(".log")


def check_zoo_interface() -> None:
    """Fail loudly, at registration, when the installed zoo no longer has a method this class overrides."""
    missing = [name for name in OVERRIDDEN if not callable(getattr(ExperimentManager, name, None))]
    if missing:
        raise ImportError(
            f"rl_zoo3.exp_manager.ExperimentManager has no {missing}: this rl_zoo3 release is not supported by "
            "sb3-gr2po's zoo integration (written against rl_zoo3 2.9); set SB3_GR2PO_NO_ZOO_HOOK=1 to run the zoo without it"
        )


class GR2POExperimentManager(ExperimentManager):
    """
    rl_zoo3's ``ExperimentManager``, with GR2PO's defaults and three zoo corrections (see the module).
    Its arguments are the zoo's, unchanged.
    """

    def __init__(self, *args: Any, config: str | None = None, **kwargs: Any) -> None:
        super().__init__(*args, config=config, **kwargs)  # type: ignore[misc]  # the zoo passes config by keyword
        if self.algo != ALGO:
            return
        if not config:
            self.config = str(default_config_path())  # the zoo would look for rl_zoo3/hyperparams/gr2po.yml
        from sb3_gr2po.common.mujoco_warnings import route_mujoco_warnings

        route_mujoco_warnings()  # MuJoCo's deprecation warnings once each, not a line per env in MUJOCO_LOG.TXT

    def _preprocess_hyperparams(self, hyperparams: dict[str, Any]) -> Any:
        """
        GR2PO's own yml key ``envpool: true``: train on EnvPool's batched envs (see :meth:`create_envs`);
        ``policy_kwargs`` may name ``NormalizingFlattenExtractor`` (the actor's own observation normalisation).
        """
        wants = bool(hyperparams.pop("envpool", False))
        if wants and self.algo != ALGO:
            print(f"envpool: true is GR2PO's key; {self.algo} trains on gymnasium's envs (sb3_gr2po.common.envpool_vec_env"
                  ".replace_with_envpool in a --vec-env-wrapper puts any algorithm on EnvPool)")  # fmt: skip
        self.envpool = wants and self.algo == ALGO and envpool_available(self.env_name.gym_id)
        if self.algo == ALGO and isinstance(hyperparams.get("policy_kwargs"), str):
            # the zoo's eval of the string, with GR2PO's own extractor among the names it may use
            import rl_zoo3.exp_manager

            from sb3_gr2po.common.normalization import POLICY_KWARGS_NAMES

            hyperparams["policy_kwargs"] = eval(
                hyperparams["policy_kwargs"], {**vars(rl_zoo3.exp_manager), **POLICY_KWARGS_NAMES}
            )
        return super()._preprocess_hyperparams(hyperparams)

    def create_envs(self, n_envs: int, eval_env: bool = False, no_log: bool = False) -> VecEnv:
        """
        With ``envpool: true`` in the entry, the training envs (and Optuna's) are one EnvPool pool of the
        same task, with the zoo's ``env_kwargs``, seed and observation dtype, under a ``VecMonitor`` that
        writes the zoo's ``monitor.csv`` (so ``plot_train`` works); then the zoo's own wrappers. The
        evaluation envs stay gymnasium's (a separate implementation for the deterministic evaluation).
        """
        if not getattr(self, "envpool", False):
            return super().create_envs(n_envs, eval_env, no_log)
        if eval_env:
            return self._create_eval_envs_like_envpool(n_envs)
        from sb3_gr2po.common.envpool_vec_env import zoo_envpool_vec_env

        if self.env_wrapper is not None:
            raise ValueError(
                f"envpool: true and env_wrapper ({self.env_wrapper}) in the {self.env_name.gym_id} entry: EnvPool's C++ envs "
                "cannot be wrapped by gymnasium wrappers; drop one of the two"
            )
        if self.vec_env_class is not DummyVecEnv:
            name = self.vec_env_class.__name__
            print(f"--vec-env ({name}) does not apply to envpool: true: EnvPool steps its envs in its own threads")
        reference = gym.spec(self.env_name.gym_id).make(**self.env_kwargs)
        gymnasium_dtype = reference.observation_space.dtype
        reference.close()
        info_keywords = tuple(self.monitor_kwargs.get("info_keywords", ()))  # Monitor's other options do not apply
        env: VecEnv = zoo_envpool_vec_env(self.env_name.gym_id, n_envs, self.seed or 0, gymnasium_dtype, self.env_kwargs,
                                          None if no_log else self.save_path, info_keywords)  # fmt: skip
        if self.vec_env_wrapper is not None:
            env = self.vec_env_wrapper(env)
        env = self._maybe_normalize(env, eval_env)
        if self.frame_stack is not None:
            env = VecFrameStack(env, self.frame_stack)
        return env

    def _create_eval_envs_like_envpool(self, n_envs: int) -> VecEnv:
        """
        The zoo's gymnasium evaluation envs with a ``VecMonitor`` where the training envs have theirs:
        SB3's ``sync_envs_normalization`` walks both wrapper chains level by level.
        """
        user_wrapper = self.vec_env_wrapper

        def like_training(venv: VecEnv) -> VecEnv:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # the gymnasium envs also have their Monitor
                venv = VecMonitor(venv)
            return user_wrapper(venv) if user_wrapper is not None else venv

        self.vec_env_wrapper = like_training
        try:
            return super().create_envs(n_envs, eval_env=True)
        finally:
            self.vec_env_wrapper = user_wrapper

    def objective(self, trial: optuna.Trial) -> float:
        """
        Optuna draws GR2PO's group size ``n_envs`` before the trial's envs are made (the zoo keeps the
        yml's). A trial whose rollout leaves fewer than ``MIN_UPDATES_PER_TRIAL`` updates in the budget
        (``-n``) is pruned before it trains.
        """
        if self.algo != ALGO:
            return super().objective(trial)
        rollout = suggest_group_size(trial) * suggest_rollout_length(trial)
        min_updates = self._min_updates_per_trial()
        if rollout * min_updates > self.n_timesteps:
            raise optuna.TrialPruned(
                f"its rollout of {rollout:,} transitions leaves fewer than {min_updates} updates in {self.n_timesteps:,}"
            )
        configured = self.n_envs
        self.n_envs = suggest_group_size(trial)
        try:
            return super().objective(trial)
        finally:
            self.n_envs = configured

    @staticmethod
    def _min_updates_per_trial() -> int:
        return int(os.environ.get("SB3_GR2PO_MIN_UPDATES_PER_TRIAL", MIN_UPDATES_PER_TRIAL))

    def hyperparameters_optimization(self) -> None:
        """
        Zoo correction: the zoo hands its ``--storage`` URL to ``optuna.create_study``, which makes an
        ``RDBStorage`` without heartbeats, so the trial of a killed worker stays RUNNING for ever (and
        counts against ``--max-total-trials``). Give the study a storage with heartbeats and retry of
        stale trials, and survive workers started together on a fresh database (they race to create
        the schema and the study). The zoo offers no way in but the ``create_study`` call itself: it is
        replaced, for this method's duration only, as the zoo's module sees it.
        """
        if self.algo == ALGO and self.n_jobs != 1:  # -1: Optuna runs one thread per CPU
            # objective() sets the trial's group size on the shared self.n_envs, which the zoo reads again later
            # in the trial (its evaluation and pruning frequency): threads would read each other's
            raise ValueError(
                f"--n-jobs {self.n_jobs}: GR2PO's trials draw their group size n_envs, which Optuna's threads would "
                "share; run several worker processes on one --storage instead (each with --n-jobs 1)"
            )
        smallest, min_updates = min(GROUP_SIZES) * MIN_ROLLOUT_LENGTH, self._min_updates_per_trial()
        if self.algo == ALGO and smallest * min_updates > self.n_timesteps:  # every trial pruned: the zoo then fails
            raise ValueError(
                f"-n {self.n_timesteps}: even the smallest rollout Optuna draws ({min(GROUP_SIZES)} envs x "
                f"{MIN_ROLLOUT_LENGTH} steps) leaves fewer than {min_updates} updates, so every trial would be pruned; "
                f"give -n {smallest * min_updates} or more (or set SB3_GR2PO_MIN_UPDATES_PER_TRIAL=0)"
            )
        if self.algo != ALGO or not is_rdb_url(self.storage):
            return super().hyperparameters_optimization()
        from sb3_gr2po.common import optuna_storage

        assert self.storage is not None
        storage = optuna_storage.rdb_storage(
            self.storage,
            heartbeat_interval=int(os.environ.get("SB3_GR2PO_HEARTBEAT_INTERVAL", HEARTBEAT_INTERVAL_S)),
            grace_period=int(os.environ.get("SB3_GR2PO_HEARTBEAT_GRACE", GRACE_PERIOD_S)),
            max_retry=MAX_RETRY,
        )

        zoo_create_study = zoo_exp_manager.optuna.create_study

        def create_study(*args: Any, **kwargs: Any) -> optuna.Study:
            kwargs["storage"] = storage  # the zoo passes its URL string
            study = optuna_storage.retry_creation(lambda: zoo_create_study(*args, **kwargs))
            # The zoo counts RUNNING trials against --max-total-trials *before* optimize() would fail
            # the stale ones: a trial killed with its worker would count for ever, and a study resumed
            # after it would stop one trial short. Fail (and re-enqueue) them now.
            optuna.storages.fail_stale_trials(study)
            return study

        with mock.patch.object(zoo_exp_manager.optuna, "create_study", create_study):
            super().hyperparameters_optimization()

    def create_callbacks(self) -> None:
        """
        Zoo correction: ``--save-freq`` checkpoints also save the VecNormalize statistics they need, and
        so does each new ``best_model.zip`` (``best_model_vecnormalize.pkl`` beside it: the zoo's own
        ``vecnormalize.pkl`` of the best is overwritten by the end's when the run finishes).
        """
        super().create_callbacks()
        if self.algo != ALGO:
            return
        for callback in self.callbacks:
            if isinstance(callback, CheckpointCallback):
                callback.save_vecnormalize = True
            if isinstance(callback, EvalCallback) and callback.best_model_save_path is not None:
                savers: list[BaseCallback] = [SaveVecNormalizeWith(callback.best_model_save_path, BEST_VECNORMALIZE)]
                if callback.callback_on_new_best is not None:
                    savers.insert(0, callback.callback_on_new_best)
                callback.callback_on_new_best = CallbackList(savers)
                callback.callback_on_new_best.parent = callback

    def _maybe_normalize(self, env: VecEnv, eval_env: bool) -> VecEnv:
        """
        Zoo correction: ``-i .../rl_model_<N>_steps.zip`` restores that checkpoint's VecNormalize
        statistics (the zoo looks for them only where a finished run writes them, and would start
        from fresh ones).
        """
        stats = checkpoint_vecnormalize(self.trained_agent) if self.algo == ALGO else None
        if stats is None or not self.normalize:
            return super()._maybe_normalize(env, eval_env)
        print(f"Loading the checkpoint's VecNormalize stats: {stats}")
        normalized = VecNormalize.load(str(stats), env)
        if eval_env:
            normalized.training = False
            normalized.norm_reward = False
        return normalized

    def learn(self, model: BaseAlgorithm) -> None:
        """
        Zoo correction: ``-i`` continues the timestep count (``reset_num_timesteps=False``) instead of
        restarting it at 0, so schedules, checkpoint names and logs go on from the checkpoint. The
        zoo's ``learn`` has no way to pass that argument: this is its body (rl_zoo3 2.9.2) with it.
        Nothing is set on the model (everything on it is saved with it).
        """
        if self.algo != ALGO or not self.continue_training:
            return super().learn(model)
        kwargs: dict[str, Any] = {"reset_num_timesteps": False}
        if self.log_interval > -1:
            kwargs["log_interval"] = self.log_interval
        elif self.log_interval < -1:
            kwargs["log_interval"] = None
        if len(self.callbacks) > 0:
            kwargs["callback"] = self.callbacks
        try:
            model.learn(self.n_timesteps, **kwargs)
        except KeyboardInterrupt:
            pass  # as the zoo: an interrupted run is still saved
        finally:
            if len(self.callbacks) > 0:
                self.callbacks[0].on_training_end()
            with contextlib.suppress(EOFError):
                assert model.env is not None
                model.env.close()


class SaveVecNormalizeWith(BaseCallback):
    """
    Save the model's VecNormalize statistics as ``folder/name`` whenever called (as an
    ``EvalCallback``'s ``callback_on_new_best``: beside ``best_model.zip``).

    :param folder: where the model it goes with is saved
    :param name: the statistics' file name
    """

    def __init__(self, folder: str, name: str):
        super().__init__()
        self.path = os.path.join(folder, name)

    def _on_step(self) -> bool:
        vec_normalize = self.model.get_vec_normalize_env()
        if vec_normalize is not None:
            os.makedirs(os.path.dirname(self.path), exist_ok=True)
            vec_normalize.save(self.path)
        return True


def _bind_if_deferred() -> None:
    """The import hook ran while this module was importing the zoo: bind the class now that it exists."""
    from zoo_plugins import registration

    if registration.deferred:
        registration.register_experiment_manager(zoo_exp_manager)


_bind_if_deferred()
