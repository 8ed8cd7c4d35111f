"""RL Zoo and Optuna, through the real command lines, from a folder outside the repository."""

from __future__ import annotations

import csv
import json
import os
import pickle
import signal
import subprocess
import sys
import time

import optuna
import pytest
import yaml
from postgres_server import postgres_bin_dir, postgres_server

from sb3_gr2po import GR2PO
from sb3_gr2po.benchmark.configs import parse_policy_kwargs
from zoo_plugins.experiment_manager import default_config_path
from zoo_plugins.hyperparams_opt import convert_gr2po_params

TRAIN = [sys.executable, "-m", "rl_zoo3.train", "--algo", "gr2po"]


def subprocess_env(extra=None):
    # the studies here have toy budgets (1,024 transitions), in which nearly every rollout Optuna draws would
    # leave fewer than MIN_UPDATES_PER_TRIAL updates: pruning them is tested on its own
    toy = {"SB3_GR2PO_MIN_UPDATES_PER_TRIAL": "0"}
    return {**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONWARNINGS": "ignore", **toy, **(extra or {})}


def optimize_command(storage, study_name, timesteps, trials, env_id="CartPole-v1"):
    """A small, quick `-optimize` run: random sampler, no pruner, one 2-episode evaluation."""
    return [*TRAIN, "--env", env_id, "-n", str(timesteps), "-optimize", "--n-trials", str(trials), "--n-jobs", "1",
            "--sampler", "random", "--pruner", "none", "--n-evaluations", "1", "--eval-episodes", "2",
            "--storage", storage, "--study-name", study_name, "--no-optim-plots"]  # fmt: skip


def start(args, cwd, env_vars=None):
    return subprocess.Popen(args, cwd=cwd, env=subprocess_env(env_vars), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)  # fmt: skip


def run(args, cwd, env_vars=None, timeout=300, check=True):
    result = subprocess.run(args, cwd=cwd, env=subprocess_env(env_vars), capture_output=True, text=True, timeout=timeout)
    if check and result.returncode != 0:
        raise AssertionError(f"{args} failed ({result.returncode}):\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}")
    return result


def test_hook_registers_lazily_and_costs_nothing(tmp_path):
    # Start-up imports neither the zoo nor torch; importing the zoo registers everything.
    out = run(
        [
            sys.executable,
            "-c",
            (
                "import sys; assert 'torch' not in sys.modules and 'rl_zoo3' not in sys.modules, sorted(sys.modules);"
                "from rl_zoo3.utils import ALGOS; from rl_zoo3.hyperparams_opt import HYPERPARAMS_SAMPLER as S, "
                "HYPERPARAMS_CONVERTER as C; import rl_zoo3; assert rl_zoo3.ALGOS is ALGOS;"
                "print(ALGOS['gr2po'].__name__, S['gr2po'].__name__, C['gr2po'].__name__)"
            ),
        ],
        tmp_path,
    )
    assert out.stdout.split() == ["GR2PO", "sample_gr2po_params", "convert_gr2po_params"]
    # The hook can be switched off; the wrapper route still works then.
    out = run(
        [sys.executable, "-c", "from rl_zoo3.utils import ALGOS; print('gr2po' in ALGOS)"],
        tmp_path,
        {"SB3_GR2PO_NO_ZOO_HOOK": "1"},
    )
    assert out.stdout.strip() == "False"
    help_text = run([sys.executable, "-m", "zoo_plugins.train", "--help"], tmp_path, {"SB3_GR2PO_NO_ZOO_HOOK": "1"})
    assert "gr2po" in help_text.stdout


def test_experiment_manager_is_a_subclass_bound_by_name(tmp_path):
    # rl_zoo3.train looks `ExperimentManager` up by name: after the hook it is GR2PO's subclass, and the
    # zoo's class is its direct base (no method of the zoo's class replaced).
    out = run(
        [
            sys.executable,
            "-c",
            (
                "import rl_zoo3.train as t, rl_zoo3.exp_manager as e, inspect;"
                "base = t.ExperimentManager.__mro__[1];"
                "print(t.ExperimentManager.__name__, base.__module__, base.__name__,"
                " e.ExperimentManager is t.ExperimentManager, inspect.getmodule(base.learn).__name__)"
            ),
        ],
        tmp_path,
    )
    zoo = "rl_zoo3.exp_manager"
    assert out.stdout.split() == ["GR2POExperimentManager", zoo, "ExperimentManager", "True", zoo]
    # Also when the subclass's module is imported first (the hook then runs before the class exists).
    code = (
        "import zoo_plugins.experiment_manager, rl_zoo3.train as t, rl_zoo3.exp_manager as e;"
        "print(t.ExperimentManager.__name__, e.ExperimentManager.__name__)"
    )
    assert run([sys.executable, "-c", code], tmp_path).stdout.split() == ["GR2POExperimentManager"] * 2


def test_other_algorithms_keep_the_zoo_defaults(tmp_path):
    import argparse

    from rl_zoo3.exp_manager import ExperimentManager as zoo_manager

    from zoo_plugins.experiment_manager import GR2POExperimentManager

    args = argparse.Namespace()
    ppo = GR2POExperimentManager(args, "ppo", "CartPole-v1", str(tmp_path))
    assert ppo.config == zoo_manager(args, "ppo", "CartPole-v1", str(tmp_path)).config
    assert ppo.config.endswith("hyperparams/ppo.yml")
    gr2po = GR2POExperimentManager(args, "gr2po", "CartPole-v1", str(tmp_path))
    assert gr2po.config == str(default_config_path())
    mine = str(tmp_path / "my.yml")
    assert GR2POExperimentManager(args, "gr2po", "CartPole-v1", str(tmp_path), config=mine).config == mine


def test_an_envpool_entry_says_that_vec_env_subproc_does_not_apply(tmp_path, capsys):
    import argparse

    pytest.importorskip("envpool")
    from zoo_plugins.experiment_manager import GR2POExperimentManager

    manager = GR2POExperimentManager(argparse.Namespace(), "gr2po", "Hopper-v5", str(tmp_path), vec_env_type="subproc")
    manager.envpool = True  # what an entry's envpool: true sets
    env = manager.create_envs(2, no_log=True)
    assert type(env.unwrapped).__name__ == "EnvPoolVecEnv"
    assert "--vec-env (SubprocVecEnv) does not apply to envpool: true" in capsys.readouterr().out
    env.close()


def test_a_trial_whose_rollouts_leave_fewer_than_four_updates_is_pruned_before_it_trains(tmp_path, monkeypatch):
    import argparse

    from zoo_plugins.experiment_manager import GR2POExperimentManager
    from zoo_plugins.hyperparams_opt import MIN_UPDATES_PER_TRIAL

    monkeypatch.delenv("SB3_GR2PO_MIN_UPDATES_PER_TRIAL", raising=False)
    trained = []
    zoo_manager = GR2POExperimentManager.__mro__[1]  # rl_zoo3's own class (its module's name is bound to ours)
    monkeypatch.setattr(zoo_manager, "objective", lambda self, trial: trained.append(self.n_envs) or 1.0)
    manager = GR2POExperimentManager(argparse.Namespace(), "gr2po", "Pendulum-v1", str(tmp_path), n_timesteps=100_000)
    assert MIN_UPDATES_PER_TRIAL == 4
    with pytest.raises(optuna.TrialPruned, match="rollout of 262,144 transitions leaves fewer than 4 updates in 100,000"):
        manager.objective(optuna.trial.FixedTrial({"n_envs": 256, "n_steps_pow": 10}))
    with pytest.raises(optuna.TrialPruned, match="rollout of 32,768 transitions"):  # 3 updates: 131,072 > 100,000
        manager.objective(optuna.trial.FixedTrial({"n_envs": 32, "n_steps_pow": 10}))
    assert manager.objective(optuna.trial.FixedTrial({"n_envs": 16, "n_steps_pow": 10})) == 1.0  # 4 x 16,384 fit
    assert trained == [16]  # only the last trained, with its group size
    # a budget in which every trial would be pruned (the zoo then fails on study.best_trial): refused at once
    tiny = GR2POExperimentManager(argparse.Namespace(), "gr2po", "Pendulum-v1", str(tmp_path), n_timesteps=511)
    with pytest.raises(ValueError, match=r"-n 511: even the smallest rollout .* \(4 envs x 32 steps\) .* give -n 512 or more"):
        tiny.hyperparameters_optimization()
    monkeypatch.setenv("SB3_GR2PO_MIN_UPDATES_PER_TRIAL", "0")  # 0 prunes none
    assert manager.objective(optuna.trial.FixedTrial({"n_envs": 256, "n_steps_pow": 10})) == 1.0


def test_a_zoo_without_an_overridden_method_fails_loudly(monkeypatch):
    from zoo_plugins.experiment_manager import GR2POExperimentManager, check_zoo_interface

    base = GR2POExperimentManager.__mro__[1]
    assert (base.__module__, base.__name__) == ("rl_zoo3.exp_manager", "ExperimentManager")
    monkeypatch.delattr(base, "_maybe_normalize")
    with pytest.raises(ImportError, match=r"no \['_maybe_normalize'\].*rl_zoo3 2.9"):
        check_zoo_interface()


def test_cli_scripts_list_gr2po(tmp_path):
    for args in (
        ["-m", "rl_zoo3.enjoy", "--help"],
        ["-m", "rl_zoo3.record_video", "--help"],
        ["-m", "rl_zoo3.cli", "train", "--help"],
    ):
        assert "gr2po" in run([sys.executable, *args], tmp_path).stdout


def test_train_then_enjoy(tmp_path):
    with open(default_config_path()) as handle:
        entry = yaml.safe_load(handle)["CartPole-v1"]
    rollout = entry["n_envs"] * entry["n_steps"]  # one rollout of the shipped entry
    out = run([*TRAIN, "--env", "CartPole-v1", "-n", str(rollout), "-f", "logs", "--eval-freq", "-1", "--seed", "0"], tmp_path)
    assert "hyperparams/gr2po.yml" in out.stdout  # the package's own default config
    run_dir = tmp_path / "logs" / "gr2po" / "CartPole-v1_1"
    model = GR2PO.load(run_dir / "CartPole-v1.zip")
    assert model.num_timesteps == rollout and model.n_envs == entry["n_envs"] and model.n_steps == entry["n_steps"]
    out = run(
        [
            sys.executable,
            "-m",
            "rl_zoo3.enjoy",
            "--algo",
            "gr2po",
            "--env",
            "CartPole-v1",
            "-f",
            "logs",
            "-n",
            "300",
            "--no-render",
        ],
        tmp_path,
    )
    assert "Loading latest experiment, id=1" in out.stdout


def test_an_entry_names_the_actor_s_own_normalisation_and_enjoy_plays_it(tmp_path):
    """A yml's policy_kwargs may name NormalizingFlattenExtractor: trained with it (statistics of the rollout), played back."""
    conf = tmp_path / "own-norm.yml"
    conf.write_text(
        "Pendulum-v1:\n  n_envs: 4\n  n_timesteps: 256\n  policy: MlpPolicy\n  n_steps: 32\n  batch_size: 64\n"
        '  n_epochs: 1\n  policy_kwargs: "dict(net_arch=[16], features_extractor_class=NormalizingFlattenExtractor)"\n'
    )
    run([*TRAIN, "--env", "Pendulum-v1", "--conf-file", str(conf), "-f", "logs", "--eval-freq", "-1", "--seed", "0"], tmp_path)
    model = GR2PO.load(tmp_path / "logs" / "gr2po" / "Pendulum-v1_1" / "Pendulum-v1.zip")
    extractor = model.policy.features_extractor
    assert type(extractor).__name__ == "NormalizingFlattenExtractor" and model.policy.net_arch == [16]
    assert float(extractor.normalizer.count) == 256  # both rollouts' observations, each added after its update
    out = run([sys.executable, "-m", "rl_zoo3.enjoy", "--algo", "gr2po", "--env", "Pendulum-v1", "-f", "logs", "-n", "50",
               "--no-render"], tmp_path)  # fmt: skip
    assert "Loading latest experiment, id=1" in out.stdout


def test_an_envpool_entry_trains_on_envpool_fills_the_monitor_files_and_plays_back(tmp_path):
    pytest.importorskip("envpool")
    import csv

    conf = tmp_path / "envpool.yml"
    conf.write_text(
        "Hopper-v5:\n  n_envs: 8\n  n_timesteps: 4096\n  policy: MlpPolicy\n  envpool: true\n  normalize: true\n"
        "  n_steps: 128\n  batch_size: 512\n  n_epochs: 1\n  env_kwargs: {terminate_when_unhealthy: true}\n"
    )
    out = run([*TRAIN, "--env", "Hopper-v5", "--conf-file", str(conf), "-f", "logs", "--eval-freq", "2048",
               "--eval-episodes", "2", "--seed", "3"], tmp_path)  # fmt: skip
    assert "runs on gymnasium" not in out.stdout and "uses gymnasium" not in out.stdout
    run_dir = tmp_path / "logs" / "gr2po" / "Hopper-v5_1"
    monitor_files = sorted(run_dir.glob("*monitor.csv"))
    assert [path.name for path in monitor_files] == ["envpool.monitor.csv"]  # one file, not 8 empty ones
    with open(monitor_files[0]) as handle:
        handle.readline()  # the JSON header line
        episodes = list(csv.DictReader(handle))
    assert len(episodes) >= 8 and all(float(row["l"]) > 0 for row in episodes)  # a random hopper falls within 4096 steps
    model = GR2PO.load(run_dir / "Hopper-v5.zip")
    import gymnasium as gym

    assert model.observation_space == gym.make("Hopper-v5").observation_space  # gymnasium's dtype (float64)
    assert model.num_timesteps == 4096
    out = run([sys.executable, "-m", "rl_zoo3.enjoy", "--algo", "gr2po", "--env", "Hopper-v5", "-f", "logs", "-n", "200",
               "--no-render"], tmp_path)  # fmt: skip
    assert "Loading latest experiment, id=1" in out.stdout
    # and a video of the EnvPool-trained model, on gymnasium's env (MuJoCo renders off-screen through EGL)
    run([sys.executable, "-m", "rl_zoo3.record_video", "--algo", "gr2po", "--env", "Hopper-v5", "-f", "logs", "-n", "50",
         "-o", "videos"], tmp_path, env_vars={"MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")})  # fmt: skip
    (video,) = (tmp_path / "videos").glob("*.mp4")
    assert video.name == "final-model-gr2po-Hopper-v5-step-0-to-step-50.mp4" and video.stat().st_size > 1000


