"""
What registering GR2PO with RL Zoo means, step by step. Each step is idempotent and takes the zoo
module it changes, so the import hook (``startup``) can run it right after that module executes,
before any parser is built, and :func:`register_all` can run them all at once.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import importlib.resources
import inspect
import os
import re
import types
from pathlib import Path
from typing import Any

ALGO = "gr2po"

#: Heartbeat settings of RDB (PostgreSQL, SQLite, MySQL) Optuna storages of GR2PO studies: a worker
#: killed mid-trial stops beating, and the next worker to ask for a trial marks it FAIL and
#: re-enqueues its parameters once. Overridable (seconds) with SB3_GR2PO_HEARTBEAT_INTERVAL and
#: SB3_GR2PO_HEARTBEAT_GRACE.
HEARTBEAT_INTERVAL_S = 30
GRACE_PERIOD_S = 90
MAX_RETRY = 1
CHECKPOINT = re.compile(r"rl_model_(\d+)_steps\.zip$")


def default_config_path() -> Path:
    """
    The package's own ``gr2po.yml``: the repository's ``hyperparams/`` folder, shipped in the wheel
    as the data package ``zoo_plugins.hyperparams`` (and mapped to the source folder by an
    editable install, hence ``importlib.resources`` rather than a path next to this file).
    """
    return Path(str(importlib.resources.files("zoo_plugins.hyperparams") / "gr2po.yml"))


def register_algorithm(utils: types.ModuleType) -> None:
    """Add GR2PO to ``rl_zoo3.utils.ALGOS`` in place: every ``from rl_zoo3.utils import ALGOS`` sees it."""
    from sb3_gr2po import GR2PO

    utils.ALGOS.setdefault(ALGO, GR2PO)


def register_optuna(hyperparams_opt: types.ModuleType) -> None:
    """Add GR2PO's Optuna sampler and its trial-to-hyperparameters converter."""
    from zoo_plugins.hyperparams_opt import convert_gr2po_params, sample_gr2po_params

    hyperparams_opt.HYPERPARAMS_SAMPLER.setdefault(ALGO, sample_gr2po_params)
    hyperparams_opt.HYPERPARAMS_CONVERTER.setdefault(ALGO, convert_gr2po_params)


class _OptunaWithHeartbeat(types.ModuleType):
    """
    ``optuna`` as ``rl_zoo3.exp_manager`` sees it: the same module, except that ``create_study`` of a
    GR2PO study turns an RDB URL into an ``RDBStorage`` with heartbeat and retry of failed trials,
    and survives workers started at the same time on a fresh database (they race to create the
    schema and the study: the losers retry and load what the winner created).
    """

    def __init__(self, optuna: types.ModuleType):
        super().__init__(optuna.__name__, optuna.__doc__)
        self._optuna = optuna
        self.heartbeat = False  # switched on only while a GR2PO optimisation runs

    def __getattr__(self, name: str) -> Any:
        return getattr(self._optuna, name)

    def create_study(self, *args: Any, storage: Any = None, **kwargs: Any) -> Any:
        from sb3_gr2po.common import optuna_storage

        if not (self.heartbeat and isinstance(storage, str) and not storage.endswith(".log")):
            return self._optuna.create_study(*args, storage=storage, **kwargs)
        rdb = optuna_storage.rdb_storage(
            storage,
            heartbeat_interval=int(os.environ.get("SB3_GR2PO_HEARTBEAT_INTERVAL", HEARTBEAT_INTERVAL_S)),
            grace_period=int(os.environ.get("SB3_GR2PO_HEARTBEAT_GRACE", GRACE_PERIOD_S)),
            max_retry=MAX_RETRY,
        )
        return optuna_storage.create_study(*args, storage=rdb, **kwargs)


def checkpoint_vecnormalize(trained_agent: str) -> Path | None:
    """
    The VecNormalize statistics saved with a checkpoint ``.../rl_model_<N>_steps.zip`` by
    ``CheckpointCallback(save_vecnormalize=True)``: ``.../rl_model_vecnormalize_<N>_steps.pkl``.

    :param trained_agent: the zoo's ``-i`` argument
    :return: that file, when both match and it exists
    """
    match = CHECKPOINT.search(trained_agent)
    if match is None:
        return None
    stats = Path(trained_agent).with_name(f"rl_model_vecnormalize_{match.group(1)}_steps.pkl")
    return stats if stats.is_file() else None


