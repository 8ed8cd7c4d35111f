"""The benchmark runner end to end: suites -> runs -> CSV rows and curves -> report; resume; two workers."""

from __future__ import annotations

import copy
import csv
import itertools
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from sb3_gr2po.benchmark.configs import SUITES_FILE, config_hash, load_suites, resolve_config
from sb3_gr2po.benchmark.report import aggregate_table
from sb3_gr2po.benchmark.results import FIELDS, curve_csv, read_curve, read_rows, record_run

ROOT = Path(__file__).resolve().parents[1]


def _benchmark(*args: str, cwd: Path, check: bool = True, **kwargs) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", "sb3_gr2po.benchmark", *args]
    result = subprocess.run(command, cwd=cwd, capture_output=True, text=True, timeout=600, **kwargs)
    if check:
        assert result.returncode == 0, result.stdout + result.stderr
    return result


def _suites_file(tmp_path: Path, suites: dict) -> Path:
    """The package's configurations with test suites."""
    data = yaml.safe_load(SUITES_FILE.read_text())
    data["suites"] = suites
    path = tmp_path / "suites.yml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))  # in the order written, as a hand-written file
    return path


def _row(**overrides) -> dict:
    row = {field: "x" for field in FIELDS}
    row.update(env="Hopper-v5", algo="gr2po", config="default", config_hash="abc", seed=42, timesteps=1000)
    row.update(train_return=1.0, eval_return=2.0, eval_std=0.5, wall_s=3.0, fps=4.0)
    row.update(overrides)
    return row


def test_config_hash_follows_the_resolved_defaults(tmp_path):
    first = resolve_config("gr2po", "default", "Hopper-v5")
    assert config_hash(first) == config_hash(resolve_config("gr2po", "default", "Hopper-v5"))
    # every constructor default is part of the resolution: changing one must change the hash
    assert first["hyperparams"]["n_steps"] == 256 and first["hyperparams"]["gamma"] == 0.99
    changed = copy.deepcopy(first)
    changed["hyperparams"]["gamma"] = 0.995
    assert config_hash(changed) != config_hash(first)
    # grpo is gr2po's configuration with one estimator swapped, nothing else
    grpo = resolve_config("grpo", "default", "Hopper-v5")
    assert {k for k in grpo["hyperparams"] if grpo["hyperparams"][k] != first["hyperparams"][k]} == {"advantage_estimator"}
    assert (grpo["sampler"], grpo["n_envs"], grpo["normalize"]) == (first["sampler"], first["n_envs"], first["normalize"])
    # the zoo's published PPO entry for the -v4 task, as the zoo converts it
    zoo = resolve_config("ppo", "zoo", "Hopper-v5")
    assert zoo["zoo_entry"].endswith("ppo.yml:Hopper-v4")
    assert (zoo["n_envs"], zoo["hyperparams"]["batch_size"], zoo["normalize"]) == (1, 32, {"gamma": 0.999})


def test_a_zoo_configuration_s_overrides_are_run_and_hashed(tmp_path):
    """A configuration on RL Zoo's entry that overrides a hyperparameter trains with it and hashes it (the zoo
    branch used to drop everything but `zoo:`, so the run and its hash ignored the override); what it cannot
    override is refused, naming it."""
    path = _suites_file(tmp_path, {})
    data = yaml.safe_load(path.read_text())
    data["configs"]["ppo"]["zoo-20-epochs"] = {"like": ["ppo", "zoo"], "hyperparams": {"n_epochs": 20}}
    data["configs"]["ppo"]["zoo-4-envs"] = {"zoo": "ppo", "n_envs": 4}
    data["configs"]["ppo"]["zoo-4-envs-as-hyperparam"] = {"zoo": "ppo", "hyperparams": {"n_envs": 4}}
    path.write_text(yaml.safe_dump(data))
    published = resolve_config("ppo", "zoo", "Hopper-v5", path)
    overridden = resolve_config("ppo", "zoo-20-epochs", "Hopper-v5", path)
    assert published["hyperparams"]["n_epochs"] == 5 and overridden["hyperparams"]["n_epochs"] == 20  # the zoo's: 5
    assert {k for k in published["hyperparams"] if published["hyperparams"][k] != overridden["hyperparams"][k]} == {"n_epochs"}
    assert config_hash(overridden) != config_hash(published)
    with pytest.raises(ValueError, match=r"ppo/zoo-4-envs: .* can override only `hyperparams`, got \['n_envs'\]"):
        resolve_config("ppo", "zoo-4-envs", "Hopper-v5", path)
    with pytest.raises(ValueError, match=r"\['n_envs'\] of a `zoo:` configuration are the zoo's entry's"):
        resolve_config("ppo", "zoo-4-envs-as-hyperparam", "Hopper-v5", path)  # not slipped in as a hyperparameter


def test_unknown_configuration_fails_when_the_suite_is_read(tmp_path):
    path = _suites_file(
        tmp_path, {"bad": {"envs": ["Pendulum-v1"], "budget": 10, "runs": [{"algo": "gr2po", "config": "nope", "seeds": [1]}]}}
    )
    with pytest.raises(ValueError, match="unknown config 'nope' for algo 'gr2po'"):
        load_suites(path)


def test_a_configuration_can_name_a_tuning_trial(tmp_path):
    """``trial:`` reads the trial's committed yml_hyperparams; explicit hyperparameters still win; bad references fail."""
    entry = {"n_envs": 4, "n_steps": 512, "batch_size": 1024, "gamma": 0.9998882549305712, "learning_rate": 7.6e-05}
    entry["policy_kwargs"] = "dict(net_arch=[256, 256, 128], activation_fn=nn.Tanh, log_std_init=-0.9279070956821983)"
    (tmp_path / "tuning").mkdir()
    with (tmp_path / "tuning" / "study-trials.csv").open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=["number", "value", "yml_hyperparams", "state"])
        writer.writeheader()
        writer.writerow({"number": 7, "value": 1.0, "yml_hyperparams": "", "state": "PRUNED"})
        writer.writerow({"number": 32, "value": 2.0, "yml_hyperparams": json.dumps(entry), "state": "COMPLETE"})
    data = yaml.safe_load(SUITES_FILE.read_text())
    reference = {"file": "tuning/study-trials.csv", "number": 32}
    like = ["gr2po", "default"]
    data["configs"]["gr2po"]["t32"] = {"like": like, "trial": reference}
    data["configs"]["gr2po"]["t32-lr"] = {"like": like, "trial": reference, "hyperparams": {"learning_rate": 1e-3}}
    data["configs"]["gr2po"]["t7"] = {"like": like, "trial": {"file": "tuning/study-trials.csv", "number": 7}}
    data["configs"]["gr2po"]["t9"] = {"like": like, "trial": {"file": "tuning/study-trials.csv", "number": 9}}
    data["configs"]["gr2po"]["t-nofile"] = {"like": like, "trial": {"file": "no.csv", "number": 1}}
    path = tmp_path / "suites.yml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))  # in the order written, as a hand-written file
    resolved = resolve_config("gr2po", "t32", "Hopper-v5", path)
    default = resolve_config("gr2po", "default", "Hopper-v5", path)
    assert resolved["n_envs"] == 4
    assert (resolved["sampler"], resolved["normalize"]) == (default["sampler"], default["normalize"])
    assert {k: resolved["hyperparams"][k] for k in entry if k != "n_envs"} == {k: v for k, v in entry.items() if k != "n_envs"}
    # everything the trial does not set is the default's
    untouched = set(default["hyperparams"]) - set(entry)
    assert {k: resolved["hyperparams"][k] for k in untouched} == {k: default["hyperparams"][k] for k in untouched}
    assert resolve_config("gr2po", "t32-lr", "Hopper-v5", path)["hyperparams"]["learning_rate"] == 1e-3
    with pytest.raises(ValueError, match=r"trial 7 of .*study-trials\.csv has no yml_hyperparams"):
        resolve_config("gr2po", "t7", "Hopper-v5", path)
    with pytest.raises(ValueError, match=r"trial 9 is not in .*study-trials\.csv"):
        resolve_config("gr2po", "t9", "Hopper-v5", path)
    with pytest.raises(ValueError, match=r"trial file .*no\.csv does not exist"):
        resolve_config("gr2po", "t-nofile", "Hopper-v5", path)


def test_the_validation_configurations_are_their_trials():
    """Every ``trial:`` configuration of the package's suites resolves from the committed trials CSVs."""
    data = yaml.safe_load(SUITES_FILE.read_text())
    named = [(algo, name) for algo, configs in data["configs"].items() for name, spec in configs.items() if "trial" in spec]
    assert named, "no configuration names a tuning trial"
    for algo, name in named:
        reference = data["configs"][algo][name]["trial"]
        assert name.endswith(f"-trial-{reference['number']}"), (name, reference)  # the name says which trial
        with (SUITES_FILE.parent / reference["file"]).open(newline="") as file:
            row = next(r for r in csv.DictReader(file) if r["number"] == str(reference["number"]))
        entry = json.loads(row["yml_hyperparams"])
        resolved = resolve_config(algo, name, "Hopper-v5")
        assert resolved["n_envs"] == entry.pop("n_envs")
        assert {key: resolved["hyperparams"][key] for key in entry} == entry, name
    # a configuration like a trial's inherits the trial, then overrides it
    trial, larger = (
        resolve_config("gr2po", name, "Hopper-v5")
        for name in ("constructor-hopper-trial-38", "constructor-hopper-trial-38-N-16")
    )
    assert (trial["n_envs"], trial["hyperparams"]["n_steps"], larger["n_envs"], larger["hyperparams"]["n_steps"]) == (
        4,
        1024,
        16,
        256,
    )
    assert {k: v for k, v in larger["hyperparams"].items() if k != "n_steps"} == {
        k: v for k, v in trial["hyperparams"].items() if k != "n_steps"
    }
    # a suites file read away from the repository's tuning CSVs still loads (trials are read when resolved)
    copy_path = Path(tempfile.mkdtemp()) / "suites.yml"
    copy_path.write_text(SUITES_FILE.read_text())
    assert "smoke" in load_suites(copy_path)
    with pytest.raises(ValueError, match=r"config gr2po/hopper-1m-trial-38: trial file .* does not exist"):
        resolve_config("gr2po", "hopper-1m-trial-38", "Hopper-v5", copy_path)


def test_curve_points_without_action_std_are_written_empty_and_read_as_nan(tmp_path):
    from sb3_gr2po.benchmark.results import write_curve

    older = {"timesteps": 0, "wall_s": 0.0, "train_return": 1.0, "eval_return": 2.0, "eval_std": 0.5}  # no action_std
    newer = {**older, "timesteps": 10, "action_std": 0.25, "gradient_steps": 40}
    write_curve(tmp_path / "c.csv", [older, newer])
    first, second = read_curve(tmp_path / "c.csv")
    assert math.isnan(first["action_std"]) and second["action_std"] == 0.25
    assert math.isnan(first["gradient_steps"]) and second["gradient_steps"] == 40
    assert (first["eval_return"], second["timesteps"]) == (2.0, 10.0)


def test_a_run_made_again_with_another_configuration_keeps_the_earlier_curve(tmp_path):
    from sb3_gr2po.benchmark.results import curve_csv, read_curve, stale_curve_csv

    def curve(value: float) -> list[dict[str, float]]:
        return [{"timesteps": 10, "wall_s": 1.0, "train_return": value, "eval_return": value, "eval_std": 0.0}]

    def at(path) -> float:
        return read_curve(path)[0]["eval_return"]

    run_id, other = "Hopper-v5__gr2po__default__seed42__1000", "Hopper-v5__gr2po__default__seed43__1000"
    main, other_main = curve_csv(tmp_path, "s", run_id), curve_csv(tmp_path, "s", other)
    assert record_run(tmp_path, "s", run_id, _row(config_hash="h1"), curve(1.0), current_hash="h1")
    assert not record_run(tmp_path, "s", run_id, _row(config_hash="h1"), curve(9.0), current_hash="h1")  # a duplicate
    assert at(main) == 1.0
    assert record_run(tmp_path, "s", other, _row(seed=43, config_hash="h1"), curve(3.0), current_hash="h1")
    # the default changed twice: each current row moves the curve of the run's last earlier row aside
    assert record_run(tmp_path, "s", run_id, _row(config_hash="h2"), curve(2.0), current_hash="h2")
    assert record_run(tmp_path, "s", run_id, _row(config_hash="h3"), curve(4.0), current_hash="h3")
    assert (at(main), at(stale_curve_csv(tmp_path, "s", run_id, "h1")), at(stale_curve_csv(tmp_path, "s", run_id, "h2"))) == (
        4.0,
        1.0,
        2.0,
    )
    assert at(other_main) == 3.0 and not stale_curve_csv(tmp_path, "s", other, "h1").exists()  # another run untouched
    # a row of an earlier configuration arriving late (another machine's) does not take the current path
    assert record_run(tmp_path, "s", other, _row(seed=43, config_hash="h0"), curve(5.0), current_hash="h3")
    assert at(other_main) == 3.0 and at(stale_curve_csv(tmp_path, "s", other, "h0")) == 5.0
    # a crash between the curve and the row leaves a curve without a row: it never replaces a kept one
    from sb3_gr2po.benchmark import results

    def disk_full(path, row):
        raise OSError("No space left on device")

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(results, "_append", disk_full)
        with pytest.raises(OSError):
            record_run(tmp_path, "s", run_id, _row(config_hash="h4"), curve(7.0), current_hash="h4")
    assert at(main) == 7.0  # the row-less curve
    assert record_run(tmp_path, "s", run_id, _row(config_hash="h4"), curve(8.0), current_hash="h4")  # run again
    assert at(main) == 8.0 and at(stale_curve_csv(tmp_path, "s", run_id, "h3")) == 4.0
    assert at(stale_curve_csv(tmp_path, "s", run_id, "h2")) == 2.0
    # a row without a curve (an older worker's) is written, and moves the earlier curve aside too
    assert record_run(tmp_path, "s", other, _row(seed=43, config_hash="h4"), None, current_hash="h4")
    assert not other_main.exists() and at(stale_curve_csv(tmp_path, "s", other, "h1")) == 3.0
    assert [row["config_hash"] for row in read_rows(tmp_path / "s.csv")] == ["h1", "h1", "h2", "h3", "h0", "h4", "h4"]


def test_suite_order_is_seed_major():
    suite = load_suites()["mujoco-1m"]
    runs = suite.runs()
    # 4 tasks x (random, gr2po, grpo, ppo, zoo, gr2po and grpo as shipped) + a Hopper-only, a HalfCheetah-only and an
    # Ant-only trial
    assert len(runs) == 4 * (5 + 5 + 5 + 5 + 3 + 5 + 5) + 5 + 5 + 5
    trials = (
        ("hopper-1m-trial-38", "Hopper-v5"),
        ("halfcheetah-1m-trial-35", "HalfCheetah-v5"),
        ("ant-1m-trial-32", "Ant-v5"),
    )
    for config, env in trials:
        assert sum(run.config == config for run in runs) == 5 and {r.env for r in runs if r.config == config} == {env}
    seeds = [run.seed for run in runs]
    assert seeds == sorted(seeds)  # all of seed 42 first, so a partial suite compares like with like
    assert len({run.run_id for run in runs}) == len(runs)