def test_the_shipped_validated_entry_trains_as_the_benchmark_measured_it(tmp_path):
    """Hopper-v5's shipped entry, nothing overridden but the length: EnvPool, obs-only VecNormalize, its envs and update."""
    pytest.importorskip("envpool")
    out = run([*TRAIN, "--env", "Hopper-v5", "-n", "4096", "-f", "logs", "--eval-freq", "-1", "--seed", "5",
               "--num-threads", "1"], tmp_path)  # fmt: skip
    assert "uses gymnasium" not in out.stdout and "runs on gymnasium" not in out.stdout
    run_dir = tmp_path / "logs" / "gr2po" / "Hopper-v5_1"
    assert [path.name for path in run_dir.glob("*monitor.csv")] == ["envpool.monitor.csv"]
    with open(run_dir / "Hopper-v5" / "vecnormalize.pkl", "rb") as f:
        normalize = pickle.load(f)
    assert (normalize.norm_obs, normalize.norm_reward) == (True, False)
    entry = yaml.safe_load(default_config_path().read_text())["Hopper-v5"]
    assert normalize.num_envs == entry["n_envs"]
    model = GR2PO.load(run_dir / "Hopper-v5.zip")
    assert (model.n_steps, model.batch_size, model.n_envs) == (entry["n_steps"], entry["batch_size"], entry["n_envs"])
    assert model.gamma == entry["gamma"] and model.num_timesteps == max(4096, entry["n_steps"] * entry["n_envs"])


