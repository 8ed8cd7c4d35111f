"""
One benchmark run: build the sampler and the model from a resolved configuration, train with
periodic deterministic evaluation and atomic checkpoints, resume from the last checkpoint, and
return the run's CSV row.

Training seconds, and the training process's CPU seconds beside them (``cpu_s`` in the curves: all of
its threads, child processes not counted, evaluations and checkpoints left out as from the wall clock), so
that a run of one thread that shared its core, or was paused, shows it: the two grow alike while such a run
has its core to itself.

Evaluation protocol (every algorithm alike): gymnasium's own env (not the training sampler), 5
envs, ``eval_episodes`` episodes, deterministic actions, under the training run's VecNormalize
statistics copied and frozen (``training=False``, rewards not normalised). ``train_return`` is the
mean of the last 100 completed training episodes (the paper's training return).
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import subprocess
import time
from itertools import groupby
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.utils import safe_mean
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from sb3_gr2po.benchmark.configs import Run, Suite, algorithm_class, config_hash, parse_policy_kwargs, resolve_config
from sb3_gr2po.benchmark.results import CURVE_FIELDS, write_atomic
from sb3_gr2po.common.files import sync_directory

EVAL_ENVS = 5
EVAL_SEED_OFFSET = 10_000
SCHEDULES = ("learning_rate", "clip_range", "clip_range_vf")  # the zoo writes these as "lin_<value>"
FINAL_MODEL = "final.zip"  # a finished run's model, in its run folder
FINAL_STATISTICS = "final_vecnormalize.pkl"  # its VecNormalize statistics, where the run had them
CHECKPOINT_MODEL = "model.zip"  # a checkpoint folder's model
CHECKPOINT_STATISTICS = "vecnormalize.pkl"  # a checkpoint folder's VecNormalize statistics (an older runner's: loose)
OLDER_CHECKPOINT_MODEL = "checkpoint.zip"  # an older runner's model, loose in the run folder


#: an older runner's checkpoint, as loose files in the run folder itself
OLDER_LOOSE_FILES = (OLDER_CHECKPOINT_MODEL, CHECKPOINT_STATISTICS, "replay_buffer.pkl")


def checkpoint_folder(run_dir: Path, state: dict[str, Any]) -> Path:
    """The folder a run's ``state.json`` names (``.``: an older runner's files in the run folder itself)."""
    return run_dir / state.get("folder", ".")


def checkpointed_model(run_dir: Path, state: dict[str, Any]) -> Path:
    """
    :param run_dir: a run's folder
    :param state: its ``state.json``
    :return: the model file the state names: its checkpoint folder's ``model.zip``, or an older runner's
        ``checkpoint.zip`` in the run folder itself (a state without ``folder``); it may not exist
    """
    return checkpoint_folder(run_dir, state) / (CHECKPOINT_MODEL if "folder" in state else OLDER_CHECKPOINT_MODEL)


def saved_model(run_dir: Path) -> Path:
    """
    :param run_dir: a run's folder in the runner's work directory
    :return: its last checkpoint's model (a run in flight) or its final model (a finished run)
    :raises FileNotFoundError: when the folder holds neither
    """
    state = run_dir / "state.json"
    if state.exists():
        model = checkpointed_model(run_dir, json.loads(state.read_text()))
        if model.exists():
            return model
    if (run_dir / FINAL_MODEL).exists():
        return run_dir / FINAL_MODEL
    raise FileNotFoundError(f"{run_dir} holds no checkpoint named by a state.json and no {FINAL_MODEL}")


def saved_statistics(model_path: Path) -> Path | None:
    """The VecNormalize statistics saved with a model of :func:`saved_model` (a checkpoint's, or a finished run's
    :data:`FINAL_STATISTICS`), ``None`` where there are none (a run without VecNormalize)."""
    path = model_path.with_name(FINAL_STATISTICS if model_path.name == FINAL_MODEL else CHECKPOINT_STATISTICS)
    return path if path.exists() else None


def make_train_env(resolved: dict[str, Any], env_id: str, seed: int, threads: int) -> VecEnv:
    """The training VecEnv (under VecMonitor/Monitor for episode statistics), not yet normalised."""
    if resolved["sampler"] == "envpool":
        from sb3_gr2po.common.envpool_vec_env import make_envpool_vec_env

        return make_envpool_vec_env(env_id, resolved["n_envs"], seed=seed, num_threads=threads)
    return make_vec_env(env_id, n_envs=resolved["n_envs"], seed=seed)


class MissingCheckpointError(RuntimeError):
    """A run's ``state.json`` names a checkpoint that is not there (e.g. a commit that left it out)."""