def test_csv_schema_and_no_duplicate_rows(tmp_path):
    path, run_id = tmp_path / "suite.csv", "Hopper-v5__gr2po__default__seed42__1000"
    assert record_run(tmp_path, "suite", run_id, _row(), None, current_hash="abc")
    assert not record_run(tmp_path, "suite", run_id, _row(eval_return=99.0), None, "abc")  # the same run (key and hash) again
    assert record_run(tmp_path, "suite", run_id, _row(config_hash="def"), None, "abc")  # made with other defaults: a new row
    rows = read_rows(path)
    assert [row["config_hash"] for row in rows] == ["abc", "def"] and rows[0]["eval_return"] == 2.0
    with pytest.raises(ValueError, match="columns"):
        record_run(tmp_path, "suite", run_id, {"env": "Hopper-v5"}, None, "abc")
    (tmp_path / "other.csv").write_text("env,algo\nHopper-v5,gr2po\n")
    with pytest.raises(ValueError, match="not the benchmark schema"):
        read_rows(tmp_path / "other.csv")


def test_aggregate_is_rliable_iqm_of_the_normalised_scores():
    # 4 runs x 2 tasks: IQM = mean of the middle 50 % of all 8 scores (rliable's trimmed mean)
    scores = {"a": np.array([[0.0, 1.0], [2.0, 3.0], [4.0, 5.0], [6.0, 70.0]])}
    line = aggregate_table(scores)[2]
    assert line.startswith("| a | 4 | 3.50 [")  # middle four of 0,1,2,3,4,5,6,70 -> (2+3+4+5)/4
    assert "| 11.38 [" in line  # the plain mean, 91/8