def test_envpool_fallback_is_one_line(capsys):
    from zoo_plugins.experiment_manager import envpool_available

    assert envpool_available("NoSuchTask-v0") is False
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1 and "NoSuchTask-v0" in lines[0] and "gymnasium" in lines[0]


def test_optimize_sqlite_and_trial_id(tmp_path):
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    run([*optimize_command(storage, "s", 1024, 3), "-f", "logs"], tmp_path)
    study = optuna.load_study(study_name="s", storage=storage)
    assert len(study.trials) == 3 and all(t.state.name == "COMPLETE" for t in study.trials)
    assert {"n_envs", "n_steps_pow", "advantage_clip", "target_kl"} <= set(study.trials[0].params)
    assert list((tmp_path / "logs" / "gr2po").glob("report_CartPole-v1_3-trials-1024-random-none_*.csv"))
    # a trial converts back to hyperparameters and trains
    trial = study.trials[1]
    trial_args = ["--storage", storage, "--study-name", "s", "--trial-id", "1", "-f", "logs2", "--eval-freq", "-1"]
    out = run([*TRAIN, "--env", "CartPole-v1", "-n", "256", *trial_args], tmp_path)
    assert "Loading hyperparameters from" in out.stdout
    model = GR2PO.load(next((tmp_path / "logs2" / "gr2po").glob("CartPole-v1_*")) / "CartPole-v1.zip")
    assert model.n_envs == trial.params["n_envs"] and model.n_steps == 2 ** trial.params["n_steps_pow"]
    assert model.advantage_clip == trial.params["advantage_clip"]