def make_eval_env(env_id: str, seed: int, train_env: VecEnv) -> VecEnv:
    """gymnasium's env under the training statistics, frozen (a copy, refreshed before each evaluation)."""
    env = make_vec_env(env_id, n_envs=EVAL_ENVS, seed=seed + EVAL_SEED_OFFSET)
    if isinstance(train_env, VecNormalize):
        env = VecNormalize(env, training=False, norm_obs=train_env.norm_obs, norm_reward=False, clip_obs=train_env.clip_obs)
        env.obs_rms = train_env.obs_rms.copy()
    return env


def build_model(resolved: dict[str, Any], env: VecEnv, seed: int) -> BaseAlgorithm:
    """A fresh model of the resolved configuration (schedules written as the zoo's ``lin_<value>``)."""
    hyperparams = dict(resolved["hyperparams"])
    hyperparams["policy_kwargs"] = parse_policy_kwargs(hyperparams.get("policy_kwargs"))
    schedules = {key: hyperparams[key] for key in SCHEDULES if isinstance(hyperparams.get(key), str)}
    if schedules:  # the zoo's own conversion of "lin_3e-4" strings (it refuses None, so strings only)
        from rl_zoo3.exp_manager import ExperimentManager

        hyperparams.update(ExperimentManager._preprocess_schedules(schedules))
    cls = algorithm_class(resolved["algo"])
    return cls(resolved["policy"], env, seed=seed, device="cpu", verbose=0, **hyperparams)


def initial_model(resolved: dict[str, Any], env_id: str, seed: int, threads: int) -> BaseAlgorithm:
    """A run's untrained model, on its training env (fresh VecNormalize statistics where the configuration has them),
    as a run that starts from nothing builds it: the policy of its curve's first evaluation."""
    env = make_train_env(resolved, env_id, seed, threads)
    if resolved["normalize"] is not None:
        env = VecNormalize(env, **resolved["normalize"])
    return build_model(resolved, env, seed)


class _UniformPolicy:
    """``predict`` of uniformly random actions, for :func:`evaluate_policy`."""

    def __init__(self, env: VecEnv, seed: int):
        self.action_space = env.action_space
        self.action_space.seed(seed)
        self.num_envs = env.num_envs

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = False) -> Any:
        return np.stack([self.action_space.sample() for _ in range(self.num_envs)]), None