def patch_experiment_manager(exp_manager: types.ModuleType) -> None:
    """
    GR2PO-only changes to ``ExperimentManager`` (other algorithms are untouched):

    - the default ``--conf-file`` is the package's ``gr2po.yml`` (the zoo would look in its own folder);
    - MuJoCo's warnings become Python warnings, shown once each (not a line per env in MUJOCO_LOG.TXT);
    - Optuna trials sample the group size: ``n_envs`` is drawn before the trial's envs are made;
    - Optuna studies on an RDB storage get heartbeats, so a killed worker's trial is failed and retried;
    - ``--save-freq`` checkpoints carry their VecNormalize statistics, ``-i rl_model_<N>_steps.zip``
      restores those statistics and continues the timestep count from ``N`` (the zoo would restart
      the count at 0 and look for statistics only where a *finished* run writes them).
    """
    manager = exp_manager.ExperimentManager
    if getattr(manager, "_gr2po_patched", False):
        return
    original_init, original_objective = manager.__init__, manager.objective
    original_optimization = manager.hyperparameters_optimization
    original_callbacks, original_normalize = manager.create_callbacks, manager._maybe_normalize
    original_learn = manager.learn
    optuna_view = _OptunaWithHeartbeat(exp_manager.optuna)
    exp_manager.optuna = optuna_view  # type: ignore[attr-defined]
    init_signature = inspect.signature(original_init)

    @functools.wraps(original_init)
    def __init__(self: Any, *args: Any, **kwargs: Any) -> None:
        original_init(self, *args, **kwargs)
        arguments = init_signature.bind(self, *args, **kwargs).arguments
        if arguments.get("algo") == ALGO and not arguments.get("config"):
            self.config = str(default_config_path())
        if arguments.get("algo") == ALGO:
            from sb3_gr2po.common.mujoco_warnings import route_mujoco_warnings

            route_mujoco_warnings()  # MuJoCo's deprecation warnings once each, not on every env made

    @functools.wraps(original_objective)
    def objective(self: Any, trial: Any) -> float:
        if self.algo != ALGO:
            return original_objective(self, trial)
        from zoo_plugins.hyperparams_opt import suggest_group_size

        configured = self.n_envs
        self.n_envs = suggest_group_size(trial)
        try:
            return original_objective(self, trial)
        finally:
            self.n_envs = configured

    @functools.wraps(original_optimization)
    def hyperparameters_optimization(self: Any) -> None:
        optuna_view.heartbeat = self.algo == ALGO
        try:
            original_optimization(self)
        finally:
            optuna_view.heartbeat = False

    @functools.wraps(original_callbacks)
    def create_callbacks(self: Any) -> None:
        original_callbacks(self)
        if self.algo == ALGO:
            for callback in self.callbacks:
                if isinstance(callback, exp_manager.CheckpointCallback):
                    callback.save_vecnormalize = True

    @functools.wraps(original_normalize)
    def _maybe_normalize(self: Any, env: Any, eval_env: bool) -> Any:
        stats = checkpoint_vecnormalize(self.trained_agent) if self.algo == ALGO else None
        if stats is None or not self.normalize:
            return original_normalize(self, env, eval_env)
        print(f"Loading the checkpoint's VecNormalize stats: {stats}")
        env = exp_manager.VecNormalize.load(str(stats), env)
        if eval_env:
            env.training = False
            env.norm_reward = False
        return env

    @functools.wraps(original_learn)
    def learn(self: Any, model: Any) -> None:
        if self.algo != ALGO or not self.continue_training:
            return original_learn(self, model)
        # The zoo's learn(), with the one change it corrects: `-i` continues the timestep count
        # (reset_num_timesteps=False). Nothing is set on the model: everything on it is saved with it
        # (an instance attribute holding a bound learn() made every checkpoint save fail).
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
                model.env.close()

    manager.__init__ = __init__
    manager.objective = objective
    manager.hyperparameters_optimization = hyperparameters_optimization
    manager.create_callbacks = create_callbacks
    manager._maybe_normalize = _maybe_normalize
    manager.learn = learn
    manager._gr2po_patched = True


def register_all() -> None:
    """Import the zoo modules and run every step on them (the hook's work, done explicitly)."""
    register_algorithm(importlib.import_module("rl_zoo3.utils"))
    register_optuna(importlib.import_module("rl_zoo3.hyperparams_opt"))
    patch_experiment_manager(importlib.import_module("rl_zoo3.exp_manager"))