def wait_for(predicate, timeout, process=None):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if predicate():
            return True
        if process is not None and process.poll() is not None:
            raise AssertionError(f"process ended early:\n{process.stdout.read()[-3000:]}")
        time.sleep(0.25)
    return False


def test_sigkill_then_resume_from_checkpoint(tmp_path):
    args = [*TRAIN, "--env", "Hopper-v5", "-f", "logs", "--eval-freq", "-1", "--seed", "0",
            "--hyperparams", "normalize:True", "n_envs:4", "n_steps:64", "batch_size:256"]  # fmt: skip
    process = start([*args, "-n", "1000000", "--save-freq", "512"], tmp_path)
    run_dir = tmp_path / "logs" / "gr2po" / "Hopper-v5_1"
    try:
        assert wait_for(lambda: len(list(run_dir.glob("rl_model_vecnormalize_*_steps.pkl"))) >= 2, 120, process)
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait()
    assert not (run_dir / "Hopper-v5.zip").exists()  # it really died mid-run
    checkpoints = sorted(run_dir.glob("rl_model_*_steps.zip"), key=lambda p: int(p.stem.split("_")[-2]))
    latest = checkpoints[-1]
    steps = int(latest.stem.split("_")[-2])
    assert steps >= 1024 and (run_dir / f"rl_model_vecnormalize_{steps}_steps.pkl").exists()

    # resumed with checkpoints and evaluations on: each save during the resumed run must work
    resume = [arg for arg in args if arg not in ("--eval-freq", "-1")]
    out = run(
        [*resume, "-n", "512", "-i", str(latest), "--save-freq", "64", "--eval-freq", "64", "--eval-episodes", "1"], tmp_path
    )
    assert "checkpoint's VecNormalize stats" in out.stdout
    resumed_dir = tmp_path / "logs" / "gr2po" / "Hopper-v5_2"
    assert GR2PO.load(resumed_dir / "Hopper-v5.zip").num_timesteps == steps + 512
    new_checkpoints = sorted(resumed_dir.glob("rl_model_*_steps.zip"))
    assert len(new_checkpoints) >= 2 and all(GR2PO.load(path).num_timesteps > steps for path in new_checkpoints)
    assert GR2PO.load(resumed_dir / "best_model.zip").num_timesteps > steps
    with open(run_dir / f"rl_model_vecnormalize_{steps}_steps.pkl", "rb") as f:
        at_checkpoint = pickle.load(f).obs_rms.count
    with open(resumed_dir / "Hopper-v5" / "vecnormalize.pkl", "rb") as f:
        after = pickle.load(f).obs_rms.count
    assert after >= at_checkpoint + 512  # statistics continued, not restarted
    # the best model's own statistics, of its evaluation's step (the run's vecnormalize.pkl is the end's now)
    best_steps = GR2PO.load(resumed_dir / "best_model.zip").num_timesteps
    with open(resumed_dir / "best_model_vecnormalize.pkl", "rb") as f:
        at_best = pickle.load(f).obs_rms.count
    assert abs(at_best - (at_checkpoint + best_steps - steps)) <= 8  # one observation a transition (and the first reset's)