def test_smoke_suite_end_to_end(tmp_path):
    """The package's smoke suite: runner -> CSV -> curves -> report, twice, with no change."""
    results, work, out = tmp_path / "results", tmp_path / "runs", tmp_path / "docs" / "benchmark.md"
    _benchmark("--results-dir", str(results), "run", "smoke", "--work-dir", str(work), cwd=tmp_path)
    rows = read_rows(results / "smoke.csv")
    suite = load_suites()["smoke"]
    assert sorted((row["algo"], row["seed"]) for row in rows) == [("gr2po", 42), ("gr2po", 43), ("ppo", 42), ("ppo", 43)]
    for row in rows:
        assert row["timesteps"] == suite.budget and np.isfinite(row["eval_return"]) and row["fps"] > 0
        assert row["config_hash"] == config_hash(resolve_config(row["algo"], row["config"], row["env"]))
        run_id = f"{row['env']}__{row['algo']}__{row['config']}__seed{row['seed']}__{row['timesteps']}"
        with open(results / "curves" / "smoke" / f"{run_id}.csv") as file:
            curve = list(csv.DictReader(file))
        assert int(curve[0]["timesteps"]) == 0 and int(curve[-1]["timesteps"]) >= suite.budget
        # the row's eval return is the curve's final evaluation
        assert float(curve[-1]["eval_return"]) == pytest.approx(row["eval_return"], abs=1e-3)
        # the untrained policy's action std: GR2PO's 0.37 of Pendulum's half-range of 2, SB3's PPO exp(0)
        initial_std = 2 * math.exp(-1) if row["algo"] == "gr2po" else 1.0
        assert float(curve[0]["action_std"]) == pytest.approx(initial_std, rel=1e-4)
        assert float(curve[-1]["action_std"]) != pytest.approx(initial_std, rel=1e-4)  # training moved it
        # GR2PO's last update: n_epochs x minibatches optimizer steps (the smoke configuration has no KL stop)
        settings = resolve_config(row["algo"], row["config"], row["env"])
        if row["algo"] == "gr2po":
            hyper = settings["hyperparams"]
            assert hyper["target_kl"] is None
            steps = hyper["n_epochs"] * hyper["n_steps"] * settings["n_envs"] // hyper["batch_size"]
            assert curve[0]["gradient_steps"] == "" and int(curve[-1]["gradient_steps"]) == steps
        else:
            assert {point["gradient_steps"] for point in curve} == {""}
        # the process's training CPU seconds: from about 0, growing, and no more than its threads could spend
        cpu = [float(point["cpu_s"]) for point in curve]
        assert cpu == sorted(cpu) and 0 < cpu[-1] <= (os.cpu_count() or 1) * float(curve[-1]["wall_s"])
        assert not list((work / "smoke" / run_id).glob("checkpoint-*"))  # cleaned once the row is in

    again = _benchmark("--results-dir", str(results), "run", "smoke", "--work-dir", str(work), cwd=tmp_path)
    assert "4 of 4 runs already finished, 0 newly queued" in again.stdout
    assert len(read_rows(results / "smoke.csv")) == 4

    _benchmark("--results-dir", str(results), "report", "--out", str(out), cwd=tmp_path)
    page = out.read_text()
    gr2po = [row["eval_return"] for row in rows if row["algo"] == "gr2po"]
    shown = [f"{v:.0f}" if abs(v) >= 100 else f"{v:.1f}" for v in (np.mean(gr2po), np.std(gr2po, ddof=1))]  # the page's
    assert "| Pendulum-v1 | gr2po/default | 2/2 |" in page
    assert f"{shown[0]} ± {shown[1]}" in page
    figure = out.parent / "img" / "benchmark-smoke.png"
    first = (page, figure.read_bytes())
    _benchmark("--results-dir", str(results), "report", "--out", str(out), cwd=tmp_path)
    assert (out.read_text(), figure.read_bytes()) == first  # byte for byte

    # a row made with an earlier default: out of the table and the aggregates, listed as it was made
    with open(results / "smoke.csv", newline="") as file:
        table = list(csv.DictReader(file))
    older = next(row for row in table if row["algo"] == "gr2po")
    older["config_hash"] = "0123456789ab"
    with open(results / "smoke.csv", "w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=list(table[0]))
        writer.writeheader()
        writer.writerows(table)
    _benchmark("--results-dir", str(results), "report", "--out", str(out), cwd=tmp_path)
    page = out.read_text()
    assert "Rows: 3 current, 1 left out because their `config_hash` is not the configuration as shipped" in page
    assert "| Pendulum-v1 | gr2po/default | 1/2 |" in page
    value = float(older["eval_return"])
    made = f"{value:.0f}" if abs(value) >= 100 else f"{value:.1f}"  # the page's rounding
    line = next(line for line in page.splitlines() if "`0123456789ab`" in line)
    assert line.startswith(f"| Pendulum-v1 | gr2po/default | `0123456789ab` | 1 | {made} | ")
    assert line.endswith(f"| `{older['git_sha']}` |")


def test_killed_runner_resumes_from_the_last_checkpoint(tmp_path):
    suites = _suites_file(
        tmp_path,
        {
            "resume": {
                "envs": ["Pendulum-v1"],
                "budget": 163840,
                "evaluations": 10,
                "checkpoints": 10,
                "eval_episodes": 2,
                "runs": [{"algo": "gr2po", "config": "default", "seeds": [7]}],
            }
        },
    )
    results, work = tmp_path / "results", tmp_path / "runs"
    args = [
        "--suites-file",
        str(suites),
        "--results-dir",
        str(results),
        "run",
        "resume",
        "--work-dir",
        str(work),
        "--jobs",
        "1",
    ]
    runner = subprocess.Popen(
        [sys.executable, "-m", "sb3_gr2po.benchmark", *args], cwd=tmp_path, start_new_session=True,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    state_path = work / "resume" / "Pendulum-v1__gr2po__default__seed7__163840" / "state.json"
    deadline = time.monotonic() + 300
    while not (state_path.exists() and json.loads(state_path.read_text())["timesteps"] >= 32768):
        assert runner.poll() is None and time.monotonic() < deadline, "the run ended before its second checkpoint"
        time.sleep(0.2)
    os.kill(runner.pid, signal.SIGKILL)  # the runner only: its child must die with it
    runner.wait()
    state = json.loads(state_path.read_text())
    checkpointed = state["timesteps"]
    assert not read_rows(results / "resume.csv")
    for point in state["curve"]:  # as an older runner checkpointed them, before curves recorded the action std
        del point["action_std"]
    state_path.write_text(json.dumps(state))

    resumed = _benchmark(*args, cwd=tmp_path)
    assert "0 of 1 runs already finished" in resumed.stdout
    log = (state_path.parent / "log.txt").read_text()
    resumed_at = int(log.split("from its checkpoint at ")[1].split()[0])
    assert resumed_at >= checkpointed  # lost at most one checkpoint interval
    assert read_rows(results / "resume.csv")[0]["timesteps"] == 163840
    # the older points read as NaN, the resumed run's own carry the std
    curve = read_curve(curve_csv(results, "resume", state_path.parent.name))
    older = [point["action_std"] for point in curve if point["timesteps"] <= checkpointed]
    newer = [point["action_std"] for point in curve if point["timesteps"] > checkpointed]
    assert older and all(math.isnan(value) for value in older)
    assert newer and all(0.0 < value < 2.0 for value in newer)
    with open(results / "curves" / "resume" / "Pendulum-v1__gr2po__default__seed7__163840.csv") as file:
        timesteps = [int(point["timesteps"]) for point in csv.DictReader(file)]
    assert timesteps == sorted(set(timesteps)) and timesteps[0] == 0 and timesteps[-1] >= 163840
    assert len(read_rows(results / "resume.csv")) == 1


class _CheckpointSpy:
    """
    Records what each checkpoint wrote (``record(trainer, timesteps)``: one entry), and trains a run
    that is killed after its n-th checkpoint, then resumed from it by a new trainer.
    """

    def __init__(self, monkeypatch, record):
        from sb3_gr2po.benchmark.training import RunTrainer

        self.entries: list = []
        self.kill_after: int | None = None
        original = RunTrainer.checkpoint

        def checkpoint(trainer, timesteps, *clocks):
            original(trainer, timesteps, *clocks)
            self.entries.append(record(trainer, timesteps))
            if len(self.entries) == self.kill_after:
                raise KeyboardInterrupt

        monkeypatch.setattr(RunTrainer, "checkpoint", checkpoint)

    def killed(self, suite, run, run_dir, kill_after):
        """Train ``run`` in ``run_dir`` until its ``kill_after``-th checkpoint kills it."""
        from sb3_gr2po.benchmark.training import RunTrainer

        self.entries.clear()
        self.kill_after = kill_after
        with pytest.raises(KeyboardInterrupt):
            RunTrainer(suite, run, run_dir).train()
        self.kill_after = None

    def killed_and_resumed(self, suite, run, run_dir, kill_after):
        """The resumed trainer and its row; ``entries`` then lists every checkpoint of the run, both attempts'."""
        from sb3_gr2po.benchmark.training import RunTrainer

        self.killed(suite, run, run_dir, kill_after)
        resumed = RunTrainer(suite, run, run_dir)
        return resumed, resumed.train()


def _one_run(tmp_path, name: str, algo: str, config: str, budget: int, checkpoints: int):
    """A suite of one run (seed 3, Pendulum-v1, one evaluation of one episode) and that run."""
    from sb3_gr2po.benchmark.configs import Run

    spec = {"envs": ["Pendulum-v1"], "budget": budget, "evaluations": 1, "checkpoints": checkpoints, "eval_episodes": 1,
            "runs": [{"algo": algo, "config": config, "seeds": [3]}]}  # fmt: skip
    return load_suites(_suites_file(tmp_path, {name: spec}))[name], Run(name, "Pendulum-v1", algo, config, 3, budget)


def test_checkpoints_and_evaluations_keep_their_own_schedules(tmp_path, monkeypatch):
    """A long run checkpoints more often than it evaluates: a kill must lose one checkpoint interval, not one evaluation's."""
    from sb3_gr2po.benchmark.configs import Run
    from sb3_gr2po.benchmark.training import RunTrainer

    spec = {"envs": ["Pendulum-v1"], "budget": 32768, "evaluations": 2, "checkpoints": 8, "eval_episodes": 1,
            "runs": [{"algo": "gr2po", "config": "default", "seeds": [3]}]}  # fmt: skip
    suite = load_suites(_suites_file(tmp_path, {"long": spec}))["long"]
    # (transitions, curve points held)
    spy = _CheckpointSpy(
        monkeypatch, lambda trainer, timesteps: (timesteps, len(json.loads(trainer.state_path.read_text())["curve"]))
    )
    run = Run("long", "Pendulum-v1", "gr2po", "default", 3, 32768)
    trainer = RunTrainer(suite, run, tmp_path / "run")
    trainer.train()
    # 16 envs: each callback step is 16 transitions, and 4,096 (budget / 8) is a multiple of 16
    assert [timesteps for timesteps, _ in spy.entries] == [4096 * k for k in range(1, 9)]
    assert [int(point["timesteps"]) for point in trainer.curve] == [0, 16384, 32768]  # budget / 2
    # each checkpoint holds the curve up to its own point (the evaluation at 16,384 before its checkpoint)
    assert [points for _, points in spy.entries] == [1, 1, 1, 2, 2, 2, 2, 3]

    # killed after its 5th checkpoint (20,480: between two evaluations), it resumes on both schedules
    resumed, _ = spy.killed_and_resumed(suite, run, tmp_path / "again", kill_after=5)
    assert [timesteps for timesteps, _ in spy.entries] == [4096 * k for k in range(1, 9)]  # 24,576 on: after the resume
    assert [int(point["timesteps"]) for point in resumed.curve] == [0, 16384, 32768]  # no evaluation lost or repeated


def test_a_checkpoint_falls_between_rollouts_so_a_resumed_run_trains_what_an_unbroken_one_does(tmp_path, monkeypatch):
    """
    Checkpoints due every 2,731 transitions, rollouts of 4,096 (16 envs x 256): each is taken when the next
    rollout starts. Saved mid-rollout (at 2,736, the first step past it), the model would have counted 2,736
    transitions it never trained on, and the resumed run would have ended at 2,736 + 8 x 4,096 = 35,504.
    """
    from sb3_gr2po.benchmark.configs import Run

    spec = {"envs": ["Pendulum-v1"], "budget": 32768, "evaluations": 2, "checkpoints": 12, "eval_episodes": 1,
            "runs": [{"algo": "gr2po", "config": "default", "seeds": [3]}]}  # fmt: skip
    suite = load_suites(_suites_file(tmp_path, {"odd": spec}))["odd"]
    spy = _CheckpointSpy(monkeypatch, lambda trainer, timesteps: (timesteps, trainer.model.num_timesteps))
    run = Run("odd", "Pendulum-v1", "gr2po", "default", 3, 32768)
    resumed, _ = spy.killed_and_resumed(suite, run, tmp_path / "run", kill_after=2)
    # due at 2,731, 5,462, 8,192, ...: taken at the rollout boundaries 4,096, 8,192, 12,288, ..., and at the budget
    assert [timesteps for timesteps, _ in spy.entries] == [4096 * k for k in range(1, 9)]
    assert all(timesteps == counted for timesteps, counted in spy.entries)  # the model's own count, nothing pending
    assert [int(point["timesteps"]) for point in resumed.curve] == [0, 16384, 32768]  # 8 rollouts, as unbroken


def test_a_resumed_run_does_not_replay_its_first_attempt_s_episodes(tmp_path, monkeypatch):
    """load() reseeds the env, numpy, torch and the action noise with the run's seed; the resumed attempt must
    reset its envs with seeds of its own (the run's seed + the checkpoint's transitions), not the first attempt's."""
    import torch as th

    from sb3_gr2po.benchmark import training
    from sb3_gr2po.benchmark.configs import Run

    resets: list[np.ndarray] = []
    original = training.make_train_env

    def recording(*args, **kwargs):
        env = original(*args, **kwargs)
        reset = env.reset

        def recorded_reset():
            observations = reset()
            resets.append(np.array(observations))
            return observations

        env.reset = recorded_reset  # type: ignore[method-assign]
        return env

    monkeypatch.setattr(training, "make_train_env", recording)
    spec = {"envs": ["Pendulum-v1"], "budget": 16384, "evaluations": 1, "checkpoints": 4, "eval_episodes": 1,
            "runs": [{"algo": "gr2po", "config": "default", "seeds": [3]}]}  # fmt: skip
    suite = load_suites(_suites_file(tmp_path, {"reseed": spec}))["reseed"]
    spy = _CheckpointSpy(monkeypatch, lambda trainer, timesteps: timesteps)
    run = Run("reseed", "Pendulum-v1", "gr2po", "default", 3, 16384)
    spy.killed_and_resumed(suite, run, tmp_path / "run", kill_after=1)
    assert len(resets) == 2  # one reset per attempt (Pendulum's episodes end by truncation, auto-reset inside step)
    assert not np.allclose(resets[0], resets[1])  # the resumed attempt's opening states are its own
    assert th.initial_seed() == 3 + 4096  # and so is its torch (and numpy, noise) seed: the checkpoint's transitions


def _fake_clock(monkeypatch, update_s: float = 0.0) -> None:
    """
    The benchmark's clocks made exact: each step of the 16 envs takes 1/64 s (1,024 transitions a second) at half
    a core (CPU seconds half the wall's), each evaluation 100 s and each checkpoint 10 s of a whole core, each
    update ``update_s`` (in training seconds; 0: an update takes no time).
    """
    import types

    from sb3_gr2po import GR2PO
    from sb3_gr2po.benchmark import training
    from sb3_gr2po.benchmark.training import BenchmarkCallback, RunTrainer

    clock, cpu = [0.0], [0.0]  # the wall clock and the process's CPU clock
    monkeypatch.setattr(training, "time", types.SimpleNamespace(monotonic=lambda: clock[0], process_time=lambda: cpu[0]))

    def costs(method, seconds, cpu_seconds):
        def timed(*args, **kwargs):
            clock[0] += seconds
            cpu[0] += cpu_seconds
            return method(*args, **kwargs)

        return timed

    monkeypatch.setattr(BenchmarkCallback, "_on_step", costs(BenchmarkCallback._on_step, 1 / 64, 1 / 128))
    monkeypatch.setattr(RunTrainer, "_evaluate", costs(RunTrainer._evaluate, 100.0, 100.0))
    monkeypatch.setattr(RunTrainer, "checkpoint", costs(RunTrainer.checkpoint, 10.0, 10.0))
    monkeypatch.setattr(GR2PO, "train", costs(GR2PO.train, update_s, update_s / 2))


def test_a_wall_clock_evaluation_due_during_an_update_survives_a_kill_at_the_next_checkpoint(tmp_path, monkeypatch):
    """
    Rollouts of 4 s and updates of 5 s: the evaluation due at 16 s falls inside the second update (13-18 s), and
    the checkpoint at the next rollout's start (due at 16 s too) is taken before it is made. Killed there, the run
    used to resume its evaluations after the checkpoint's seconds, and the 16 s evaluation was never made; killed
    at any checkpoint, it makes the unbroken run's evaluations.
    """
    from sb3_gr2po.benchmark.configs import Run
    from sb3_gr2po.benchmark.training import RunTrainer

    spec = {"envs": ["Pendulum-v1"], "budget": 10_000_000, "wall_clock_s": 32, "evaluations": 2, "checkpoints": 8,
            "eval_episodes": 1, "runs": [{"algo": "gr2po", "config": "default", "seeds": [3]}]}  # fmt: skip
    suite = load_suites(_suites_file(tmp_path, {"clock": spec}))["clock"]
    _fake_clock(monkeypatch, update_s=5.0)
    spy = _CheckpointSpy(monkeypatch, lambda trainer, timesteps: (trainer.wall_s(), len(trainer.curve)))
    run = Run("clock", "Pendulum-v1", "gr2po", "default", 3, 10_000_000)
    unbroken = RunTrainer(suite, run, tmp_path / "run")
    unbroken.train()
    checkpoints = list(spy.entries)
    # the race: a checkpoint past 16 s holding only the step-0 evaluation
    assert any(seconds >= 16.0 and points == 1 for seconds, points in checkpoints)
    assert [float(point["wall_s"]) // 16 for point in unbroken.curve] == [0.0, 1.0, 2.0]
    for kill_after in range(1, len(checkpoints)):
        resumed, _ = spy.killed_and_resumed(suite, run, tmp_path / f"killed-{kill_after}", kill_after=kill_after)
        assert [float(point["wall_s"]) // 16 for point in resumed.curve] == [0.0, 1.0, 2.0], kill_after


def test_a_wall_clock_suite_checkpoints_and_resumes_on_its_seconds(tmp_path, monkeypatch):
    """
    In a wall-clock suite both schedules count training seconds. A fake clock makes them exact: each
    step of the 16 envs takes 1/64 s (1,024 transitions a second), each evaluation 100 s and each
    checkpoint 10 s, which training seconds must leave out; checkpoints every 4 s, evaluations every
    16 s, a 32 s budget.
    """
    from sb3_gr2po.benchmark.configs import Run

    spec = {"envs": ["Pendulum-v1"], "budget": 10_000_000, "wall_clock_s": 32, "evaluations": 2, "checkpoints": 8,
            "eval_episodes": 1, "runs": [{"algo": "gr2po", "config": "default", "seeds": [3]}]}  # fmt: skip
    suite = load_suites(_suites_file(tmp_path, {"clock": spec}))["clock"]
    _fake_clock(monkeypatch)
    from sb3_gr2po.benchmark.training import RunTrainer

    # (transitions, the state's training seconds)
    spy = _CheckpointSpy(
        monkeypatch, lambda trainer, timesteps: (timesteps, json.loads(trainer.state_path.read_text())["wall_s"])
    )
    run = Run("clock", "Pendulum-v1", "gr2po", "default", 3, 10_000_000)
    trainer = RunTrainer(suite, run, tmp_path / "run")
    row = trainer.train()
    assert spy.entries == [(4096 * k, 4.0 * k) for k in range(1, 9)]  # every 4 s, whatever the 10M cap says
    assert [int(point["timesteps"]) for point in trainer.curve] == [0, 16384, 32768]  # every 16 s
    assert [float(point["wall_s"]) for point in trainer.curve] == [0.0, 16.0, 32.0]
    assert [point["cpu_s"] for point in trainer.curve] == [0.0, 8.0, 16.0]  # half of it; evaluations, checkpoints left out
    assert row["wall_s"] == 32.0 and row["fps"] == 1024.0  # stopped at its seconds, evaluations left out

    # killed after its 3rd checkpoint (12 s), it resumes at 12 s on both schedules
    resumed, row = spy.killed_and_resumed(suite, run, tmp_path / "again", kill_after=3)
    assert row["wall_s"] == 32.0
    assert spy.entries == [(4096 * k, 4.0 * k) for k in range(1, 9)]
    assert [int(point["timesteps"]) for point in resumed.curve] == [0, 16384, 32768]
    assert [point["cpu_s"] for point in resumed.curve] == [0.0, 8.0, 16.0]  # carried over the kill by the state


def test_an_off_policy_run_does_not_resume_without_its_replay_buffer(tmp_path, monkeypatch):
    """SAC resumed on an empty buffer past learning_starts would train on nothing and write a normal-looking row."""
    from sb3_gr2po.benchmark.training import RunTrainer

    suite, run = _one_run(tmp_path, "offpolicy", "sac", "zoo", 600, checkpoints=2)
    run_dir = tmp_path / "run"
    _CheckpointSpy(monkeypatch, lambda trainer, timesteps: timesteps).killed(suite, run, run_dir, kill_after=1)
    (buffer,) = run_dir.glob("checkpoint-*/replay_buffer.pkl")
    buffer.unlink()
    with pytest.raises(RuntimeError, match=r"no replay_buffer\.pkl, which an off-policy run needs to resume"):
        RunTrainer(suite, run, run_dir).train()


def test_a_reported_point_can_be_re_run_on_a_fresh_seed(tmp_path):
    """
    `--fresh-seeds` runs each entry on those seeds it does not list (a re-check); the report keeps such
    rows out of the table and sets each next to the listed seeds' spread. Seeds and selections that
    match nothing are refused, naming the options.
    """
    runs = [{"algo": "gr2po", "config": "default", "seeds": [1, 2]}, {"algo": "gr2po", "config": "short", "seeds": [1]}]
    spec = {"envs": ["Pendulum-v1"], "budget": 4096, "evaluations": 1, "checkpoints": 1, "eval_episodes": 1, "runs": runs}
    suites = _suites_file(tmp_path, {"recheck": spec})
    data = yaml.safe_load(suites.read_text())
    data["configs"]["gr2po"]["short"] = {"like": ["gr2po", "default"], "hyperparams": {"n_steps": 64}}
    suites.write_text(yaml.safe_dump(data))
    suite, results = load_suites(suites)["recheck"], tmp_path / "results"
    # the runner finds a queued run by its id whatever its seed (a machine sharing the queue, too)
    for run in suite.runs() + suite.fresh_runs([2, 5]):
        assert suite.run_of(run.run_id) == run
    assert suite.run_of("Pendulum-v1__gr2po__default__seed5__999") is None  # not the suite's budget
    assert [(run.config, run.seed) for run in suite.fresh_runs([2, 5])] == [("short", 2), ("default", 5), ("short", 5)]

    common = [
        "--results-dir",
        str(results),
        "--suites-file",
        str(suites),
        "run",
        "recheck",
        "--work-dir",
        str(tmp_path / "runs"),
    ]
    _benchmark(*common, "--jobs", "1", cwd=tmp_path)
    refusals = [
        (["--seeds", "5"], "--seeds [5]: not among suite 'recheck''s seeds [1, 2]; a seed of its own (a re-check) takes "
                           "--fresh-seeds"),
        (["--fresh-seeds", "1", "--only", "gr2po/default"],
         "nothing of suite 'recheck' matches --fresh-seeds [1] --only ['gr2po/default'] (an entry that lists a seed runs it "
         "with --seeds)"),
        (["--only", "gr2po/nope"], "suite 'recheck' has no --only gr2po/nope (its entries: gr2po/default gr2po/short)"),
        # one typo among good filters is refused too, before anything trains (it would drop silently)
        (["--only", "gr2po/default", "ppo/zooo", "--envs", "Pendulum-v1", "Pendulum-v0"],
         "suite 'recheck' has no --only ppo/zooo (its entries: gr2po/default gr2po/short); --envs Pendulum-v0 (its envs:"
         " Pendulum-v1)"),
    ]  # fmt: skip
    for extra, message in refusals:
        refused = _benchmark(*common, *extra, cwd=tmp_path, check=False)
        assert refused.returncode == 2 and message in refused.stderr, refused.stderr
    # seed 2: listed by default (done), not by short; with --seeds 1 as well: both kinds in one queue
    again = _benchmark(*common, "--seeds", "1", "--fresh-seeds", "2", "--jobs", "1", cwd=tmp_path)
    assert "2 of 3 runs already finished, 1 newly queued" in again.stdout, again.stdout
    again = _benchmark(*common, "--fresh-seeds", "5", "--only", "gr2po/default", "--jobs", "1", cwd=tmp_path)
    assert "0 of 1 runs already finished, 1 newly queued" in again.stdout  # the fresh seed only
    rows = {(row["config"], row["seed"]): row for row in read_rows(results / "recheck.csv")}
    assert sorted(rows) == [("default", 1), ("default", 2), ("default", 5), ("short", 1), ("short", 2)]

    out = tmp_path / "benchmark.md"
    _benchmark("--results-dir", str(results), "--suites-file", str(suites), "report", "--out", str(out), cwd=tmp_path)
    page = out.read_text()
    from sb3_gr2po.benchmark.report import _fmt, _mean_std

    listed = [rows["default", 1]["eval_return"], rows["default", 2]["eval_return"]]
    assert "Rows: 3 current, 2 on seeds their entry does not list (re-checks, below)." in page
    assert f"| Pendulum-v1 | gr2po/default | 2/2 | {_mean_std(listed)} |" in page  # the fresh seed not among them
    assert f"| Pendulum-v1 | gr2po/short | 1/1 | {_mean_std([rows['short', 1]['eval_return']])} |" in page
    extent = f"{_fmt(min(listed))} to {_fmt(max(listed))}"
    assert (
        f"| Pendulum-v1 | gr2po/default | 5 | {_fmt(rows['default', 5]['eval_return'])} | {_mean_std(listed)} | {extent} |"
        in page
    )


def test_two_workers_share_one_queue(tmp_path):
    """Two 'machines' (own results and work folders) on one sqlite storage: each run trained once."""
    suites = _suites_file(
        tmp_path,
        {
            "shared": {
                "envs": ["Pendulum-v1"],
                "budget": 8192,
                "evaluations": 2,
                "checkpoints": 2,
                "eval_episodes": 2,
                "runs": [{"algo": "gr2po", "config": "default", "seeds": [1, 2, 3, 4]}],
            }
        },
    )
    storage = f"sqlite:///{tmp_path / 'queue.db'}"
    workers = []
    for name in ("a", "b"):
        args = ["--suites-file", str(suites), "--results-dir", str(tmp_path / name / "results"), "run", "shared"]
        args += ["--work-dir", str(tmp_path / name / "runs"), "--jobs", "1", "--storage", storage]
        workers.append((args, subprocess.Popen([sys.executable, "-m", "sb3_gr2po.benchmark", *args], cwd=tmp_path,
                                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)))  # fmt: skip
    for _, worker in workers:
        output = worker.communicate(timeout=600)[0]
        assert worker.returncode == 0, output
    trained = {path.parent.name: path.parts[-5] for path in tmp_path.glob("*/runs/shared/*/result.json")}
    assert len(trained) == 4 and len(list(tmp_path.glob("*/runs/shared/*/result.json"))) == 4  # no run twice
    assert len(set(trained.values())) == 2  # and both workers took part
    for args, _ in workers:  # a worker with nothing left to run copies the other's rows from the storage
        _benchmark(*args, cwd=tmp_path)
    for name in ("a", "b"):
        assert sorted(row["seed"] for row in read_rows(tmp_path / name / "results" / "shared.csv")) == [1, 2, 3, 4]


def test_a_run_whose_folder_another_runner_holds_is_not_trained_twice(tmp_path):
    """Two runners of one suite on one work dir without a shared storage each queue every run: the one that finds
    a run's folder locked leaves it to the other (no second training on the same checkpoints, no row)."""
    import fcntl

    spec = {"envs": ["Pendulum-v1"], "budget": 2048, "evaluations": 1, "checkpoints": 1, "eval_episodes": 1,
            "runs": [{"algo": "gr2po", "config": "default", "seeds": [1, 2]}]}  # fmt: skip
    suites = _suites_file(tmp_path, {"locked": spec})
    results, runs = tmp_path / "results", tmp_path / "runs"
    held = runs / "locked" / ".Pendulum-v1__gr2po__default__seed1__2048.lock"
    held.parent.mkdir(parents=True)
    with open(held, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)  # "the other runner" trains seed 1
        out = _benchmark("--results-dir", str(results), "--suites-file", str(suites), "run", "locked", "--work-dir",
                         str(runs), "--jobs", "1", cwd=tmp_path)  # fmt: skip
    assert [row["seed"] for row in read_rows(results / "locked.csv")] == [2]  # seed 1 left to its holder
    assert "is being trained by another runner" in out.stdout + out.stderr
    assert not (runs / "locked" / "Pendulum-v1__gr2po__default__seed1__2048").exists()  # its folder untouched
    again = _benchmark("--results-dir", str(results), "--suites-file", str(suites), "run", "locked", "--work-dir",
                       str(runs), "--jobs", "1", cwd=tmp_path)  # fmt: skip  # released: the next runner trains it
    assert sorted(row["seed"] for row in read_rows(results / "locked.csv")) == [1, 2], again.stdout


def test_two_runners_on_one_work_dir_train_each_run_once(tmp_path):
    """Two runners of one suite on one work dir, no shared storage, started together: each queues both runs and
    pops them in the same order. Whichever takes a run first trains it; the other finds it locked, or finished
    since it was queued, and leaves it. Two trainings in all, whatever the timing."""
    spec = {"envs": ["Pendulum-v1"], "budget": 4096, "evaluations": 1, "checkpoints": 1, "eval_episodes": 1,
            "runs": [{"algo": "gr2po", "config": "default", "seeds": [1, 2]}]}  # fmt: skip
    suites = _suites_file(tmp_path, {"pair": spec})
    args = ["--suites-file", str(suites), "--results-dir", str(tmp_path / "results"), "run", "pair"]
    args += ["--work-dir", str(tmp_path / "runs"), "--jobs", "1", "--no-progress"]
    runners = [subprocess.Popen([sys.executable, "-m", "sb3_gr2po.benchmark", *args], cwd=tmp_path,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True) for _ in range(2)]  # fmt: skip
    outputs = [runner.communicate(timeout=600)[0] for runner in runners]
    assert [runner.returncode for runner in runners] == [0, 0], outputs
    trained = [line for output in outputs for line in output.splitlines() if "Pendulum-v1 gr2po/default seed" in line]
    assert len(trained) == 2 and {line.split(" seed ")[1][0] for line in trained} == {"1", "2"}, outputs
    assert sorted(row["seed"] for row in read_rows(tmp_path / "results" / "pair.csv")) == [1, 2]


_POP_ALL = """
import json, pathlib, sys, time
import optuna
from sb3_gr2po.common.optuna_storage import create_study, rdb_storage
optuna.logging.set_verbosity(optuna.logging.ERROR)
study = create_study(study_name="queue", storage=rdb_storage(sys.argv[1], 60, 300, 1), load_if_exists=True)
pathlib.Path(sys.argv[2] + ".ready").touch()
while not pathlib.Path(sys.argv[3]).exists():  # both start popping at once, however slow each one's start was
    time.sleep(0.01)
popped = []
while (trial := study.ask()).user_attrs.get("run") is not None:  # ask() pops a queued trial while there is one
    popped.append(trial.user_attrs["run"])
    study.tell(trial, 0.0)
study.tell(trial, state=optuna.trial.TrialState.PRUNED)
print(json.dumps(popped))
"""


def test_two_processes_never_pop_the_same_queued_trial_from_sqlite(tmp_path):
    """
    The runner's queue on SQLite. Without ``BEGIN IMMEDIATE`` both processes read a trial WAITING and
    both set it RUNNING (with 200 queued trials, in 4 of 4 tries here): CI saw two workers train one run,
    and the second crash on telling it.
    """
    from sb3_gr2po.common.optuna_storage import create_study, rdb_storage

    url = f"sqlite:///{tmp_path / 'queue.db'}"
    study = create_study(study_name="queue", storage=rdb_storage(url, 60, 300, 1))
    for run in range(200):
        study.enqueue_trial({}, user_attrs={"run": run})
    go = tmp_path / "go"
    workers = [subprocess.Popen([sys.executable, "-c", _POP_ALL, url, str(tmp_path / f"worker{k}"), str(go)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for k in range(2)]  # fmt: skip
    deadline = time.monotonic() + 120
    while not all((tmp_path / f"worker{k}.ready").exists() for k in range(2)) and time.monotonic() < deadline:
        time.sleep(0.05)
    go.touch()
    outputs = [worker.communicate(timeout=300) for worker in workers]
    assert [worker.returncode for worker in workers] == [0, 0], [err for _, err in outputs]
    popped = [json.loads(out) for out, _ in outputs]
    assert sorted(popped[0] + popped[1]) == list(range(200))  # each queued trial popped by exactly one process
    assert popped[0] and popped[1]  # and both popped: they did race


def test_a_wall_clock_suite_trains_for_its_seconds_not_its_budget(tmp_path):
    suites = _suites_file(
        tmp_path,
        {
            "clock": {
                "envs": ["Pendulum-v1"],
                "budget": 10_000_000,  # a cap it never reaches
                "wall_clock_s": 6,
                "evaluations": 3,
                "checkpoints": 2,
                "eval_episodes": 1,
                "runs": [{"algo": "gr2po", "config": "short-rollouts", "seeds": [42]}],
            }
        },
    )
    data = yaml.safe_load(suites.read_text())  # small rollouts: the callback sees the clock often
    data["configs"]["gr2po"]["short-rollouts"] = {
        "like": ["gr2po", "default"],
        "hyperparams": {"n_steps": 16, "batch_size": 256},
    }
    suites.write_text(yaml.safe_dump(data))
    results = tmp_path / "results"
    _benchmark("--results-dir", str(results), "--suites-file", str(suites), "run", "clock", "--work-dir",
               str(tmp_path / "runs"), "--jobs", "1", cwd=tmp_path)  # fmt: skip
    (row,) = read_rows(results / "clock.csv")
    assert row["timesteps"] == 10_000_000  # the run's key: its cap
    assert 6.0 <= row["wall_s"] < 9.0  # trained its seconds (evaluations excluded), then stopped
    with open(results / "curves" / "clock" / "Pendulum-v1__gr2po__short-rollouts__seed42__10000000.csv") as file:
        curve = list(csv.DictReader(file))
    reached = int(curve[-1]["timesteps"])
    assert 0 < reached < 10_000_000 and reached == pytest.approx(row["fps"] * row["wall_s"], rel=0.02)
    # evaluations spread over the seconds (every 2 s), not over the (unreached) budget
    seconds = [float(point["wall_s"]) for point in curve]
    assert len(curve) >= 4 and seconds == sorted(seconds) and all(b - a < 4.0 for a, b in itertools.pairwise(seconds))
    # The report states the wall-clock budget and the time to reach a return, from the curve.
    out = tmp_path / "docs" / "benchmark.md"
    _benchmark("--results-dir", str(results), "--suites-file", str(suites), "report", "--out", str(out), cwd=tmp_path)
    page = out.read_text()
    assert "Budget: 6 s of training a run (evaluations excluded; at most 10,000,000 transitions)" in page
    line = next(line for line in page.splitlines() if line.startswith("| Pendulum-v1 | gr2po/short-rollouts | 1/1 |"))
    assert line.endswith(f"| {reached:,} |")  # the transitions it reached in its seconds, from its curve
    evaluations = [float(point["eval_return"]) for point in curve]
    target = evaluations[0] + 0.5 * (row["eval_return"] - evaluations[0])
    if row["eval_return"] > evaluations[0]:  # it learned something in 6 s: a target exists
        at = next(i for i, p in enumerate(curve) if float(p["eval_return"]) >= target)
        (t0, r0), (t1, r1) = ((float(curve[i]["wall_s"]), float(curve[i]["eval_return"])) for i in (max(at - 1, 0), at))
        first = t1 if at == 0 else t0 + (target - r0) / (r1 - r0) * (t1 - t0)  # linear between the two evaluations
        from sb3_gr2po.benchmark.report import _fmt

        assert "**Time to reach a return**" in page and f"| {_fmt(target)} | {_fmt(first)} s (1/1) |" in page, page


def test_a_neutral_new_argument_at_its_default_keeps_the_hash():
    resolved = resolve_config("gr2po", "log-std-1", "Hopper-v5")
    assert resolved["hyperparams"]["group_by"] == "rollout_index"
    without = copy.deepcopy(resolved)
    del without["hyperparams"]["group_by"]  # as resolved before the argument existed
    assert config_hash(without) == config_hash(resolved) == "dd89c6c2128d"  # the hash of its committed rows
    other = copy.deepcopy(resolved)
    other["hyperparams"]["group_by"] = "episode_step"
    assert config_hash(other) != config_hash(resolved)


def test_the_relative_initial_noise_is_hashed_where_a_configuration_relies_on_it(monkeypatch):
    """log_std_init=None scales a factor the policy's signature does not show: changing that factor changes the hash
    of every configuration whose runs use it, and of no other; at the factor the rows ran with, the hashes are the
    committed rows'."""
    from sb3_gr2po.gr2po import policies

    cases = (
        ("gr2po", "constructor-defaults", "Hopper-v5"),  # relies on it
        ("grpo", "shipped", "Hopper-v5"),  # relies on it too (the same policy)
        ("gr2po", "constructor-std-0.5", "Hopper-v5"),  # policy_kwargs=dict(log_std_init=...): an absolute std
        ("gr2po", "constructor-defaults", "CartPole-v1"),  # a discrete action space: no Gaussian
        ("ppo", "sb3-defaults", "Hopper-v5"),  # another policy
    )
    before = [config_hash(resolve_config(*case)) for case in cases]
    assert policies.RELATIVE_LOG_STD_INIT == -1.0 and before[0] == "fe454aa0c1d0"  # defaults-1m's committed rows
    monkeypatch.setattr(policies, "RELATIVE_LOG_STD_INIT", math.log(0.5))
    after = [config_hash(resolve_config(*case)) for case in cases]
    assert [a != b for a, b in zip(after, before, strict=True)] == [True, True, False, False, False]


def test_normalize_observations_is_hashed_as_the_run_decides_it():
    """ "auto" enters the hash as decided: True only where nothing normalises the observations."""
    default = resolve_config("gr2po", "default", "Hopper-v5")  # EnvPool + VecNormalize(norm_obs=True)
    assert default["hyperparams"]["normalize_observations"] is False
    assert config_hash(default) == "b7bf7bf2155b"  # the hash of mujoco-1m's committed gr2po/default rows
    constructor = resolve_config("gr2po", "constructor-defaults", "Hopper-v5")  # 16 gymnasium envs, no VecNormalize
    assert constructor["hyperparams"]["normalize_observations"] is True
    raw = resolve_config("gr2po", "constructor-raw-obs", "Hopper-v5")
    assert raw["hyperparams"]["normalize_observations"] is False
    # what constructor-defaults' rows ran before the option: the same settings, the same hash, so they carry its name
    assert config_hash(raw) == "cc9aa796af92" != config_hash(constructor)
    own = resolve_config("gr2po", "constructor-policy-obs-norm", "Hopper-v5")  # names the extractor itself
    assert own["hyperparams"]["normalize_observations"] is False
    assert resolve_config("gr2po", "constructor-defaults", "CartPole-v1")["hyperparams"]["normalize_observations"] is True


def test_time_to_reach_a_return_from_hand_made_curves(tmp_path):
    from sb3_gr2po.benchmark.configs import Run
    from sb3_gr2po.benchmark.report import SuiteResults, load_table, time_to_reach_table

    runs = [
        {"algo": "gr2po", "config": "default", "seeds": [1, 2]},
        {"algo": "ppo", "config": "same-sampler", "seeds": [1, 2, 3]},
    ]
    clock = {"envs": ["Hopper-v5", "Walker2d-v5", "HalfCheetah-v5"], "budget": 1000, "wall_clock_s": 60, "runs": runs}
    suites = _suites_file(tmp_path, {"clock": clock})
    suite = load_suites(suites)["clock"]
    results = tmp_path / "results"
    # untrained return 0 everywhere; best mean final return 100 (gr2po) -> target 50
    curves = {
        ("Hopper-v5", "gr2po", "default", 1): [(0, 0.0), (10, 40.0), (20, 60.0), (30, 100.0)],  # 50 at 15 s (40 -> 60)
        ("Hopper-v5", "gr2po", "default", 2): [(0, 0.0), (15, 60.0), (30, 100.0)],  # at 12.5 s (50/60 of the way to 15 s)
        ("Hopper-v5", "ppo", "same-sampler", 1): [(0, 0.0), (30, 45.0)],  # never
        ("Hopper-v5", "ppo", "same-sampler", 2): [(0, 0.0), (20, 40.0), (30, 60.0)],  # at 25 s
        ("Walker2d-v5", "gr2po", "default", 1): [(0, 0.0), (10, 40.0), (20, 60.0), (30, 100.0)],  # ppo: none yet
        ("HalfCheetah-v5", "gr2po", "default", 1): [(0, 50.0), (30, 20.0)],  # ends below where it started
    }
    # CPU seconds per training second at the end of each run (0.1 before: the check reads the last point):
    # gr2po's seed 2 shared its core; ppo's seed 1 is an older curve (no cpu_s), its seed 2 had 2 threads
    share = {("gr2po", 1): 0.95, ("gr2po", 2): 0.5, ("ppo", 1): None, ("ppo", 2): 0.5}
    for (env, algo, config, seed), points in curves.items():
        row = _row(env=env, algo=algo, config=config, seed=seed, timesteps=1000, eval_return=points[-1][1], wall_s=60.0)
        row["config_hash"] = config_hash(resolve_config(algo, config, env, suites))
        row["machine"] = f"x86_64; 2 cores; {2 if (algo, seed) == ('ppo', 2) else 1} thread(s) per run"
        if (algo, seed) == ("ppo", 2):  # resumed on a second machine with 1 thread: it still had 2 for a while
            row["machine"] = f"x86_64; 2 cores; 1 thread(s) per run > {row['machine']}"
        run_id = Run("clock", env, algo, config, seed, 1000).run_id
        curve = [{"timesteps": 10 * i, "wall_s": t, "train_return": r, "eval_return": r, "eval_std": 0.0}
                 for i, (t, r) in enumerate(points)]  # fmt: skip
        if share[algo, seed] is not None:
            for point in curve:
                point["cpu_s"] = (share[algo, seed] if point is curve[-1] else 0.1) * point["wall_s"]
        record_run(results, "clock", run_id, row, curve, row["config_hash"])
    table = time_to_reach_table(SuiteResults(suite, results))
    assert table[0] == "| env | target return | gr2po/default | ppo/same-sampler |"
    # gr2po: the median of 15 s and 12.5 s; ppo: of 25 s and never, so later than the budget (its seed 3 not run yet)
    assert table[2] == "| Hopper-v5 | 50.0 | 13.8 s (2/2) | > 60.0 s (1/2, 1 to run) |"
    assert table[3] == "| Walker2d-v5 | 50.0 | 15.0 s (1/1, 1 to run) | not run yet (3 to run) |"
    assert table[4:] == ["", "No target where no entry's mean final return is above the untrained policies' (their "
                         "curves' first evaluations): HalfCheetah-v5 (untrained 50.0, best final mean 20.0)."]  # fmt: skip
    load = load_table(SuiteResults(suite, results))
    assert load[2:] == [
        "| Hopper-v5 | gr2po/default | 0.95, 0.50 | seed 2 |",
        "| Walker2d-v5 | gr2po/default | 0.95 | none |",
        "| HalfCheetah-v5 | gr2po/default | 0.95 | none |",
    ]


def test_the_best_entry_for_the_same_seconds_from_hand_made_rows(tmp_path):
    """The wall-clock question, per task: which entry ends highest for the same seconds and by how much, with
    Welch's p against the next; nothing is named while a listed seed is missing."""
    from sb3_gr2po.benchmark.configs import Run
    from sb3_gr2po.benchmark.report import SuiteResults, best_entry_table

    runs = [
        {"algo": "gr2po", "config": "default", "seeds": [1, 2, 3]},
        {"algo": "ppo", "config": "same-sampler", "seeds": [1, 2, 3]},
        {"algo": "random", "config": "uniform", "seeds": [1]},  # not a learner: never the best
    ]
    clock = {"envs": ["Hopper-v5", "Walker2d-v5", "HalfCheetah-v5", "Ant-v5"], "budget": 1000, "wall_clock_s": 60,
             "runs": runs}  # fmt: skip
    suites = _suites_file(tmp_path, {"clock": clock})
    suite = load_suites(suites)["clock"]
    results = tmp_path / "results"
    final = {
        "Hopper-v5": {"gr2po": [100.0, 110.0, 120.0], "ppo": [50.0, 60.0, 70.0], "random": [500.0]},
        "Walker2d-v5": {"gr2po": [10.0, 20.0, 30.0], "ppo": [0.0, 10.0, 20.0]},  # t = 10 / sqrt(200 / 3), df 4
        "HalfCheetah-v5": {"gr2po": [10.0, 20.0, 30.0], "ppo": [5.0, 6.0]},  # ppo's seed 3 not run yet
        "Ant-v5": {"gr2po": [30.0, 31.0, 32.0], "ppo": [10.0, 11.0, 12.0]},  # both below where they started (40)
    }
    for env, by_algo in final.items():
        for algo, returns in by_algo.items():
            config = {"gr2po": "default", "ppo": "same-sampler", "random": "uniform"}[algo]
            for seed, value in enumerate(returns, start=1):
                row = _row(env=env, algo=algo, config=config, seed=seed, timesteps=1000, eval_return=value, wall_s=60.0)
                row["config_hash"] = config_hash(resolve_config(algo, config, env, suites))
                start = 40.0 if env == "Ant-v5" else 0.0
                curve = [
                    {"timesteps": steps, "wall_s": seconds, "train_return": r, "eval_return": r, "eval_std": 0.0}
                    for steps, seconds, r in [(0, 0.0, start), (1000, 60.0, value)]
                ]
                run_id = Run("clock", env, algo, config, seed, 1000).run_id
                record_run(results, "clock", run_id, row, None if algo == "random" else curve, row["config_hash"])
    table = best_entry_table(SuiteResults(suite, results))
    assert table[2:] == [
        # 110 - 60 = 50, 110 / 60 = 1.83; t = 50 / sqrt(100 / 3 + 100 / 3) = 6.12 on 4 degrees of freedom: p = 0.0036
        "| Hopper-v5 | gr2po/default (110 ± 10.0) | ppo/same-sampler (60.0 ± 10.0) | 50.0 | 1.83 | 0.0036 | "
        "gr2po/default ahead |",
        "| Walker2d-v5 | gr2po/default (20.0 ± 10.0) | ppo/same-sampler (10.0 ± 10.0) | 10.0 | 2.00 | 0.29 | not separated |",
        "| HalfCheetah-v5 | | | | | | under way (5 of 6 runs) |",
        "| Ant-v5 | gr2po/default (31.0 ± 1.0) | ppo/same-sampler (11.0 ± 1.0) | 20.0 | 2.82 | < 0.001 | "
        "gr2po/default ahead; no entry above the untrained policies (40.0) |",
    ]


def test_a_wall_clock_suite_s_rows_of_other_seconds_are_not_its_runs(tmp_path):
    """A row's key holds a wall-clock run's cap, not its seconds: rows of a suite whose wall_clock_s was changed
    would pass for its runs. The report leaves them out, and the runner refuses to start (their runs' new rows
    could never be recorded under the same key) and says what to do."""
    from sb3_gr2po.benchmark.configs import Run
    from sb3_gr2po.benchmark.report import SuiteResults

    spec = {"envs": ["Pendulum-v1"], "budget": 100_000, "wall_clock_s": 60, "evaluations": 1, "eval_episodes": 1,
            "runs": [{"algo": "gr2po", "config": "default", "seeds": [1, 2, 3, 4]},
                     {"algo": "random", "config": "uniform", "seeds": [1]}]}  # fmt: skip
    suites = _suites_file(tmp_path, {"clock": spec})
    suite = load_suites(suites)["clock"]
    results = tmp_path / "results"
    current = config_hash(resolve_config("gr2po", "default", "Pendulum-v1", suites))
    # seed 1: its 60 s (one rollout past); seed 2: 30 s and seed 4: 100 s, runs of other budgets; seed 3: stopped at
    # its cap. The random policy is evaluated, never trained: no seconds at all, and a row of the suite all the same.
    for seed, wall_s, fps in [(1, 60.4, 100.0), (2, 30.0, 100.0), (3, 20.0, 5000.0), (4, 100.0, 100.0)]:
        row = _row(env="Pendulum-v1", seed=seed, timesteps=100_000, wall_s=wall_s, fps=fps, config_hash=current)
        row["machine"] = "box B; 1 thread(s) per run" if seed == 3 else "box A; 1 thread(s) per run"
        record_run(results, "clock", Run("clock", "Pendulum-v1", "gr2po", "default", seed, 100_000).run_id, row, None, current)
    uniform = config_hash(resolve_config("random", "uniform", "Pendulum-v1", suites))
    row = _row(env="Pendulum-v1", algo="random", config="uniform", seed=1, timesteps=100_000, wall_s=0.0, fps=0.0)
    row.update(config_hash=uniform, machine="box A; 1 thread(s) per run")
    record_run(results, "clock", Run("clock", "Pendulum-v1", "random", "uniform", 1, 100_000).run_id, row, None, uniform)
    read = SuiteResults(suite, results)
    assert [row["seed"] for row in read.rows[("Pendulum-v1", "gr2po", "default")]] == [1, 3] and read.foreign == 2
    assert [row["seed"] for row in read.rows[("Pendulum-v1", "random", "uniform")]] == [1]
    refused = _benchmark("--results-dir", str(results), "--suites-file", str(suites), "run", "clock", "--work-dir",
                         str(tmp_path / "runs"), cwd=tmp_path, check=False)  # fmt: skip
    assert refused.returncode == 2, refused.stdout + refused.stderr
    refusal = "suite 'clock' now trains 60 s a run, but its CSV holds runs of 100 s, 30 s: give the new budget a suite"
    assert refusal in refused.stderr
    assert not (tmp_path / "runs").exists()  # nothing trained
    listed = _benchmark("--results-dir", str(results), "--suites-file", str(suites), "list", cwd=tmp_path, check=False)
    assert listed.returncode == 2 and refusal in listed.stderr  # list says it too, without a traceback
    # the two current rows came from two machines: the page says so, since their seconds do not compare
    from sb3_gr2po.benchmark.report import write_report

    page = write_report([suite], results, tmp_path / "docs" / "benchmark.md").read_text()
    assert "Rows: 3 current, 2 left out because the suite no longer has their env/configuration/budget." in page
    machines = "(rows: 2 on `box A; 1 thread(s) per run`; 1 on `box B; 1 thread(s) per run`)"
    assert f"**Rows from 2 machine descriptions** {machines}" in page


def test_the_aggregate_table_is_the_same_whatever_numpy_s_global_generator_did():
    """rliable resamples with np.random.choice (the global generator): the table must not depend on it."""
    import numpy as np

    from sb3_gr2po.benchmark.report import aggregate_table

    rng = np.random.default_rng(0)
    scores = {"a/x": rng.normal(0.5, 0.2, (5, 4)), "b/y": rng.normal(0.8, 0.3, (5, 4))}
    np.random.seed(1)
    first = aggregate_table(scores)
    np.random.seed(2)
    after = np.random.random()
    np.random.seed(2)
    assert aggregate_table(scores) == first
    assert np.random.random() == after  # the caller's global state is put back
    # nor on the other entries: b/y's interval is the same alone, after a/x, or after an entry of another shape
    alone = aggregate_table({"b/y": scores["b/y"]})[2]
    assert first[3] == alone == aggregate_table({"c/z": rng.normal(0, 1, (3, 4)), "b/y": scores["b/y"]})[3]


def test_one_run_per_task_has_no_confidence_interval():
    """Resampling a single run per task returns that run: the bootstrap's interval is the point, which would read
    as certainty. The table gives the estimate and says there is no interval."""
    scores = {
        "one/seed": np.array([[0.2, 0.4, 0.6, 0.8]]),
        "two/seeds": np.array([[0.2, 0.4, 0.6, 0.8], [0.3, 0.5, 0.7, 0.9]]),
    }
    lines = aggregate_table(scores)
    assert lines[2] == "| one/seed | 1 | 0.50 [no CI: 1 run] | 0.50 [no CI: 1 run] |"
    low, high = (float(x) for x in lines[3].split("|")[3].split("[")[1].rstrip("] ").split(","))
    assert low < 0.55 < high  # with two, a real interval around the IQM of 0.2..0.9


def test_the_noise_s_control_cost_is_its_closed_form_and_a_monte_carlo_estimate():
    """E[clip(σZ, -1, 1)²] by formula, by sampling, and as Ant-v5 charges it (0.5 Σ a² over 8 joints)."""
    from sb3_gr2po.benchmark.action_cost import expected_clipped_square, measure

    samples = np.random.default_rng(0).standard_normal(2_000_000)
    for std in (0.1, 0.37, 1.0, 3.0):
        assert expected_clipped_square(std) == pytest.approx(np.mean(np.clip(std * samples, -1, 1) ** 2), abs=2e-3)
    assert expected_clipped_square(1e-3) == pytest.approx(1e-6, rel=1e-3)  # no clipping: σ²
    assert expected_clipped_square(1e3) == pytest.approx(1.0, abs=1e-3)  # always clipped: 1
    row = measure("Ant-v5", std=1.0, steps=3000, seed=0)
    assert row["ctrl_cost_weight"] == 0.5 and row["steps"] >= 3000 and row["episodes"] >= 1
    # the env's own reward_ctrl, averaged over the steps, is minus the closed form (within sampling error)
    assert -row["per_step"]["reward_ctrl"] == pytest.approx(row["ctrl_cost_closed_form"], rel=0.03)
    assert row["ctrl_cost_closed_form"] == pytest.approx(0.5 * 8 * 0.5161, rel=1e-3)  # E[clip(Z)²] = 0.5161


def test_threads_per_run_default_to_the_cores_shared_among_the_jobs_or_as_given(tmp_path, monkeypatch):
    from sb3_gr2po.benchmark.runner import SuiteRunner

    suite = load_suites()["smoke"]
    monkeypatch.setattr(os, "cpu_count", lambda: 8)
    assert SuiteRunner(suite, tmp_path, tmp_path, jobs=2).threads == 4
    assert SuiteRunner(suite, tmp_path, tmp_path, jobs=16).threads == 1
    assert SuiteRunner(suite, tmp_path, tmp_path, jobs=1, threads_per_run=1).threads == 1  # a second runner beside it
    refused = _benchmark("run", "smoke", "--threads", "0", cwd=tmp_path, check=False)
    assert refused.returncode == 2 and "--threads must be >= 1, got 0" in refused.stderr


def test_a_changed_policy_default_leaves_the_configurations_that_set_it_current():
    """log_std_init's default changed: rows of configs that set it themselves keep their hash, the others do not."""
    from torch import nn

    from sb3_gr2po.benchmark.configs import SUPERSEDED_POLICY_DEFAULTS, parse_policy_kwargs

    parsed = parse_policy_kwargs("dict(net_arch=[64, 64], activation_fn=nn.ReLU, log_std_init=-1.0)")
    assert parsed == {"net_arch": [64, 64], "activation_fn": nn.ReLU, "log_std_init": -1.0}
    assert parse_policy_kwargs(None) is None
    assert SUPERSEDED_POLICY_DEFAULTS == {"log_std_init": 0.0}
    sets_it, uses_it = (resolve_config("gr2po", config, "Hopper-v5") for config in ("log-std-1", "default"))
    for resolved in (sets_it, uses_it):
        assert resolved["policy_defaults"]["log_std_init"] is None  # the default as shipped
    earlier = {key: {**value, "log_std_init": 0.0} if key == "policy_defaults" else value for key, value in sets_it.items()}
    assert config_hash(earlier) == config_hash(sets_it)  # the default it never used does not matter
    earlier = {key: {**value, "log_std_init": 0.0} if key == "policy_defaults" else value for key, value in uses_it.items()}
    assert config_hash(earlier) != config_hash(uses_it)  # the default it ran with does
    # and so with the committed rows: made before the change, with std 1 (default) and with log_std_init=-1
    rows = read_rows(Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "candidates-1m.csv")
    made = {(row["config"], row["config_hash"]) for row in rows if row["env"] == "Hopper-v5"}
    assert ("log-std-1", config_hash(sets_it)) in made
    assert ("default", config_hash(uses_it)) not in made and any(config == "default" for config, _ in made)


def test_an_entry_can_run_on_some_of_the_suite_s_envs(tmp_path):
    """``envs:`` in an entry (a trial tuned on one task): its runs, its table rows and its absence from the aggregate."""
    from sb3_gr2po.benchmark.report import SuiteResults, suite_section
    from sb3_gr2po.benchmark.runner import current_hashes, pending_runs

    envs = ["Hopper-v5", "Walker2d-v5"]
    runs = [
        {"algo": "random", "config": "uniform", "seeds": [1]},
        {"algo": "ppo", "config": "same-sampler", "seeds": [1]},
        {"algo": "gr2po", "config": "N-4", "seeds": [1, 2], "envs": ["Walker2d-v5"]},
    ]
    normalize = {"low": ["random", "uniform"], "high": ["ppo", "same-sampler"]}
    path = _suites_file(tmp_path, {"part": {"envs": envs, "budget": 1000, "runs": runs, "normalize": normalize}})
    suite = load_suites(path)["part"]
    assert suite.envs_of("gr2po", "N-4") == ("Walker2d-v5",) and suite.envs_of("ppo", "same-sampler") == tuple(envs)
    cells = [(run.env, run.algo, run.seed) for run in suite.runs()]
    assert cells == [
        ("Hopper-v5", "random", 1), ("Walker2d-v5", "random", 1), ("Hopper-v5", "ppo", 1), ("Walker2d-v5", "ppo", 1),
        ("Walker2d-v5", "gr2po", 1), ("Walker2d-v5", "gr2po", 2),
    ]  # fmt: skip
    assert ("Hopper-v5", "gr2po", "N-4") not in current_hashes(suite)
    results = tmp_path / "results"
    for run, value in zip(suite.runs(), [0.0, 0.0, 100.0, 200.0, 150.0, 350.0], strict=True):
        row = _row(env=run.env, algo=run.algo, config=run.config, seed=run.seed, timesteps=1000, eval_return=value)
        row["config_hash"] = config_hash(resolve_config(run.algo, run.config, run.env, path))
        record_run(results, "part", run.run_id, row, None, row["config_hash"])
    assert pending_runs(suite, results, suite.runs()) == []  # the Hopper cell the entry does not have is not pending
    page = "\n".join(suite_section(SuiteResults(suite, results), None, tmp_path))
    assert "| Walker2d-v5 | gr2po/N-4 | 2/2 |" in page and "| Hopper-v5 | gr2po/N-4 |" not in page
    # its normalised cell all the same, (mean(150, 350) - 0) / (200 - 0); and none for the low reference
    assert "| Walker2d-v5 | gr2po/N-4 | 2/2 | 250 ± 141 | 1.0 ± 0.0 | 3.0 | 4.0 | 1.25 |" in page
    assert "| Walker2d-v5 | random/uniform | 1/1 | 0.0 |  |  |  |  |" in page
    assert "gr2po/N-4: runs on Walker2d-v5 only" in page  # left out of the normalised aggregate, and said so
    out = _benchmark("--suites-file", str(path), "--results-dir", str(results), "list", "part", cwd=tmp_path)
    assert "gr2po/N-4: seeds [1, 2]: 2 of 2 finished" in out.stdout
    (tmp_path / "bad").mkdir()  # another file: suites files are read once per path
    bad = _suites_file(tmp_path / "bad", {"bad": {"envs": envs, "budget": 1000, "runs": [{**runs[2], "envs": ["Ant-v5"]}]}})
    with pytest.raises(ValueError, match=r"suite 'bad', gr2po/N-4: envs must be a non-empty subset of the suite's"):
        load_suites(bad)


def test_an_entry_with_no_rows_yet_is_in_the_table_as_0_of_n(tmp_path):
    """A suite's table lists every entry: one whose runs have not been made reads 0/N rather than being left out."""
    from sb3_gr2po.benchmark.report import SuiteResults, suite_section

    runs = [
        {"algo": "random", "config": "uniform", "seeds": [1, 2]},
        {"algo": "ppo", "config": "same-sampler", "seeds": [1, 2]},
    ]
    path = _suites_file(tmp_path, {"some": {"envs": ["Hopper-v5"], "budget": 1000, "runs": runs}})
    suite = load_suites(path)["some"]
    results = tmp_path / "results"
    for run in suite.runs():
        if run.algo == "random":
            row = _row(env=run.env, algo=run.algo, config=run.config, seed=run.seed, timesteps=1000, eval_return=5.0)
            row["config_hash"] = config_hash(resolve_config(run.algo, run.config, run.env, path))
            record_run(results, "some", run.run_id, row, None, row["config_hash"])
    page = "\n".join(suite_section(SuiteResults(suite, results), None, tmp_path))
    assert "| Hopper-v5 | random/uniform | 2/2 |" in page
    assert "| Hopper-v5 | ppo/same-sampler | 0/2 | | | | |" in page


def test_a_suite_can_give_each_env_its_own_budget(tmp_path):
    """``budget: {env: transitions}``: each env's runs train for its own; a row of another budget is left out."""
    from sb3_gr2po.benchmark.report import SuiteResults, suite_section
    from sb3_gr2po.benchmark.runner import pending_runs

    envs, runs = ["Pendulum-v1", "Hopper-v5"], [{"algo": "gr2po", "config": "default", "seeds": [1]}]
    path = _suites_file(tmp_path, {"sized": {"envs": envs, "budget": {"Hopper-v5": 3000, "Pendulum-v1": 2000}, "runs": runs}})
    suite = load_suites(path)["sized"]
    assert [(run.env, run.budget) for run in suite.runs()] == [("Pendulum-v1", 2000), ("Hopper-v5", 3000)]
    assert suite.budget == 3000 and suite.budget_label == "Pendulum-v1 2,000, Hopper-v5 3,000"
    results = tmp_path / "results"
    for env, timesteps in [("Pendulum-v1", 2000), ("Hopper-v5", 2000)]:  # Hopper's row at Pendulum's budget: not its own
        current = config_hash(resolve_config("gr2po", "default", env, path))
        row = _row(env=env, seed=1, timesteps=timesteps, config_hash=current)
        record_run(results, "sized", f"{env}__{timesteps}", row, None, row["config_hash"])
    assert [run.env for run in pending_runs(suite, results, suite.runs())] == ["Hopper-v5"]
    page = "\n".join(suite_section(SuiteResults(suite, results), None, tmp_path))
    assert "Budget: Pendulum-v1 2,000, Hopper-v5 3,000 transitions a run" in page
    assert "1 left out because the suite no longer has their env/configuration/budget" in page
    out = _benchmark("--suites-file", str(path), "--results-dir", str(results), "list", "sized", cwd=tmp_path)
    assert "Pendulum-v1 2,000, Hopper-v5 3,000 transitions a run" in out.stdout
    bad_budgets = [
        ({"Hopper-v5": 3000}, r"budget: as a mapping must give each of the suite's envs \['Pendulum-v1', 'Hopper-v5'\]"),
        ({"Hopper-v5": 3000, "Pendulum-v1": 0}, r"budget \(Pendulum-v1\) must be a whole number of transitions >= 1, got 0"),
        (1.5, r"budget must be a whole number of transitions >= 1, or \{env: transitions\}, got 1.5"),
        (float("inf"), r"budget must be a whole number of transitions >= 1, or \{env: transitions\}, got inf"),
    ]
    bad_specs = [({"budget": budget}, match) for budget, match in bad_budgets] + [
        ({"budget": 1000, "checkpoints": 0}, r"checkpoints must be a whole number >= 1, got 0"),
        ({"budget": 1000, "evaluations": 2.5}, r"evaluations must be a whole number >= 1, got 2.5"),
        ({"budget": {"Hopper-v5": 3, "Pendulum-v1": 2}, "wall_clock_s": 60}, r"a wall-clock suite \(wall_clock_s\) takes one"),
    ]
    for n, (spec, match) in enumerate(bad_specs):
        (tmp_path / str(n)).mkdir()  # another file: suites files are read once per path
        with pytest.raises(ValueError, match=rf"suite 'bad': {match}"):
            load_suites(_suites_file(tmp_path / str(n), {"bad": {"envs": envs, "runs": runs, **spec}}))


def test_a_task_s_normalised_cell_takes_all_its_rows(tmp_path):
    """The table's cell: all of the task's seeds; the aggregate: the seeds finished on every task."""
    from sb3_gr2po.benchmark.report import SuiteResults, suite_section

    envs = ["Hopper-v5", "Walker2d-v5"]
    runs = [{"algo": "random", "config": "uniform", "seeds": [1]}, {"algo": "ppo", "config": "same-sampler", "seeds": [1]},
            {"algo": "gr2po", "config": "default", "seeds": [1, 2]}]  # fmt: skip
    normalize = {"low": ["random", "uniform"], "high": ["ppo", "same-sampler"]}
    path = _suites_file(tmp_path, {"part": {"envs": envs, "budget": 1000, "runs": runs, "normalize": normalize}})
    suite = load_suites(path)["part"]
    values = {("random", "Hopper-v5", 1): 10.0, ("random", "Walker2d-v5", 1): 0.0, ("ppo", "Hopper-v5", 1): 110.0,
              ("ppo", "Walker2d-v5", 1): 200.0, ("gr2po", "Hopper-v5", 1): 60.0,  # seed 2 not finished on Hopper
              ("gr2po", "Walker2d-v5", 1): 100.0, ("gr2po", "Walker2d-v5", 2): 300.0}  # fmt: skip
    results = tmp_path / "results"
    for run in suite.runs():
        if (run.algo, run.env, run.seed) in values:
            row = _row(
                env=run.env, algo=run.algo, config=run.config, seed=run.seed, eval_return=values[(run.algo, run.env, run.seed)]
            )
            row.update(timesteps=1000, config_hash=config_hash(resolve_config(run.algo, run.config, run.env, path)))
            record_run(results, "part", run.run_id, row, None, row["config_hash"])
    suite_results = SuiteResults(suite, results)
    assert suite_results.references == {"Hopper-v5": (10.0, 110.0), "Walker2d-v5": (0.0, 200.0)}
    page = "\n".join(suite_section(suite_results, None, tmp_path))
    assert "| Hopper-v5 | gr2po/default | 1/2 | 60.0 | 1.0 | 3.0 | 4.0 | 0.50 |" in page  # (60 - 10) / 100
    assert "| Walker2d-v5 | gr2po/default | 2/2 | 200 ± 141 | 1.0 ± 0.0 | 3.0 | 4.0 | 1.00 |" in page  # both seeds, not 0.50
    scores, tasks, _ = suite_results.normalised()
    assert tasks == envs and scores["gr2po/default"].tolist() == [[0.5, 0.5]]  # seed 1, the one on every task


def test_a_suite_s_paper_numbers_stand_beside_its_rows(tmp_path):
    """``paper:``: the paper's mean +- std per cell beside the rows' (and their ratio); a malformed one fails early."""
    from sb3_gr2po.benchmark.report import SuiteResults, suite_section

    runs = [{"algo": "gr2po", "config": "default", "seeds": [1, 2]}]
    paper = {"source": "Table I, 5 seeds", "results": [
        {"env": "Walker2d-v5", "algo": "gr2po", "config": "default", "train": [4000, 1000], "eval": [5000, 700]}]}  # fmt: skip
    path = _suites_file(tmp_path, {"p": {"envs": ["Walker2d-v5"], "budget": 1000, "runs": runs, "paper": paper}})
    suite = load_suites(path)["p"]
    results = tmp_path / "results"
    for run, (train, evaluation) in zip(suite.runs(), [(1000.0, 2000.0), (3000.0, 3000.0)], strict=True):
        row = _row(env=run.env, seed=run.seed, train_return=train, eval_return=evaluation, timesteps=1000)
        row.update(config_hash=config_hash(resolve_config(run.algo, run.config, run.env, path)))
        record_run(results, "p", run.run_id, row, None, row["config_hash"])
    page = "\n".join(suite_section(SuiteResults(suite, results), None, tmp_path))
    assert "**Against the paper** (Table I, 5 seeds)" in page
    # eval 2500 +- 707 against 5000 +- 700: 0.50; train 2000 +- 1414 against 4000 +- 1000: 0.50
    assert "| Walker2d-v5 | gr2po/default | 2 | 2500 ± 707 | 5000 ± 700 | 0.50 | 2000 ± 1414 | 4000 ± 1000 | 0.50 |" in page

    for number, (bad, message) in enumerate([
        ({**paper, "results": [{**paper["results"][0], "env": "Ant-v5"}]}, r"\('Ant-v5', 'gr2po', 'default'\) is not a cell"),
        ({**paper, "results": [{**paper["results"][0], "eval": [5000]}]}, r"eval must be \[mean, sample std\], got \[5000\]"),
        ({"results": paper["results"]}, "give a non-empty source and the results"),
    ]):  # fmt: skip
        folder = tmp_path / f"bad{number}"
        folder.mkdir()
        broken = _suites_file(folder, {"p": {"envs": ["Walker2d-v5"], "budget": 1000, "runs": runs, "paper": bad}})
        with pytest.raises(ValueError, match=message):
            load_suites(broken)


def test_welch_p_is_welch_s_t_test():
    """Against the hand computation: t from the unequal-variance standard error, Welch-Satterthwaite's df."""
    from scipy import stats

    from sb3_gr2po.benchmark.report import welch_p

    # two a side, equal variances: 2 degrees of freedom, where the t distribution's two-sided p = 1 - |t| / sqrt(2 + t^2)
    t = (20.0 - 50.0) / math.sqrt(200.0 / 2 + 200.0 / 2)
    assert welch_p([10.0, 30.0], [40.0, 60.0]) == pytest.approx(1 - abs(t) / math.sqrt(2 + t * t), rel=1e-9)
    # unequal sizes and variances: a (3 values) mean 2, variance 1; b (5 values) mean 10, variance 10
    a, b = [1.0, 2.0, 3.0], [6.0, 8.0, 10.0, 12.0, 14.0]
    se2_a, se2_b = 1.0 / 3, 10.0 / 5
    t = (2.0 - 10.0) / math.sqrt(se2_a + se2_b)
    df = (se2_a + se2_b) ** 2 / (se2_a**2 / 2 + se2_b**2 / 4)  # 5.16: not the pooled test's 6
    assert welch_p(a, b) == pytest.approx(2 * stats.t.sf(abs(t), df), rel=1e-9)
    assert welch_p(b, a) == welch_p(a, b)
    assert welch_p(a, [*b, float("nan")]) == welch_p(a, b)  # a run with no eval return is not a value
    # undefined, not 0 or 1: one run on a side, or no spread on either
    assert welch_p([1.0], b) is None and welch_p(a, [4.0, float("nan")]) is None
    assert welch_p([5.0, 5.0], [5.0, 5.0]) is None and welch_p([5.0, 5.0], [7.0, 7.0]) is None


def test_a_p_just_under_the_threshold_does_not_read_as_it():
    """Two significant digits round 0.0498 (the ablations' Hopper gae_group_index at 3M) up to the docs' 0.05."""
    from sb3_gr2po.benchmark.report import _p

    assert _p(0.049842) == "0.0498" and _p(0.0504) == "0.05" and _p(0.0123) == "0.012"
    assert _p(0.23) == "0.23" and _p(0.00099) == "< 0.001" and _p(None) == "–"


def test_holm_adjusts_a_table_s_p_values_as_the_step_down_procedure_does():
    from sb3_gr2po.benchmark.report import holm

    # by hand: sorted 0.005, 0.01, 0.03, 0.04 of m = 4 tests -> x4, x3, x2, x1 = 0.02, 0.03, 0.06, 0.04 -> monotone 0.06
    adjusted = holm([0.01, 0.04, None, 0.03, 0.005])
    assert adjusted[2] is None and [round(p, 12) for p in adjusted if p is not None] == [0.03, 0.06, 0.06, 0.02]
    assert holm([0.9, 0.6]) == [1.0, 1.0] and holm([0.2]) == [0.2] and holm([None]) == [None]  # capped; one test: itself


def test_a_suite_s_comparisons_are_tested_per_task(tmp_path):
    """``compare:``: a pair of entries per task, both means, their difference and Welch's p; a bad pair fails early."""
    from sb3_gr2po.benchmark.report import SuiteResults, suite_section

    envs = ["Hopper-v5", "Walker2d-v5"]
    runs = [
        {"algo": "gr2po", "config": "default", "seeds": [1, 2]},
        {"algo": "gr2po", "config": "N-64", "seeds": [1, 2], "envs": ["Hopper-v5"]},
    ]
    spec = {"envs": envs, "budget": 1000, "runs": runs, "compare": [["gr2po/N-64", "gr2po/default"]]}
    path = _suites_file(tmp_path, {"c": spec})
    suite = load_suites(path)["c"]
    assert suite.comparisons == ((("gr2po", "N-64"), ("gr2po", "default")),)
    results = tmp_path / "results"
    values = {
        ("default", "Hopper-v5"): [10.0, 30.0],
        ("default", "Walker2d-v5"): [5.0, 7.0],
        ("N-64", "Hopper-v5"): [40.0, 60.0],
    }
    for run in suite.runs():
        row = _row(env=run.env, algo=run.algo, config=run.config, seed=run.seed, timesteps=1000)
        row.update(eval_return=values[(run.config, run.env)][run.seed - 1])
        row["config_hash"] = config_hash(resolve_config(run.algo, run.config, run.env, path))
        record_run(results, "c", run.run_id, row, None, row["config_hash"])
    page = "\n".join(suite_section(SuiteResults(suite, results), None, tmp_path))
    # p = 1 - |t| / sqrt(2 + t^2) at t = 30 / sqrt(200) (2 degrees of freedom); no Walker2d row (N-64 runs on Hopper only)
    assert (
        "| Hopper-v5 | gr2po/N-64 | 50.0 ± 14.1 (2) | gr2po/default | 20.0 ± 14.1 (2) | 30.0 | 0.17 | 0.17 |" in page
    )  # one test: Holm = Welch
    assert "| Walker2d-v5 | gr2po/N-64" not in page
    two_different = (
        r"suite 'c': each item of compare must be two different entries of the suite \['gr2po/N-64', 'gr2po/default'\]"
    )
    for number, (bad, message) in enumerate([
        ([["gr2po/N-64", "gr2po/N-64"]], two_different),
        ([["gr2po/N-64"]], two_different),
        ([["gr2po/N-4", "gr2po/default"]], two_different),
        ([["gr2po/default", ["gr2po/N-64"]]], two_different),  # not a name: refused, not a TypeError
        ("x", r"suite 'c': compare must be a list of \[algo/config, algo/config\] pairs"),
        ([["gr2po/N-64", "gr2po/default"], ["gr2po/default", "gr2po/N-64"]], "lists gr2po/default and gr2po/N-64 twice"),
    ]):  # fmt: skip
        folder = tmp_path / f"bad{number}"
        folder.mkdir()
        with pytest.raises(ValueError, match=message):
            load_suites(_suites_file(folder, {"c": {**spec, "compare": bad}}))
    apart = [{**runs[0], "envs": ["Walker2d-v5"]}, runs[1]]  # default on Walker2d only, N-64 on Hopper only
    (tmp_path / "apart").mkdir()
    with pytest.raises(ValueError, match="compare pairs gr2po/N-64 and gr2po/default, which share no env"):
        load_suites(_suites_file(tmp_path / "apart", {"c": {**spec, "runs": apart}}))


def test_the_zoo_check_stands_beside_each_entry_s_claim(tmp_path):
    """zoo_check.json on the page: each fresh seed beside its entry's claim and the claim's 95 % prediction interval."""
    from sb3_gr2po.benchmark.report import ZOO_CHECK, write_report

    def row(value: float, comment: str) -> dict:
        return {"eval_return": value, "eval_std": 1.0, "timesteps": 1_003_520, "wall_s": 216.0, "git_sha": "abc",
                "versions": "v", "machine": "m", "entry_comment": comment}  # fmt: skip

    claim = "validated at 1M transitions: eval 1114 +- 333 (mean +- sample std over seeds 42-46) as the benchmark's ..."
    # 5 seeds: mean +- t(4, 0.975) * std * sqrt(1 + 1/5), with t(4, 0.975) = 2.7764 (tables): 1114 +- 1012.7
    half = 2.776445 * 333 * math.sqrt(1.2)
    assert 1012 < half < 1013
    results = {
        "Hopper-v5": {"3001": row(100.0, claim), "3000": row(2127.0, claim), "3002": row(102.0, claim)},
        "Pusher-v5": {"3000": row(-40.0, "TUNED: trial 3 of a study at 20k (not validated)")},
        "Pendulum-v1": {
            "3000": row(-131.0, "validated at 200k transitions: eval -255 +- 69 (mean +- sample std over seeds 42-46)")
        },
    }
    (tmp_path / ZOO_CHECK).write_text(json.dumps({"protocol": "For each (env, seed): the zoo.", "results": results}))
    page = write_report([], tmp_path, tmp_path / "benchmark.md").read_text()
    assert "For each (env, seed): the zoo." in page
    hopper = "| 1,003,520 | 216 | 1114 ± 333 at 1M transitions | 101 to 2127 |"  # 101.3 to 2126.7
    assert f"| Hopper-v5 | 3000 | 2127 {hopper} **no** |" in page
    assert f"| Hopper-v5 | 3001 | 100 {hopper} **no** |" in page
    assert f"| Hopper-v5 | 3002 | 102 {hopper} yes |" in page
    assert "| Pendulum-v1 | 3000 | -131 | 1,003,520 | 216 | -255 ± 69 at 200k transitions | -465 to -45.1 | yes |" in page
    assert "| Pusher-v5 | 3000 | -40.0 | 1,003,520 | 216 | not validated | – | – |" in page
    assert page.index("| Hopper-v5 | 3000") < page.index("| Hopper-v5 | 3001") < page.index("| Pendulum-v1")
    assert "- commits: `abc`" in page
    # a comment that claims a validation in a form the report cannot read is an error, not "not validated"
    results["Hopper-v5"] = {"3000": row(1000.0, "validated at 1M transitions: eval 1,114 +- 333 (mean ...)")}
    (tmp_path / ZOO_CHECK).write_text(json.dumps({"protocol": "p", "results": results}))
    with pytest.raises(ValueError, match="Hopper-v5's comment claims a validation the report cannot read"):
        write_report([], tmp_path, tmp_path / "benchmark.md")


def test_a_figure_s_table_before_the_budget_reads_the_curves_between_evaluations():
    from sb3_gr2po.benchmark.report import _value_at

    curve = [{"timesteps": t, "eval_return": r} for t, r in ((0, 0.0), (100, 10.0), (300, 50.0))]
    assert _value_at(curve, 100) == 10.0  # on an evaluation
    assert _value_at(curve, 200) == pytest.approx(30.0)  # halfway from 10 to 50
    assert _value_at(curve, 301) is None  # past the curve's end: no value, not its last one
    assert _value_at(curve[1:], 50) is None  # before its first evaluation


def test_a_suite_s_figures_group_its_entries(tmp_path, monkeypatch):
    """``figures:`` (one per ablation): a table of the group's final returns per task and its own curves PNG."""
    import matplotlib.pyplot as plt

    from sb3_gr2po.benchmark.report import write_report

    envs = ["Hopper-v5", "Walker2d-v5"]
    runs = [
        {"algo": "gr2po", "config": "default", "seeds": [1, 2]},
        {"algo": "gr2po", "config": "N-64", "seeds": [1, 2]},
        {"algo": "gr2po", "config": "N-4", "seeds": [1], "envs": ["Walker2d-v5"]},
    ]
    labels = {"gr2po/N-4": "N = 4", "gr2po/default": "N = 16", "gr2po/N-64": "N = 64"}
    figures_ok = {"title": "group size", "entries": labels, "reference": "gr2po/default", "at": [500]}
    figures = {"group": figures_ok}
    path = _suites_file(tmp_path, {"abl": {"envs": envs, "budget": 1000, "runs": runs, "figures": figures}})
    suite = load_suites(path)["abl"]
    assert [(f.name, [label for *_, label in f.entries]) for f in suite.figures] == [("group", ["N = 4", "N = 16", "N = 64"])]
    results = tmp_path / "results"
    values = {("default", "Hopper-v5"): [10.0, 30.0], ("default", "Walker2d-v5"): [5.0, 7.0], ("N-4", "Walker2d-v5"): [9.0],
              ("N-64", "Hopper-v5"): [40.0, 60.0], ("N-64", "Walker2d-v5"): [1.0, 3.0]}  # fmt: skip
    for run in suite.runs():
        value = values[(run.config, run.env)][run.seed - 1]
        row = _row(env=run.env, algo=run.algo, config=run.config, seed=run.seed, timesteps=1000, eval_return=value)
        row["config_hash"] = config_hash(resolve_config(run.algo, run.config, run.env, path))
        curve = [{"timesteps": 0, "wall_s": 0.0, "train_return": 0.0, "eval_return": 0.0, "eval_std": 0.0},
                 {"timesteps": 1000, "wall_s": 3.0, "train_return": 1.0, "eval_return": value, "eval_std": 0.0}]  # fmt: skip
        record_run(results, "abl", run.run_id, row, curve, row["config_hash"])
    out = tmp_path / "docs" / "benchmark.md"
    figures_drawn = []
    close = plt.close
    monkeypatch.setattr(plt, "close", lambda fig: (figures_drawn.append(fig), close(fig)))
    (out.parent / "img" / "benchmark-gone").mkdir(parents=True)
    (out.parent / "img" / "benchmark-gone" / "old.png").write_bytes(b"x")  # a figure no longer on the page
    (out.parent / "img" / "benchmark-abl.png").write_bytes(b"x")  # the suite's own, before it had figures
    (out.parent / "img" / "scaling.png").write_bytes(b"x")  # not the report's
    write_report([suite], results, out)
    page = out.read_text()
    assert sorted(p.relative_to(out.parent).as_posix() for p in out.parent.rglob("*.png")) == [
        "img/benchmark-abl/group.png", "img/scaling.png"]  # fmt: skip
    # one legend for the figure, and an entry keeps its colour in every column (N = 4 has no Hopper curve)
    (fig,) = figures_drawn
    assert [text.get_text() for text in fig.legends[0].get_texts()] == ["N = 4 (1)", "N = 16 (2)", "N = 64 (2)"]
    colours = {}
    for axis in fig.axes:
        for line in axis.get_lines():
            colours.setdefault(line.get_label(), set()).add(line.get_color())
    assert all(len(found) == 1 for found in colours.values()) and len(set.union(*colours.values())) == 3
    assert not any(axis.collections for axis in fig.axes)  # no t-interval band from 1 or 2 seeds (12.7 stds wide at 2)
    assert "![abl: group size](img/benchmark-abl/group.png)" in page
    first = (page, (out.parent / "img" / "benchmark-abl" / "group.png").read_bytes())
    write_report([suite], results, out)
    assert (out.read_text(), (out.parent / "img" / "benchmark-abl" / "group.png").read_bytes()) == first
    assert "### abl: group size" in page
    # the best mean per task in bold; Welch's p against the reference, N = 16 (none from one run): two runs a side
    # with equal variances have 2 degrees of freedom, where p = 1 - |t| / sqrt(2 + t^2): Hopper t = -30 / sqrt(200),
    # p = 0.168; Walker2d t = 4 / sqrt(2), p = 0.106
    assert "| N = 4 (`gr2po/N-4`) | — | **9.0 (1), p –** |" in page
    assert "| N = 16 (`gr2po/default`) | 20.0 ± 14.1 (2) | 6.0 ± 1.4 (2) |" in page
    assert "| N = 64 (`gr2po/N-64`) | **50.0 ± 14.1 (2), p 0.17** | 2.0 ± 1.4 (2), p 0.11 |" in page
    assert "against `gr2po/default`'s on the same task: the final ones in the first table" in page
    # at: [500], halfway along curves from 0 to the final value: half of each value, the same p (t is scale-free)
    at_500 = page.split("At 500 transitions", 1)[1]
    assert "| N = 4 (`gr2po/N-4`) | — | **4.5 (1), p –** |" in at_500
    assert "| N = 16 (`gr2po/default`) | 10.0 ± 7.1 (2) | 3.0 ± 0.7 (2) |" in at_500
    assert "| N = 64 (`gr2po/N-64`) | **25.0 ± 7.1 (2), p 0.17** | 1.0 ± 0.7 (2), p 0.11 |" in at_500
    bad_figures = [
        ({"title": "t", "entries": {"gr2po/N-8": "x"}}, r"figure 'bad': entries must be some of the suite's runs"),
        ({"entries": {"gr2po/N-4": "x"}}, r"figure 'bad': give the keys title and entries \(and, .*\), got \['entries'\]"),
        ({"title": "t", "entires": {}}, r"give the keys title and entries \(and, .*\), got \['entires', 'title'\]"),
        (
            {"title": "t", "entries": {"gr2po/N-4": "x"}, "reference": "gr2po/default"},
            r"figure 'bad': reference must be one of its entries \['gr2po/N-4'\], got 'gr2po/default'",
        ),
        (
            {"title": "t", "entries": {"gr2po/N-4": "x"}, "reference": ["gr2po/N-4"]},
            r"figure 'bad': reference must be one of its entries \['gr2po/N-4'\], got \['gr2po/N-4'\]",
        ),
        ({"title": None, "entries": {"gr2po/N-4": "x"}}, r"figure 'bad': title must be a non-empty string, got None"),
        ({"title": "t", "entries": {}}, r"figure 'bad': entries must be a non-empty mapping"),
        ({"title": "t", "entries": {"gr2po/N-4": "a | b"}}, r"the label of gr2po/N-4 must be a non-empty string without '\|'"),
        (
            {"title": "t", "entries": {"gr2po/N-4": "x"}, "at": [1000]},
            r"at must be a list of increasing whole numbers of "
            r"transitions below the budget 1,000, got \[1000\]",
        ),
        ({"title": "t", "entries": {"gr2po/N-4": "x"}, "at": [600, 300]}, r"at must be .*, got \[600, 300\]"),
        ({"title": "t", "entries": {"gr2po/N-4": "x"}, "at": 500}, r"at must be .*, got 500"),
    ]
    for number, (bad, match) in enumerate([*bad_figures, ("a list", r"suite 'abl': figures must be a mapping")]):
        (tmp_path / str(number)).mkdir()  # a file of its own: suites files are read once per path
        figures = {"bad": bad} if isinstance(bad, dict) else [bad]
        other = _suites_file(tmp_path / str(number), {"abl": {"envs": envs, "budget": 1000, "runs": runs, "figures": figures}})
        with pytest.raises(ValueError, match=match):
            load_suites(other)
    (tmp_path / "named").mkdir()
    named = _suites_file(
        tmp_path / "named", {"abl": {"envs": envs, "budget": 1000, "runs": runs, "figures": {"a/b": figures_ok}}}
    )
    with pytest.raises(ValueError, match=r"figure 'a/b': a figure's name is part of its file name"):
        load_suites(named)


def test_a_run_whose_checkpoint_is_missing_refuses_to_start_over(tmp_path, monkeypatch):
    """state.json names a checkpoint folder that a commit left out: the run must say so, not retrain from zero
    (a state of another configuration is still started over: its checkpoint is not this run's)."""
    import json
    import shutil

    from sb3_gr2po.benchmark.training import MissingCheckpointError, RunTrainer

    suite, run = _one_run(tmp_path, "lost", "gr2po", "default", 16384, checkpoints=4)
    run_dir = tmp_path / "run"
    _CheckpointSpy(monkeypatch, lambda trainer, timesteps: timesteps).killed(suite, run, run_dir, kill_after=1)
    state = json.loads((run_dir / "state.json").read_text())
    shutil.rmtree(run_dir / state["folder"])
    missing = rf"names the checkpoint {state['folder']}\S* \(4096 transitions\), which is missing"
    with pytest.raises(MissingCheckpointError, match=missing):
        RunTrainer(suite, run, run_dir).train()
    assert (run_dir / "state.json").exists() and not list(run_dir.glob("checkpoint-*"))  # nothing overwritten


@pytest.mark.parametrize(
    "config,budget,evaluated",
    [
        ("default", 16384, [0, 16384]),  # four rollouts of 4,096: the budget ends the fourth
        # a lookahead of 128 makes the first rollout 6,144 and the next ones end at 10,240, 14,336, ...: off the grid
        # of 4,096s, so the rollout's end is known by the collecting loop's counters, not by a multiple
        ("lookahead-128", 10240, [0, 10240]),
        ("lookahead-128", 8192, [0, 8192, 10240]),  # inside the second rollout: evaluated there, and at the end
    ],
)
def test_a_budget_that_ends_a_rollout_is_evaluated_after_its_last_update(tmp_path, monkeypatch, config, budget, evaluated):
    """The evaluation due at a budget that ends a rollout falls on its last step, before its update: the row must be
    the policy the run ends with (final.zip's), not the one before; one inside a rollout is made where it falls."""
    from sb3_gr2po.benchmark.configs import Run
    from sb3_gr2po.benchmark.training import RunTrainer

    data = yaml.safe_load(SUITES_FILE.read_text())
    data["configs"]["gr2po"]["lookahead-128"] = {"like": ["gr2po", "default"], "hyperparams": {"return_lookahead": 128}}
    data["suites"] = {"exact": {"envs": ["Pendulum-v1"], "budget": budget, "evaluations": 1, "checkpoints": 1,
                                "eval_episodes": 1, "runs": [{"algo": "gr2po", "config": config, "seeds": [3]}]}}  # fmt: skip
    (tmp_path / "suites.yml").write_text(yaml.safe_dump(data, sort_keys=False))
    suite = load_suites(tmp_path / "suites.yml")["exact"]
    seen, evaluate = [], RunTrainer._evaluate

    def spy(trainer, episodes):
        seen.append((trainer.model.num_timesteps, trainer.model._n_updates))
        return evaluate(trainer, episodes)

    monkeypatch.setattr(RunTrainer, "_evaluate", spy)
    trainer = RunTrainer(suite, Run("exact", "Pendulum-v1", "gr2po", config, 3, budget), tmp_path / "run")
    row = trainer.train()
    assert row["timesteps"] == budget and trainer.model.n_steps * trainer.model.n_envs == 4096
    assert [timesteps for timesteps, _ in seen] == evaluated
    assert seen[0] == (0, 0) and seen[-1][1] == trainer.model._n_updates > 0  # the last after the last update
    assert all(updates < trainer.model._n_updates for _, updates in seen[:-1])


def test_a_checkpoint_of_another_configuration_is_set_aside_not_deleted(tmp_path, monkeypatch, capsys):
    """A suite or default changed since the checkpoint: the run starts over under today's configuration (its
    checkpoint is not this run's), and the old checkpoint survives the new run's checkpoints, named and said."""
    import json

    from sb3_gr2po.benchmark.training import RunTrainer

    suite, run = _one_run(tmp_path, "changed", "gr2po", "default", 16384, checkpoints=4)
    run_dir = tmp_path / "run"
    spy = _CheckpointSpy(monkeypatch, lambda trainer, timesteps: timesteps)
    spy.killed(suite, run, run_dir, kill_after=1)
    state = json.loads((run_dir / "state.json").read_text())
    (run_dir / "state.json").write_text(json.dumps({**state, "config_hash": "another"}))
    model = (run_dir / state["folder"] / "model.zip").read_bytes()
    spy.killed(suite, run, run_dir, kill_after=2)  # started over: two checkpoints of its own, each removing the last
    assert spy.entries == [4096, 8192]
    aside = run_dir / "superseded-another"
    assert json.loads((aside / "state.json").read_text())["config_hash"] == "another"
    assert (aside / state["folder"] / "model.zip").read_bytes() == model
    assert json.loads((run_dir / "state.json").read_text())["timesteps"] == 8192
    assert "at 4096 transitions was made under config another, not today's" in capsys.readouterr().out
    # set aside once more under the same name: a second folder, the first one kept
    (run_dir / "state.json").write_text(
        json.dumps({**json.loads((run_dir / "state.json").read_text()), "config_hash": "another"})
    )
    assert RunTrainer(suite, run, run_dir)._load_state() is None
    assert (aside / "state.json").exists() and (run_dir / "superseded-another-2" / "state.json").exists()
    assert not (run_dir / "state.json").exists()


def test_a_row_trained_under_a_configuration_changed_mid_session_is_recorded_as_current(tmp_path, monkeypatch, capsys):
    """The runner reads the suites and defaults once, each child again at its start: a row whose configuration changed
    in between is today's, so its curve goes where the report reads a current row's, not beside it as a stale one's."""
    from sb3_gr2po.benchmark.runner import SuiteRunner

    suite, run = _one_run(tmp_path, "midway", "random", "uniform", 1000, checkpoints=1)
    row = _row(env=run.env, algo=run.algo, config=run.config, seed=run.seed, timesteps=run.budget, config_hash="edited")
    curve = [{"timesteps": 0, "wall_s": 0.0, "train_return": 1.0, "eval_return": 2.0, "eval_std": 0.5}]
    monkeypatch.setattr(SuiteRunner, "_train_in_child", lambda runner, asked: (row, curve))
    runner = SuiteRunner(suite, tmp_path / "results", tmp_path / "work", jobs=1, progress=False)
    assert runner.run(suite.runs()) == []
    assert [r["config_hash"] for r in read_rows(tmp_path / "results" / "midway.csv")] == ["edited"]
    assert read_curve(curve_csv(tmp_path / "results", "midway", run.run_id))[0]["eval_return"] == 2.0
    assert not list((tmp_path / "results" / "curves" / "midway").glob("*@*.csv"))
    assert "trained under edited (the configuration changed while this runner ran)" in capsys.readouterr().err


def test_a_torn_last_line_is_cut_when_the_next_row_is_recorded_and_any_other_is_named(tmp_path):
    """An append killed part-way leaves an unterminated line: the next record_run cuts it (its run is not in the
    file, so it is recorded again), while a reader names a short line anywhere else instead of a float() error."""
    from sb3_gr2po.benchmark.results import read_rows, record_run, suite_csv

    path = suite_csv(tmp_path, "s")
    assert record_run(tmp_path, "s", "a", _row(seed=42), None, current_hash="abc")
    whole = path.read_bytes()
    torn = _row(seed=43)
    path.write_bytes(whole + ",".join(str(torn[f]) for f in FIELDS).encode()[:40])  # cut off mid-row, no newline
    with pytest.warns(UserWarning, match="a torn last line .* is left out"):
        assert [row["seed"] for row in read_rows(path)] == [42]  # what the runner reads first (pending runs)
    with pytest.warns(UserWarning, match="cut a torn last line of 40 bytes"):
        assert record_run(tmp_path, "s", "b", _row(seed=44), None, current_hash="abc")
    assert [row["seed"] for row in read_rows(path)] == [42, 44]
    assert record_run(tmp_path, "s", "c", torn, None, current_hash="abc")  # the torn run's row, recorded again
    assert [row["seed"] for row in read_rows(path)] == [42, 44, 43] and path.read_bytes().endswith(b"\n")
    # a whole last row without its newline (a hand edit) is a row: kept, and given its newline before the next
    path.write_bytes(path.read_bytes()[:-1])
    assert [row["seed"] for row in read_rows(path)] == [42, 44, 43]
    assert not record_run(tmp_path, "s", "c", torn, None, current_hash="abc")  # still there: not written twice
    assert path.read_bytes().endswith(b"\n")
    assert record_run(tmp_path, "s", "d", _row(seed=45), None, current_hash="abc")
    assert [row["seed"] for row in read_rows(path)] == [42, 44, 43, 45]
    # a short line inside the file is named, not a float() error
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join([*lines[:2], lines[2][:30] + "\n", *lines[3:]]))
    with pytest.raises(ValueError, match=r"s\.csv, line 3: \d+ fields where the schema has \d+"):
        read_rows(path)
    # a header torn before its newline: an empty suite (the next row writes the header again)
    path.write_bytes(b"env,algo,con")
    with pytest.warns(UserWarning, match="left out"):
        assert read_rows(path) == []
    with pytest.warns(UserWarning, match="cut a torn last line of 12 bytes"):
        assert record_run(tmp_path, "s", "e", _row(seed=46), None, current_hash="abc")
    assert [row["seed"] for row in read_rows(path)] == [46]


def test_the_report_refuses_a_run_recorded_twice(tmp_path):
    """The runner appends a run once; a merge of two machines' CSVs can repeat it, and a mean would count it twice."""
    from sb3_gr2po.benchmark.configs import config_hash
    from sb3_gr2po.benchmark.report import SuiteResults
    from sb3_gr2po.benchmark.results import record_run, suite_csv

    spec = {"envs": ["Pendulum-v1"], "budget": 1000, "runs": [{"algo": "gr2po", "config": "default", "seeds": [1, 2]}]}
    suite = load_suites(_suites_file(tmp_path, {"twice": spec}))["twice"]
    current = config_hash(resolve_config("gr2po", "default", "Pendulum-v1"))
    for seed in (1, 2):
        row = _row(env="Pendulum-v1", seed=seed, config_hash=current, eval_return=float(seed))
        assert record_run(tmp_path, "twice", f"run{seed}", row, None, current_hash=current)
    assert [row["eval_return"] for row in SuiteResults(suite, tmp_path).rows["Pendulum-v1", "gr2po", "default"]] == [1.0, 2.0]
    path = suite_csv(tmp_path, "twice")
    path.write_text(path.read_text() + path.read_text().splitlines()[-1] + "\n")  # seed 2 again, as a merge would
    twice = r"1 run\(s\) recorded more than once, e\.g\. \('Pendulum-v1', 'gr2po', 'default', 2,"
    with pytest.raises(ValueError, match=twice):
        SuiteResults(suite, tmp_path)


def test_a_resumed_row_names_every_commit_and_version_it_trained_under(tmp_path, monkeypatch):
    """A run killed under one commit and resumed under another was trained by both: the row says so, in order."""
    import json

    from sb3_gr2po.benchmark import training
    from sb3_gr2po.benchmark.training import RunTrainer

    suite, run = _one_run(tmp_path, "commits", "gr2po", "default", 16384, checkpoints=4)
    spy, run_dir = _CheckpointSpy(monkeypatch, lambda trainer, timesteps: timesteps), tmp_path / "run"
    monkeypatch.setattr(training, "git_sha", lambda: "aaa")
    monkeypatch.setattr(training, "package_tree", lambda: "tree1")
    monkeypatch.setattr(training, "versions", lambda: "mujoco=1")
    monkeypatch.setattr(training, "machine", lambda threads: f"box A; {threads} thread(s) per run")
    spy.killed(suite, run, run_dir, kill_after=2)
    attempts = json.loads((run_dir / "state.json").read_text())["attempts"]
    one = f"box A; {RunTrainer(suite, run, run_dir).threads} thread(s) per run"
    assert attempts == [{"git_sha": "aaa", "package": "tree1", "versions": "mujoco=1", "machine": one}]
    monkeypatch.setattr(training, "git_sha", lambda: "bbb")
    monkeypatch.setattr(training, "package_tree", lambda: "tree2")
    monkeypatch.setattr(training, "machine", lambda threads: "box B")
    row = RunTrainer(suite, run, run_dir).train()
    assert (row["git_sha"], row["versions"], row["machine"]) == ("aaa>bbb", "mujoco=1", f"{one} > box B")
    # the same code resumed on another machine: a second attempt, for the machine (its wall_s and fps are both's)
    moved = tmp_path / "moved"
    spy.killed(suite, run, moved, kill_after=2)
    monkeypatch.setattr(training, "machine", lambda threads: "box C")
    assert RunTrainer(suite, run, moved).train()["machine"] == "box B > box C"
    # a new commit that left the package as it was (committed checkpoints, docs) is the same code: one commit named
    same = tmp_path / "same"
    monkeypatch.setattr(training, "git_sha", lambda: "aaa")
    spy.killed(suite, run, same, kill_after=2)
    monkeypatch.setattr(training, "git_sha", lambda: "ccc")
    assert RunTrainer(suite, run, same).train()["git_sha"] == "aaa"
    # an older runner's state kept no attempts: its part is said to be unknown
    older = tmp_path / "older"
    spy.killed(suite, run, older, kill_after=1)
    state = json.loads((older / "state.json").read_text())
    del state["attempts"]
    (older / "state.json").write_text(json.dumps(state))
    assert RunTrainer(suite, run, older).train()["git_sha"] == "unknown>ccc"
