"""
What an export starts from: a model file, the VecNormalize statistics it was trained under, or an
RL Zoo run folder holding both. Every failure is an :class:`ExportError` naming the file or folder.
"""

from __future__ import annotations

import pickle
import zipfile
from pathlib import Path
from types import ModuleType

from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecNormalize

from sb3_gr2po.common.checkpoints import BEST_MODEL, BEST_VECNORMALIZE, CHECKPOINT, checkpoint_vecnormalize
from sb3_gr2po.gr2po import GR2PO

#: A checkpoint written by the zoo's ``CheckpointCallback`` (``--save-freq``), ``N`` timesteps in.


class ExportError(RuntimeError):
    """A model, statistics file or run folder that cannot be exported as asked."""


def algorithm_class(name: str) -> type[BaseAlgorithm]:
    """
    :param name: ``gr2po``, or an on-policy SB3/sb3-contrib algorithm name (``ppo``, ``a2c``, ``trpo``)
    :return: its class
    :raises ExportError: for any other name
    """
    from stable_baselines3 import A2C, PPO

    classes: dict[str, type[BaseAlgorithm]] = {"gr2po": GR2PO, "ppo": PPO, "a2c": A2C}
    try:
        from sb3_contrib import TRPO

        classes["trpo"] = TRPO
    except ImportError:
        pass
    if name.lower() not in classes:
        raise ExportError(f"--algo must be one of {sorted(classes)} (an actor with a deterministic head), got {name!r}")
    return classes[name.lower()]


def load_model(path: str | Path, algo: str = "gr2po") -> BaseAlgorithm:
    """
    Load a saved model on the CPU.

    :param path: the model ``.zip``
    :param algo: its algorithm name (see :func:`algorithm_class`)
    :return: the model
    :raises ExportError: when the file is missing or not a readable model of that algorithm
    """
    path = Path(path)
    if not path.is_file():
        raise ExportError(f"model not found: {path}")
    try:
        return algorithm_class(algo).load(path, device="cpu")
    except (zipfile.BadZipFile, EOFError, KeyError, ValueError) as error:
        raise ExportError(f"{path} is not a readable {algo} model ({type(error).__name__}: {error})") from error


def load_vec_normalize(path: str | Path) -> VecNormalize:
    """
    Unpickle VecNormalize statistics without an env (only the statistics are needed).

    :param path: a ``vecnormalize.pkl`` written by ``VecNormalize.save``
    :return: the VecNormalize object (its ``venv`` is unset)
    :raises ExportError: when the file is missing, corrupt or not VecNormalize statistics
    """
    path = Path(path)
    if not path.is_file():
        raise ExportError(f"vecnormalize file not found: {path}")
    try:
        with path.open("rb") as handle:
            stats = pickle.load(handle)
    except Exception as error:
        raise ExportError(f"{path} is not a readable vecnormalize.pkl ({type(error).__name__}: {error})") from error
    if not isinstance(stats, VecNormalize):
        raise ExportError(f"{path} holds a {type(stats).__name__}, not VecNormalize statistics")
    return stats


def _zoo_utils() -> ModuleType:
    """``rl_zoo3.utils``, imported only when a zoo run is looked up (the zoo is an optional dependency)."""
    try:
        import rl_zoo3.utils
    except ImportError as error:
        raise ExportError(
            f'finding an RL Zoo run needs rl_zoo3 ({error}): pip install "sb3-gr2po[zoo]", '
            "or give the model .zip (and --vecnormalize) instead"
        ) from error
    return rl_zoo3.utils


def find_zoo_model(
    folder: str | Path,
    algo: str,
    env_id: str,
    exp_id: int = 0,
    load_best: bool = False,
    load_checkpoint: int | None = None,
    load_last_checkpoint: bool = False,
) -> Path:
    """
    The model file of an RL Zoo run, chosen as ``python -m rl_zoo3.enjoy`` chooses it (rl_zoo3's own
    ``get_latest_run_id`` and ``get_model_path``): ``{folder}/{algo}/{env}_{id}/{env}.zip``, or
    ``best_model.zip``, or a checkpoint ``rl_model_{N}_steps.zip``. ``env`` is the zoo's folder name
    for the env id (``/`` replaced by ``-``).

    :param folder: the zoo's log folder (``-f``)
    :param algo: algorithm name, e.g. ``gr2po``
    :param env_id: env id, e.g. ``Hopper-v5``
    :param exp_id: run id; 0 for the latest, -1 for a model directly in ``{folder}/{algo}`` (as the zoo)
    :param load_best: take ``best_model.zip`` (written by the zoo's evaluation callback)
    :param load_checkpoint: take the checkpoint saved after this many timesteps (``--save-freq``)
    :param load_last_checkpoint: take the checkpoint with the most timesteps
    :return: the model path
    :raises ExportError: when rl_zoo3 is not installed, more than one of ``load_best``,
        ``load_checkpoint`` and ``load_last_checkpoint`` is given, or no such run or model exists
    """
    if sum([load_best, load_checkpoint is not None, load_last_checkpoint]) > 1:
        raise ExportError("choose one of --load-best, --load-checkpoint and --load-last-checkpoint")
    utils = _zoo_utils()
    env_name = utils.EnvironmentName(env_id)
    algo_folder = Path(folder) / algo
    if exp_id == 0:
        exp_id = utils.get_latest_run_id(str(algo_folder), env_name)
        if exp_id == 0:
            raise ExportError(f"no run of {algo} on {env_id} under {algo_folder}")
    checkpoint = None if load_checkpoint is None else str(load_checkpoint)
    try:
        _, model_path, _ = utils.get_model_path(
            exp_id, str(folder), algo, env_name, load_best, checkpoint, load_last_checkpoint
        )
    except (AssertionError, ValueError) as error:  # the zoo's "folder was not found" / "No model found"
        raise ExportError(str(error)) from error
    return Path(model_path)