def test_resume_without_normalisation_saves_checkpoints_and_best_models(tmp_path):
    """The issue's command: the shipped yml without VecNormalize, -i a checkpoint, --save-freq and evaluations on."""
    # batch_size too: the shipped Hopper batch (4,096) exceeds this rollout of 4 x 64
    args = [*TRAIN, "--env", "Hopper-v5", "-f", "logs", "--seed", "0", "--hyperparams", "n_envs:4", "n_steps:64",
            "batch_size:256", "normalize:False"]  # fmt: skip
    run([*args, "-n", "1024", "--save-freq", "128", "--eval-freq", "-1"], tmp_path)
    first = tmp_path / "logs" / "gr2po" / "Hopper-v5_1"
    checkpoint = first / "rl_model_512_steps.zip"
    good = checkpoint.read_bytes()
    run(
        [*args, "-n", "1024", "-i", str(checkpoint), "--save-freq", "64", "--eval-freq", "64", "--eval-episodes", "1"],
        tmp_path,
    )
    resumed = tmp_path / "logs" / "gr2po" / "Hopper-v5_2"
    saved = sorted(resumed.glob("rl_model_*_steps.zip"))
    assert len(saved) >= 4 and all(GR2PO.load(path).num_timesteps > 512 for path in saved)
    assert GR2PO.load(resumed / "best_model.zip").num_timesteps > 512
    assert GR2PO.load(resumed / "Hopper-v5.zip").num_timesteps == 512 + 1024
    assert checkpoint.read_bytes() == good  # the checkpoint resumed from is untouched