def _next_multiple(clock: float, every: float) -> float:
    """The first multiple of ``every`` after ``clock``: when a periodic task is next due."""
    return (clock // every + 1) * every


class BenchmarkCallback(BaseCallback):
    """
    Every ``eval_every`` transitions: evaluate and append a learning-curve row; every
    ``checkpoint_every``: checkpoint (each on its own schedule, in seconds for a wall-clock suite);
    every few seconds: write the progress file the runner's display reads. Training wall time
    excludes evaluation and checkpointing.

    Checkpoints are taken between rollouts (when the next one starts, and at the end of training), never
    inside one: an on-policy model saved mid-rollout has counted transitions it has not trained on,
    which a resumed run would never collect again. Resumed from such a checkpoint, a GR2PO run with
    N = 512 (a rollout of 524,288) reached "3,521,536 transitions" with the 6 updates of 3,145,728.
    """

    def __init__(self, trainer: RunTrainer):
        super().__init__()
        self.trainer = trainer
        self._last_progress = 0.0

    def _is_the_last_step(self) -> bool:
        """
        Whether this step is the run's last of a step budget: its update is still to come, so the evaluation due
        here is made at the training's end, of the policy the run ends with. An on-policy run's budget inside its
        last rollout is evaluated where it falls, as always (the run then ends with an evaluation of its own).
        """
        if self.trainer.wall_clock_s is not None or self.num_timesteps < self.trainer.run.budget:
            return False
        if not isinstance(self.model, OnPolicyAlgorithm):  # off-policy: its gradient steps follow every step's
            return True
        # the rollout's last step, by the collecting loop's own counters (SB3's collect_rollouts and GR2PO's
        # _run_steps both name them so): a first rollout longer by a lookahead or an older runner's resume mid-rollout
        # leaves the rollouts off any grid of multiples
        return self.locals.get("n_steps") == self.locals.get("n_rollout_steps", 0) - 1

    def _on_rollout_start(self) -> None:
        self.trainer.periodic_work(self.model.num_timesteps, checkpoint_only=True)

    def _on_training_end(self) -> None:
        # a step budget's last evaluation, after the last update (see _on_step), then the checkpoint that holds it
        self.trainer.periodic_work(self.model.num_timesteps, checkpoint_only=self.trainer.wall_clock_s is not None)

    def _on_step(self) -> bool:
        trainer = self.trainer
        if not self._is_the_last_step():
            trainer.periodic_work(self.num_timesteps, evaluation_only=True)
        if trainer.wall_clock_s is not None and trainer.wall_s() >= trainer.wall_clock_s:
            return False  # a wall-clock suite ends in seconds
        now = time.monotonic()
        if now - self._last_progress > 2.0:
            self._last_progress = now
            trainer.write_progress(self.num_timesteps)
        return True


class RunTrainer:
    """
    Trains one run in ``run_dir`` (checkpoint, VecNormalize statistics, curve and state live there).

    :param suite: the run's suite (evaluation and checkpoint schedule)
    :param run: the run
    :param run_dir: the run's working folder
    :param threads: torch threads and EnvPool threads of this run
    """

    def __init__(self, suite: Suite, run: Run, run_dir: Path, threads: int = 1):
        self.suite, self.run, self.run_dir, self.threads = suite, run, run_dir, threads
        self.resolved = resolve_config(run.algo, run.config, run.env, suite.source)
        self.config_hash = config_hash(self.resolved)
        self.wall_clock_s = suite.wall_clock_s
        # The evaluation and checkpoint schedules count transitions, or training seconds in a wall-clock suite.
        if self.wall_clock_s is None:
            self.eval_every: float = max(1, run.budget // suite.evaluations)
            self.checkpoint_every: float = max(1, run.budget // suite.checkpoints)
        else:
            self.eval_every = self.wall_clock_s / suite.evaluations
            self.checkpoint_every = self.wall_clock_s / suite.checkpoints
        self.next_eval, self.next_checkpoint = self.eval_every, self.checkpoint_every
        self.curve: list[dict[str, Any]] = []
        self.attempts: list[dict[str, str]] = []  # the earlier attempts' git_sha and versions (a resumed run)
        self.wall_before = 0.0  # training seconds of earlier, interrupted attempts
        self.excluded = 0.0  # seconds spent evaluating/checkpointing in this attempt
        self.started = time.monotonic()
        # the same for the process's CPU seconds; None: an earlier attempt's were not recorded (an older runner)
        self.cpu_before: float | None = 0.0
        self.cpu_excluded = 0.0
        self.cpu_started = time.process_time()
        self.model: BaseAlgorithm | None = None
        self.eval_env: VecEnv | None = None

    # -- files ---------------------------------------------------------------------------------
    @property
    def state_path(self) -> Path:
        return self.run_dir / "state.json"

    def wall_s(self) -> float:
        return self.wall_before + (time.monotonic() - self.started) - self.excluded

    def cpu_s(self) -> float | None:
        """The training process's CPU seconds over all attempts (all threads; evaluation, checkpoints left out)."""
        if self.cpu_before is None:
            return None
        return self.cpu_before + (time.process_time() - self.cpu_started) - self.cpu_excluded

    def write_progress(self, timesteps: int) -> None:
        text = json.dumps({"timesteps": int(timesteps), "budget": self.run.budget, "wall_s": self.wall_s()})
        write_atomic(self.run_dir / "progress.json", text.encode())

    def _load_state(self) -> dict[str, Any] | None:
        if not self.state_path.exists():
            return None
        state = json.loads(self.state_path.read_text())
        if state.get("config_hash") != self.config_hash:  # another configuration: its checkpoint is not this run's
            self._set_aside(state)
            return None
        model = checkpointed_model(self.run_dir, state)
        if not model.exists():  # never start over silently: the transitions trained so far would be lost
            raise MissingCheckpointError(
                f"{self.state_path} names the checkpoint {model.relative_to(self.run_dir)} ({state.get('timesteps')} "
                "transitions), which is missing: restore it (e.g. `git checkout -- <run dir>` or `git add` it where it "
                "was left uncommitted), or delete state.json to start the run over"
            )
        state["model"] = str(model)
        return state

    def _set_aside(self, state: dict[str, Any]) -> None:
        """
        A checkpoint of another configuration (a suite, a default or a package version changed since it was made)
        is not this run's, so the run starts over; it is moved, not deleted (the next checkpoint would remove it):
        hours of training, to resume by moving it back once the configuration is restored.
        """
        name = f"superseded-{state.get('config_hash')}"
        aside, number = self.run_dir / name, 1
        while aside.exists():  # set aside before, under the same configuration
            number += 1
            aside = self.run_dir / f"{name}-{number}"
        aside.mkdir()
        folder = checkpoint_folder(self.run_dir, state)
        for path in [folder] if folder != self.run_dir else [self.run_dir / file for file in OLDER_LOOSE_FILES]:
            if path.exists():
                path.rename(aside / path.name)
        self.state_path.rename(aside / self.state_path.name)
        print(
            f"{self.run.run_id}: its checkpoint at {state.get('timesteps')} transitions was made under config "
            f"{state.get('config_hash')}, not today's {self.config_hash}: starting over; the checkpoint is kept in "
            f"{aside} (move its contents back, with that configuration restored, to resume it)",
            flush=True,
        )

    # -- training ------------------------------------------------------------------------------
    def train(self) -> dict[str, Any]:
        """Train (or resume) to the budget; return the finished run's CSV row."""
        th.set_num_threads(self.threads)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        run, resolved = self.run, self.resolved
        if run.algo == "random":
            return self._random_row()

        state = self._load_state()
        if state is None:
            model = initial_model(resolved, run.env, run.seed, self.threads)
        else:
            # A resumed attempt gets fresh env seeds: replaying the first attempt's episodes would bias it.
            env_seed = run.seed + int(state["timesteps"])
            env = make_train_env(resolved, run.env, env_seed, self.threads)
            cls = algorithm_class(run.algo)
            folder = checkpoint_folder(self.run_dir, state)
            if resolved["normalize"] is not None:
                env = VecNormalize.load(str(folder / CHECKPOINT_STATISTICS), env)
            model = cls.load(state["model"], env=env, device="cpu")
            # load() reseeds everything with the run's seed (SB3's _setup_model): the env's next reset, numpy,
            # torch and GR2PO's action noise would replay the first attempt's opening episodes and noise
            model.set_random_seed(env_seed)
            if hasattr(model, "load_replay_buffer"):
                if not (folder / "replay_buffer.pkl").exists():  # resumed on an empty buffer, it would learn from nothing
                    raise RuntimeError(
                        f"{folder}: the checkpoint has no replay_buffer.pkl, which an off-policy run needs to resume; "
                        f"remove {self.run_dir} to start the run again"
                    )
                model.load_replay_buffer(folder / "replay_buffer.pkl")
            if model.num_timesteps != state["timesteps"]:  # an older runner's files, caught mid-checkpoint
                raise RuntimeError(
                    f"{folder}: the model ({model.num_timesteps}) and the state ({state['timesteps']}) disagree"
                )
            self.curve = state["curve"]
            # the code and versions of the earlier attempts ("unknown": an older runner's state did not keep them)
            self.attempts = state.get("attempts") or [{"git_sha": "unknown", "versions": "unknown"}]
            self.wall_before = float(state["wall_s"])
            self.cpu_before = None if state.get("cpu_s") is None else float(state["cpu_s"])
            resumed_at = model.num_timesteps if self.wall_clock_s is None else self.wall_before
            # Evaluations resume from the last one, not from the checkpoint: in a wall-clock suite one falls due while
            # an update runs, and the checkpoint at the next rollout's start is taken before it is made.
            last = self.curve[-1]["timesteps" if self.wall_clock_s is None else "wall_s"] if self.curve else resumed_at
            self.next_eval = _next_multiple(float(last), self.eval_every)
            self.next_checkpoint = _next_multiple(resumed_at, self.checkpoint_every)
            print(f"resuming {run.run_id} from its checkpoint at {model.num_timesteps} transitions", flush=True)
        self.model = model
        self.eval_env = make_eval_env(run.env, run.seed, model.get_env())  # type: ignore[arg-type]
        self.started, self.excluded = time.monotonic(), 0.0
        self.cpu_started, self.cpu_excluded = time.process_time(), 0.0
        if state is None:  # the untrained policy: the curves start at 0
            self.periodic_work(0, evaluate=True)

        remaining = run.budget - model.num_timesteps
        if self.wall_clock_s is not None and self.wall_before >= self.wall_clock_s:
            remaining = 0  # its time was up when the last attempt stopped
        if remaining > 0:
            model.learn(remaining, callback=BenchmarkCallback(self), reset_num_timesteps=state is None)
        wall_s, cpu_s = self.wall_s(), self.cpu_s()
        if not self.curve or self.curve[-1]["timesteps"] != model.num_timesteps:
            self._append_curve(model.num_timesteps, wall_s, cpu_s, self._evaluate(self.suite.eval_episodes))
        last = self.curve[-1]
        final = (float(last["eval_return"]), float(last["eval_std"]))
        return self._row(self._train_return(), final, wall_s, model.num_timesteps)

    def _train_return(self) -> float:
        assert self.model is not None
        buffer: Any = self.model.ep_info_buffer or []
        return float(safe_mean([info["r"] for info in buffer])) if len(buffer) > 0 else float("nan")

    def _evaluate(self, episodes: int) -> tuple[float, float]:
        assert self.model is not None and self.eval_env is not None
        train_env = self.model.get_env()
        if isinstance(train_env, VecNormalize) and isinstance(self.eval_env, VecNormalize):
            self.eval_env.obs_rms = train_env.obs_rms.copy()  # frozen: training=False never updates it
        mean, std = evaluate_policy(self.model, self.eval_env, n_eval_episodes=episodes, deterministic=True)
        return float(mean), float(std)  # type: ignore[arg-type]

    def _append_curve(self, timesteps: int, wall_s: float, cpu_s: float | None, evaluation: tuple[float, float]) -> None:
        assert self.model is not None
        std = action_std(self.model)
        row = {
            "timesteps": int(timesteps),
            "wall_s": round(wall_s, 2),
            "train_return": self._train_return(),
            "eval_return": evaluation[0],
            "eval_std": evaluation[1],
            "action_std": None if std is None else round(sum(std) / len(std), 5),  # an empty field
            # GR2PO's last update before this point: its optimizer steps (fewer than n_epochs x minibatches when the
            # KL stop ended it); empty for other algorithms and before the first update
            "gradient_steps": getattr(self.model, "last_update_gradient_steps", None),
            "cpu_s": None if cpu_s is None else round(cpu_s, 2),
        }
        assert set(row) == set(CURVE_FIELDS)
        self.curve.append(row)

    def _clock(self, timesteps: int) -> float:
        """Where the run is on its schedules' clock: transitions, or training seconds (wall-clock suite)."""
        return timesteps if self.wall_clock_s is None else self.wall_s()

    def periodic_work(
        self, timesteps: int, evaluate: bool = False, evaluation_only: bool = False, checkpoint_only: bool = False
    ) -> None:
        """
        The callback's periodic work: a curve point when an evaluation is due (or ``evaluate``), then a
        checkpoint when one is due, so that a checkpoint holds the curve up to its own point. The two
        schedules are independent: a suite may checkpoint more often than it evaluates (a long run,
        whose kill should lose little) or less.

        :param evaluation_only: only the evaluation (after a step, which may be inside a rollout)
        :param checkpoint_only: only the checkpoint (between rollouts: :class:`BenchmarkCallback`)
        """
        clock = self._clock(timesteps)
        evaluate = not checkpoint_only and (evaluate or clock >= self.next_eval)
        checkpoint = not evaluation_only and clock >= self.next_checkpoint
        if not (evaluate or checkpoint):
            return
        start, cpu_start = time.monotonic(), time.process_time()
        wall_s, cpu_s = self.wall_s(), self.cpu_s()  # read before the work they leave out
        if evaluate:
            self._append_curve(timesteps, wall_s, cpu_s, self._evaluate(self.suite.eval_episodes))
            self.next_eval = _next_multiple(clock, self.eval_every)
        if checkpoint:
            self.checkpoint(timesteps, wall_s, cpu_s)
            self.next_checkpoint = _next_multiple(clock, self.checkpoint_every)
        self.excluded += time.monotonic() - start
        self.cpu_excluded += time.process_time() - cpu_start

    def checkpoint(self, timesteps: int, wall_s: float, cpu_s: float | None) -> None:
        """
        Model, normalisation statistics (and SAC's replay buffer) into a folder of their own, then the
        state that names that folder (written atomically), then the older folders are removed: until
        the state is replaced, it names the previous checkpoint, whole and consistent with it. The
        checkpoint at the budget is written too, although the runner removes the run's folder once its
        row is in: a kill between the last evaluation and the row then costs no training.
        """
        assert self.model is not None
        model = self.model
        folder = self.run_dir / f"checkpoint-{timesteps}"
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir()
        model.save(folder / CHECKPOINT_MODEL)
        env = model.get_env()
        if isinstance(env, VecNormalize):
            env.save(str(folder / CHECKPOINT_STATISTICS))
        if hasattr(model, "save_replay_buffer"):
            model.save_replay_buffer(folder / "replay_buffer.pkl")
        sync_folder(folder)  # on disk before the state names it: a crash of the machine must not leave half a checkpoint
        state = {"config_hash": self.config_hash, "timesteps": int(timesteps), "wall_s": wall_s, "curve": self.curve}
        state["cpu_s"] = cpu_s
        state["folder"] = folder.name
        state["attempts"] = self._attempts()
        write_atomic(self.state_path, json.dumps(state).encode())
        sync_folder(self.run_dir, files=False)  # the new folder's entry and the state's rename, before the old one goes
        remove_checkpoints(self.run_dir, keep=folder.name)

    # -- rows ------------------------------------------------------------------------------------
    def _random_row(self) -> dict[str, Any]:
        """Uniformly random actions on the evaluation env: no training, so train = eval return."""
        env = make_vec_env(self.run.env, n_envs=EVAL_ENVS, seed=self.run.seed + EVAL_SEED_OFFSET)
        policy = _UniformPolicy(env, self.run.seed)
        mean, std = evaluate_policy(policy, env, n_eval_episodes=self.suite.eval_episodes)  # type: ignore[arg-type]
        evaluation = (float(mean), float(std))  # type: ignore[arg-type]
        self.curve = [
            {
                "timesteps": 0,
                "wall_s": 0.0,
                "train_return": evaluation[0],
                "eval_return": evaluation[0],
                "eval_std": evaluation[1],
                "action_std": None,
                "gradient_steps": None,
                "cpu_s": None,
            }
        ]
        return self._row(evaluation[0], evaluation, 0.0, 0)

    def _row(self, train_return: float, evaluation: tuple[float, float], wall_s: float, timesteps: int) -> dict[str, Any]:
        run, attempts = self.run, self._attempts()
        return {
            "env": run.env,
            "algo": run.algo,
            "config": run.config,
            "config_hash": self.config_hash,
            "seed": run.seed,
            "timesteps": run.budget,
            "train_return": round(train_return, 3),
            "eval_return": round(evaluation[0], 3),
            "eval_std": round(evaluation[1], 3),
            "wall_s": round(wall_s, 1),
            "fps": round(timesteps / wall_s, 1) if wall_s > 0 else 0.0,
            # every attempt's, in order, where a resumed run changed commit or versions ("a>b")
            "git_sha": ">".join(key for key, _ in groupby(attempt["git_sha"] for attempt in attempts)),
            "versions": " > ".join(key for key, _ in groupby(attempt["versions"] for attempt in attempts)),
            # likewise every machine that trained it (an older state's attempts did not record theirs)
            "machine": " > ".join(key for key, _ in groupby(a["machine"] for a in attempts if "machine" in a)),
        }

    def _attempts(self) -> list[dict[str, str]]:
        """The earlier attempts' code, versions and machine, then this one's unless all three are the last's (a commit
        that changed only other files, e.g. the committed checkpoints of this very run, is no new code)."""
        current = {"git_sha": git_sha(), "package": package_tree(), "versions": versions(), "machine": machine(self.threads)}
        last = self.attempts[-1] if self.attempts else None
        same = last is not None and all(last.get(key) == current[key] for key in ("package", "versions", "machine"))
        return self.attempts if same and current["package"] != "unknown" else [*self.attempts, current]


def action_std(model: BaseAlgorithm) -> list[float] | None:
    """
    :param model: a trained (or untrained) algorithm
    :return: its policy's action std per action dimension, its exploration noise; ``None`` where the policy has
        no state-independent std (SAC's is state-dependent; with gSDE ``log_std`` is not an action std)
    """
    log_std = getattr(model.policy, "log_std", None)
    if not isinstance(log_std, th.Tensor) or getattr(model, "use_sde", False):
        return None
    return th.exp(log_std.detach()).reshape(-1).tolist()


def sync_folder(folder: Path, files: bool = True) -> None:
    """Flush every file of ``folder`` (unless not ``files``), and the folder's own entries, to disk (``fsync``)."""
    for path in folder.iterdir() if files else ():
        if path.is_file():
            with open(path, "rb") as file:
                os.fsync(file.fileno())
    sync_directory(folder)


def remove_checkpoints(run_dir: Path, keep: str | None = None) -> None:
    """Every checkpoint folder of ``run_dir`` but ``keep`` (and an older runner's loose files)."""
    for folder in run_dir.glob("checkpoint-*"):
        if folder.name != keep:
            shutil.rmtree(folder, ignore_errors=True)
    for name in OLDER_LOOSE_FILES:
        (run_dir / name).unlink(missing_ok=True)


def _package_revision(revision: str) -> str:
    """``git rev-parse --short=10 REVISION`` from the package's folder, ``+dirty`` when the package has uncommitted
    changes, ``unknown`` outside git."""
    package = Path(__file__).resolve().parents[1]
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "--short=10", revision], cwd=package, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", str(package)], cwd=package, capture_output=True, text=True
        )
        return sha + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def package_tree() -> str:
    """The git tree of the package's code that ran (a commit that changed only other files keeps it)."""
    return _package_revision(f"HEAD:{Path(__file__).resolve().parents[1].name}")


def git_sha() -> str:
    """The commit of the code that ran (``+dirty`` when the package had uncommitted changes)."""
    return _package_revision("HEAD")


def versions() -> str:
    """The versions that determine a result, ``name=version`` separated by spaces."""
    from importlib.metadata import PackageNotFoundError, version

    names = ["sb3-gr2po", "stable-baselines3", "torch", "gymnasium", "mujoco", "envpool", "numpy"]
    parts = [f"python={platform.python_version()}"]
    for name in names:
        try:
            parts.append(f"{name}={version(name)}")
        except PackageNotFoundError:
            continue
    return " ".join(parts)


def machine(threads: int) -> str:
    """CPU model, core count and this run's thread count."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}; {os.cpu_count()} cores; {threads} thread(s) per run"