def vec_normalize_beside(model_path: str | Path) -> list[Path]:
    """
    VecNormalize statistics that a model file given on its own may have been trained under: a checkpoint's
    ``rl_model_vecnormalize_{N}_steps.pkl`` or a best model's ``best_model_vecnormalize.pkl``, RL Zoo's
    ``{env}/vecnormalize.pkl`` beside ``{env}.zip`` (and in the run folder of a ``best_model.zip``), the benchmark's
    ``final_vecnormalize.pkl``, or a plain ``vecnormalize.pkl``.

    :param model_path: a model file
    :return: those that exist
    """
    model_path = Path(model_path)
    folder = model_path.parent
    candidates = [
        checkpoint_vecnormalize(model_path),
        folder / model_path.stem / "vecnormalize.pkl",
        folder / "final_vecnormalize.pkl",
        folder / "vecnormalize.pkl",
        *sorted(folder.glob("*/vecnormalize.pkl")),
    ]
    found: list[Path] = []
    for candidate in candidates:
        if candidate is not None and candidate.is_file() and candidate not in found:
            found.append(candidate)
    return found


def zoo_vec_normalize_path(model_path: str | Path, env_id: str) -> Path | None:
    """
    The VecNormalize statistics that go with a model of an RL Zoo run: for a checkpoint
    ``rl_model_{N}_steps.zip``, the ``rl_model_vecnormalize_{N}_steps.pkl`` that ``CheckpointCallback``
    saved with it (GR2PO's zoo registration turns that on); for ``best_model.zip``, the
    ``best_model_vecnormalize.pkl`` saved with it at its evaluation (GR2PO's registration too); for the
    final model, the run's ``{env}/vecnormalize.pkl`` (which is also the last best's in a run that did not
    finish: the zoo writes it at each new best, then at the end).

    :param model_path: a model file of the run, as :func:`find_zoo_model` returns it
    :param env_id: env id, e.g. ``Hopper-v5``
    :return: the statistics file, or ``None`` when the run used no VecNormalize
    :raises ExportError: for a checkpoint, or the best model of a finished run, without statistics of its
        own in a run with statistics: those are the statistics of the end of the run, not of the model's
        step, so they are not taken silently (pass them explicitly to use them anyway)
    """
    model_path = Path(model_path)
    env_name = _zoo_utils().EnvironmentName(env_id)
    run_stats = model_path.parent / env_name / "vecnormalize.pkl"
    own_stats = checkpoint_vecnormalize(model_path)
    if own_stats is not None:
        return own_stats
    match = CHECKPOINT.match(model_path.name)
    finished = (model_path.parent / f"{env_name}.zip").is_file()  # the zoo then wrote the end's statistics last
    if match is not None and run_stats.is_file():
        raise ExportError(
            f"checkpoint {model_path} has no rl_model_vecnormalize_{match.group(1)}_steps.pkl beside it, and {run_stats} "
            f"holds the statistics of the end of the run, not of step {match.group(1)}: give --vecnormalize to use them anyway"
        )
    if model_path.name == BEST_MODEL and finished and run_stats.is_file():
        raise ExportError(
            f"{model_path} has no {BEST_VECNORMALIZE} beside it (a run made before GR2PO's zoo registration saved it), and "
            f"{run_stats} holds the statistics of the end of the run, not of its best evaluation: give --vecnormalize "
            "to use them anyway"
        )
    return run_stats if run_stats.is_file() else None  # a final model's, or an unfinished run's best's (its latest)


def find_zoo_run(
    folder: str | Path,
    algo: str,
    env_id: str,
    exp_id: int = 0,
    load_best: bool = False,
    load_checkpoint: int | None = None,
    load_last_checkpoint: bool = False,
) -> tuple[Path, Path | None]:
    """
    The model and statistics of an RL Zoo run: :func:`find_zoo_model` and :func:`zoo_vec_normalize_path`.

    :param folder: the zoo's log folder (``-f``)
    :param algo: algorithm name, e.g. ``gr2po``
    :param env_id: env id, e.g. ``Hopper-v5``
    :param exp_id: run id; 0 for the latest, -1 for a model directly in ``{folder}/{algo}`` (as the zoo)
    :param load_best: take ``best_model.zip`` (written by the zoo's evaluation callback)
    :param load_checkpoint: take the checkpoint saved after this many timesteps (``--save-freq``)
    :param load_last_checkpoint: take the checkpoint with the most timesteps
    :return: the model path and the statistics path (``None`` when the run used no VecNormalize)
    :raises ExportError: as :func:`find_zoo_model` and :func:`zoo_vec_normalize_path`
    """
    model_path = find_zoo_model(folder, algo, env_id, exp_id, load_best, load_checkpoint, load_last_checkpoint)
    return model_path, zoo_vec_normalize_path(model_path, env_id)