needs_postgres = pytest.mark.skipif(
    postgres_bin_dir() is None,
    reason="PostgreSQL server binaries (initdb, pg_ctl) not installed: apt-get install postgresql (.ci/run does)",
)


@needs_postgres
def test_two_workers_share_a_postgres_study(tmp_path):
    with postgres_server() as url:
        # Both start at once on a fresh database: they race to create the schema and the study.
        workers = [start([*optimize_command(url, "shared", 1024, 2), "-f", f"logs{i}"], tmp_path) for i in range(2)]
        outputs = [worker.communicate(timeout=300)[0] for worker in workers]
        assert all(worker.returncode == 0 for worker in workers), outputs
        study = optuna.load_study(study_name="shared", storage=url)
        assert sorted(t.state.name for t in study.trials) == ["COMPLETE"] * 4


@needs_postgres
def test_killed_worker_leaves_the_study_usable(tmp_path):
    with postgres_server() as url:
        heartbeat = {"SB3_GR2PO_HEARTBEAT_INTERVAL": "1", "SB3_GR2PO_HEARTBEAT_GRACE": "3"}
        victim = start([*optimize_command(url, "faulty", 2_000_000, 1), "-f", "logs_a"], tmp_path, heartbeat)

        def running() -> bool:
            try:
                study = optuna.load_study(study_name="faulty", storage=url)
            except KeyError:
                return False
            return any(t.state.name == "RUNNING" for t in study.trials)

        try:
            assert wait_for(running, 120, victim)
            time.sleep(2)
        finally:
            victim.send_signal(signal.SIGKILL)
            victim.wait()
        time.sleep(4)  # past the grace period: the victim's trial is stale
        run([*optimize_command(url, "faulty", 1024, 2), "-f", "logs_b"], tmp_path, heartbeat)
        states = [t.state.name for t in optuna.load_study(study_name="faulty", storage=url).trials]
        # the victim's trial failed, its parameters were retried, and the study went on
        assert states.count("FAIL") == 1 and states.count("COMPLETE") == 2, states


def tuning_folder(tmp_path):
    """A copy of benchmarks/tuning's scripts in an empty folder: the studies and results a test makes stay there."""
    import shutil
    from pathlib import Path

    source = Path(__file__).resolve().parents[1] / "benchmarks" / "tuning"
    folder = tmp_path / "tuning"
    folder.mkdir()
    for name in ("tune.sh", "best_to_yml.py", "export_trials.py", "restore_study.py"):
        shutil.copy(source / name, folder / name)
    return folder


def test_tune_sh_continues_an_unfinished_study_and_never_overwrites_a_finished_one(tmp_path):
    """benchmarks/tuning/tune.sh: TRIALS is the study's total; a study cut off mid-way is continued, not restarted."""
    from pathlib import Path

    folder = tuning_folder(tmp_path)
    storage = f"sqlite:///{folder / 'studies.db'}"
    study_name = "gr2po-CartPole-v1-1024"
    # a session that ended mid-study: one trial in the storage, no results written
    run([*optimize_command(storage, study_name, 1024, 1), "-f", "logs0"], tmp_path)
    first = optuna.load_study(study_name=study_name, storage=storage).trials[0]
    tune = ["bash", str(folder / "tune.sh"), "CartPole-v1", "1024"]
    # the script runs `python`: this interpreter's
    settings = {"SEED": "7", "N_EVALUATIONS": "1", "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}
    # another machine went further with this study and committed its trials: this storage's would drop them
    (folder / f"{study_name}-trials.csv").write_text("number,state\n0,COMPLETE\n1,COMPLETE\n")
    refused = run([*tune, "2"], tmp_path, settings, check=False)
    assert refused.returncode == 1 and "holds more trials (2) than study" in refused.stderr
    (folder / f"{study_name}-trials.csv").unlink()
    out = run([*tune, "2"], tmp_path, settings)
    assert f"study {study_name} exists in {storage} and is not finished (1 trials done): continuing it up to 2" in out.stderr
    assert "(sampler seed 8)" in out.stderr  # SEED + the trials done: TPE's start-up draws are not repeated
    trials = optuna.load_study(study_name=study_name, storage=storage).trials
    assert len(trials) == 2 and trials[0].params == first.params and trials[0].value == first.value
    report, best = folder / "CartPole-v1-1024-report.csv", folder / "CartPole-v1-1024-best.yml"
    with open(folder / f"{study_name}-trials.csv", newline="") as file:
        exported = {int(row["number"]): row["yml_hyperparams"] for row in csv.DictReader(file)}
    assert sorted(exported) == [0, 1]
    for trial in trials:  # each trial as a gr2po.yml entry, which a benchmark configuration can name (trial:)
        entry, expected = json.loads(exported[trial.number]), convert_gr2po_params(trial.params)
        assert parse_policy_kwargs(entry.pop("policy_kwargs")) == expected.pop("policy_kwargs")
        assert entry == expected
    committed = {path: path.read_bytes() for path in (report, best)}
    # the study is over: the same command starts a new, suffixed study and leaves these files alone
    out = run([*tune, "1"], tmp_path, settings)
    assert "results for CartPole-v1 at 1024 exist already and are kept" in out.stderr
    assert all(path.read_bytes() == content for path, content in committed.items())
    names = optuna.get_all_study_names(storage)
    assert len(names) == 2 and len(optuna.load_study(study_name=max(names), storage=storage).trials) == 1


def test_tune_sh_continues_a_study_from_its_committed_trials_on_a_new_machine(tmp_path):
    """studies.db is not committed: the trials CSV is, and tune.sh rebuilds the study from it and goes on."""
    from pathlib import Path

    folder = tuning_folder(tmp_path)
    study_name = "gr2po-CartPole-v1-1024"
    # the last session's machine: one trial done, one cut off mid-way, exported and committed; then gone
    gone = f"sqlite:///{tmp_path / 'gone.db'}"
    run([*optimize_command(gone, study_name, 1024, 1), "-f", "logs0"], tmp_path)
    study = optuna.load_study(study_name=study_name, storage=gone)
    first = study.trials[0]
    cut_off = study.ask(fixed_distributions=first.distributions)
    run([sys.executable, str(folder / "export_trials.py"), gone, str(folder), "--study", study_name], tmp_path)
    settings = {"SEED": "7", "N_EVALUATIONS": "1", "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}",
                "EXPORT_EVERY": "1"}  # fmt: skip
    out = run(["bash", str(folder / "tune.sh"), "CartPole-v1", "1024", "2"], tmp_path, settings)
    storage = f"sqlite:///{folder / 'studies.db'}"
    # the exporter ran every second without an error, and went with the script
    assert "Traceback" not in (folder / "CartPole-v1-1024.log").read_text()
    leftover = subprocess.run(["pgrep", "-f", str(folder / "tune.sh")], capture_output=True, text=True)
    assert leftover.stdout == "", leftover.stdout
    assert f"restored study {study_name} in {storage}: 3 trials (1 complete, 1 fail, 1 waiting)" in out.stderr
    assert "(1 trials done): continuing it up to 2 trials (sampler seed 8)" in out.stderr
    trials = optuna.load_study(study_name=study_name, storage=storage).trials
    assert [t.state.name for t in trials] == ["COMPLETE", "FAIL", "COMPLETE"]
    assert trials[0].params == first.params and trials[0].value == first.value
    assert trials[0].intermediate_values == first.intermediate_values
    assert trials[2].params == cut_off.params  # the cut-off trial ran again with its parameters
    assert trials[2].system_attrs["failed_trial"] == 1  # as the heartbeat's retry marks it
    assert trials[0].distributions == first.distributions and trials[0].datetime_start == first.datetime_start
    assert (folder / "CartPole-v1-1024-best.yml").exists() and (folder / "CartPole-v1-1024-report.csv").exists()
    with open(folder / f"{study_name}-trials.csv", newline="") as file:
        assert [row["state"] for row in csv.DictReader(file)] == ["COMPLETE", "FAIL", "COMPLETE"]


def test_a_stale_running_trial_does_not_count_against_max_total_trials(tmp_path):
    """A trial whose worker died stays RUNNING; resumed with --max-total-trials 1, the study must still run one."""
    from sb3_gr2po.common.optuna_storage import rdb_storage

    url = f"sqlite:///{tmp_path / 'study.db'}"
    storage = rdb_storage(url, heartbeat_interval=1, grace_period=1, max_retry=1)
    study = optuna.create_study(study_name="resumed", storage=storage, direction="maximize")
    dead = study.ask()  # a worker that was killed mid-trial: RUNNING, with an old heartbeat
    storage.record_heartbeat(dead._trial_id)
    time.sleep(2.5)
    command = optimize_command(url, "resumed", 1024, 1)
    command[command.index("--n-trials") : command.index("--n-trials") + 2] = ["--max-total-trials", "1"]
    run([*command, "-f", "logs"], tmp_path, {"SB3_GR2PO_HEARTBEAT_INTERVAL": "1", "SB3_GR2PO_HEARTBEAT_GRACE": "1"})
    states = [t.state.name for t in optuna.load_study(study_name="resumed", storage=url).trials]
    assert states.count("FAIL") == 1 and states.count("COMPLETE") == 1, states


def test_zoo_check_trains_the_shipped_entry_with_the_zoo_and_evaluates_it_as_the_benchmark(tmp_path):
    """benchmarks/zoo_check.py: the zoo's own command, the benchmark's evaluation, one row per (env, seed), resumable."""
    from pathlib import Path

    from zoo_plugins.experiment_manager import entry_comments

    script = Path(__file__).resolve().parents[1] / "benchmarks" / "zoo_check.py"
    out_json = tmp_path / "check.json"
    with open(default_config_path()) as handle:
        entry = yaml.safe_load(handle)["CartPole-v1"]
    rollout = entry["n_envs"] * entry["n_steps"]  # one rollout of the shipped entry
    command = [sys.executable, str(script), "--envs", "CartPole-v1", "--seeds", "3000", "--timesteps", str(rollout),
               "--out", str(out_json)]  # fmt: skip
    first = run(command, tmp_path)
    row = json.loads(out_json.read_text())["results"]["CartPole-v1"]["3000"]
    assert row["timesteps"] == rollout and 8 <= row["eval_return"] <= 500  # CartPole's returns: at least 8, at most 500
    assert row["entry_comment"] == entry_comments()["CartPole-v1"] and row["entry_comment"].startswith("validated at 50k")
    assert f"eval {row['eval_return']:.1f}" in first.stdout
    again = run(command, tmp_path)  # done: nothing is trained again, the row stays
    assert again.stdout == "" and json.loads(out_json.read_text())["results"]["CartPole-v1"]["3000"] == row
    # a row of an entry that has changed since (another comment) is checked again; the old row is kept aside
    data = json.loads(out_json.read_text())
    stale = {**row, "entry_comment": "validated at 50k transitions: an earlier entry"}
    data["results"]["CartPole-v1"]["3000"] = stale
    out_json.write_text(json.dumps(data))
    rechecked = run(command, tmp_path)
    data = json.loads(out_json.read_text())
    assert "eval" in rechecked.stdout and data["results"]["CartPole-v1"]["3000"]["entry_comment"] == row["entry_comment"]
    assert data["superseded"] == {"CartPole-v1": {"3000": [stale]}}
    refused = run([*command[:4], "--seeds", "43"], tmp_path, check=False)
    assert refused.returncode == 2 and "--seeds must be fresh" in refused.stderr
    unknown = run([sys.executable, str(script), "--envs", "CartPole-v1,Humanoid-v4", "--seeds", "3000"], tmp_path, check=False)
    assert unknown.returncode == 2 and "--envs must be entries of" in unknown.stderr and "['Humanoid-v4']" in unknown.stderr


def test_optimize_with_optuna_threads_is_refused_for_gr2po(tmp_path):
    """Each trial draws its group size onto the shared ExperimentManager, which the zoo reads again mid-trial."""
    command = optimize_command(f"sqlite:///{tmp_path / 'study.db'}", "threads", 1024, 2)
    command[command.index("--n-jobs") + 1] = "2"
    result = run(command, tmp_path, check=False)
    assert result.returncode != 0
    assert "--n-jobs 2: GR2PO's trials draw their group size n_envs" in result.stdout + result.stderr
    assert "run several worker processes on one --storage instead" in result.stdout + result.stderr
