"""benchmarks/tuning: a study exported to CSV (export_trials.py) is rebuilt on another machine (restore_study.py)."""

from __future__ import annotations

import csv
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import optuna
import pytest

TUNING = Path(__file__).resolve().parents[1] / "benchmarks" / "tuning"


def script(name: str):
    """One of benchmarks/tuning's scripts as a module (they are not a package)."""
    spec = importlib.util.spec_from_file_location(name, TUNING / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


export_trials, restore_study = script("export_trials"), script("restore_study")
DISTRIBUTIONS = {
    "lr": optuna.distributions.FloatDistribution(1e-5, 1e-2, log=True),
    "n_steps_pow": optuna.distributions.IntDistribution(5, 10),
    "target_kl": optuna.distributions.CategoricalDistribution([None, 0.01, 0.05]),  # None: a value, not a missing one
    "net_arch": optuna.distributions.CategoricalDistribution(["tiny", "small"]),
}


def session_cut_off(storage: str) -> optuna.Study:
    """
    A study as a session leaves it when its machine goes: finished trials of every kind, a trial left
    RUNNING among them (cut off earlier, never failed by a heartbeat), a retry the heartbeat queued and
    that was cut off in its turn, a trial queued by hand.
    """
    study = optuna.create_study(study_name="gr2po-Task-v0-1000", storage=storage, direction="maximize")
    study.set_user_attr("command", "python -m rl_zoo3.train --algo gr2po -optimize ...")

    def add(state: str, value: float | None, params: dict, **attrs) -> None:
        study.add_trial(
            optuna.trial.create_trial(
                params=params,
                distributions={name: DISTRIBUTIONS[name] for name in params},
                value=value,
                state=optuna.trial.TrialState[state],
                user_attrs={"n_steps": 2 ** params["n_steps_pow"]},
                intermediate_values={1: 10.0 + len(study.trials), 2: 20.5} if state in ("COMPLETE", "PRUNED") else {},
                **attrs,
            )
        )

    add("COMPLETE", 812.5, {"lr": 3.1e-4, "n_steps_pow": 7, "target_kl": None, "net_arch": "tiny"},
        system_attrs={"tpe:relative_params": ["lr"]})  # fmt: skip
    add("PRUNED", None, {"lr": 1.234567890123e-3, "n_steps_pow": 10, "target_kl": 0.05, "net_arch": "small"})
    stale = study.ask(fixed_distributions=DISTRIBUTIONS)  # 2: cut off, and trials went on after it
    stale.report(5.0, step=1)
    add("FAIL", None, {"lr": 2e-5, "n_steps_pow": 5, "target_kl": 0.01, "net_arch": "small"})
    add("COMPLETE", -3.25, {"lr": 7e-3, "n_steps_pow": 6})  # 4: a conditional space: it never drew the other two
    # 5: the heartbeat's retry of trial 3 (as RetryHeartbeatStaleTrialCallback queues one), run and cut off again
    add("WAITING", None, {"lr": 2e-5, "n_steps_pow": 5, "target_kl": 0.01, "net_arch": "small"},
        system_attrs={"failed_trial": 3, "retry_history": [3]})  # fmt: skip
    study.ask()
    study.enqueue_trial({"lr": 1e-4, "n_steps_pow": 8})  # 6: queued by hand, not started
    return study


def comparable(trial: optuna.trial.FrozenTrial) -> dict:
    return {
        "number": trial.number,
        "state": trial.state.name,
        "value": trial.value,
        "params": trial.params,
        "distributions": trial.distributions,
        "user_attrs": trial.user_attrs,
        "system_attrs": trial.system_attrs,
        "intermediate_values": trial.intermediate_values,
        "datetime_start": trial.datetime_start,
    }


def exported_study(tmp_path: Path) -> tuple[optuna.Study, Path]:
    before = session_cut_off(f"sqlite:///{tmp_path / 'old.db'}")
    export_trials.export_studies(f"sqlite:///{tmp_path / 'old.db'}", tmp_path)
    return before, tmp_path / "gr2po-Task-v0-1000-trials.csv"


def test_a_restored_study_holds_every_trial_as_it_was_and_reruns_the_one_cut_off(tmp_path):
    before, exported = exported_study(tmp_path)
    storage = f"sqlite:///{tmp_path / 'new.db'}"  # the next session's machine: an empty storage
    after = restore_study.restore(storage, exported)
    old, new = before.trials, optuna.load_study(study_name=before.study_name, storage=storage).trials
    assert [t.state.name for t in old] == ["COMPLETE", "PRUNED", "RUNNING", "FAIL", "COMPLETE", "RUNNING", "WAITING"]
    unchanged = (0, 1, 3, 4, 6)  # finished or queued: as they were, under their numbers
    assert [comparable(new[n]) for n in unchanged] == [comparable(old[n]) for n in unchanged]
    assert new[0].params["target_kl"] is None and new[0].params["lr"] == 3.1e-4
    assert new[1].params["lr"] == 1.234567890123e-3  # full precision through the CSV
    assert new[4].params == {"lr": 7e-3, "n_steps_pow": 6}  # a parameter it never drew is not invented
    assert new[6].system_attrs["fixed_params"] == {"lr": 1e-4, "n_steps_pow": 8}  # still queued with its parameters
    # cut off: FAIL (counting towards nothing), as a heartbeat would have failed them
    for n in (2, 5):
        assert new[n].state.name == "FAIL" and new[n].params == old[n].params
        assert new[n].intermediate_values == old[n].intermediate_values and new[n].datetime_complete is not None
    # and retried as the heartbeat's callback retries: trial 2 once more with its parameters, after the
    # numbered trials; trial 5, itself a retry, not again (the zoo's MAX_RETRY is 1)
    assert len(new) == 8 and new[7].state.name == "WAITING" and new[7].params == old[2].params
    assert new[7].system_attrs["failed_trial"] == 2 and new[7].system_attrs["retry_history"] == [2]
    assert after.user_attrs == before.user_attrs and after.direction == before.direction
    assert after.best_trial.number == 0 and after.best_value == 812.5


def test_a_restore_that_fails_leaves_no_study(tmp_path):
    _, exported = exported_study(tmp_path)
    with exported.open(newline="") as file:
        rows = list(csv.DictReader(file))
    broken = json.loads(rows[4]["frozen_trial"])
    broken["value"] = None  # a COMPLETE trial without a value: Optuna refuses it
    rows[4]["frozen_trial"] = json.dumps(broken)
    with exported.open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    storage = f"sqlite:///{tmp_path / 'new.db'}"
    with pytest.raises(restore_study.Refused, match=r"trial 4 \(COMPLETE\) cannot be rebuilt"):
        restore_study.restore(storage, exported)
    assert optuna.get_all_study_names(storage) == []  # trials 0-3 were added, then taken back with the study


def test_restore_refuses_a_storage_that_holds_the_study_and_an_old_export(tmp_path):
    _, exported = exported_study(tmp_path)
    storage = f"sqlite:///{tmp_path / 'old.db'}"
    command = [sys.executable, str(TUNING / "restore_study.py"), storage, str(exported)]
    held = subprocess.run(command, capture_output=True, text=True)
    assert held.returncode == 2 and "holds study gr2po-Task-v0-1000 already" in held.stderr
    with exported.open(newline="") as file:  # an export from before the frozen_trial column
        rows = list(csv.DictReader(file))
    fields = [field for field in rows[0] if field != "frozen_trial"]
    old_export = tmp_path / "old" / exported.name
    old_export.parent.mkdir()
    with old_export.open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=fields, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    fresh = f"sqlite:///{tmp_path / 'new.db'}"
    refused = subprocess.run([*command[:2], fresh, str(old_export)], capture_output=True, text=True)
    assert refused.returncode == 2 and "has no frozen_trial column" in refused.stderr
    assert optuna.get_all_study_names(fresh) == []  # nothing half-made
    restored = subprocess.run([*command[:2], fresh, str(exported)], capture_output=True, text=True)
    assert restored.returncode == 0, restored.stderr
    assert "8 trials (2 complete, 3 fail, 1 pruned, 2 waiting)" in restored.stdout


def test_restore_without_the_studys_index_row_takes_the_zoos_direction(tmp_path):
    _, exported = exported_study(tmp_path)
    (tmp_path / "studies.csv").unlink()
    study = restore_study.restore(f"sqlite:///{tmp_path / 'new.db'}", exported)
    assert study.direction == optuna.study.StudyDirection.MAXIMIZE and study.best_value == 812.5


def test_export_waits_for_another_export_in_the_same_folder(tmp_path):
    """tune.sh exports while its study runs, two studies at once: one export at a time, or a row of studies.csv is lost."""
    import fcntl
    import threading

    storage = f"sqlite:///{tmp_path / 'db.db'}"
    for name in ("gr2po-A-v0-10", "gr2po-B-v0-10"):
        study = optuna.create_study(study_name=name, storage=storage)
        study.add_trial(optuna.trial.create_trial(params={"lr": 1e-3}, distributions={"lr": DISTRIBUTIONS["lr"]}, value=1.0))
    export_trials.export_studies(storage, tmp_path, ["gr2po-A-v0-10"])
    other = threading.Thread(target=export_trials.export_studies, args=(storage, tmp_path, ["gr2po-B-v0-10"]))
    with (tmp_path / ".export.lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # another export under way
        other.start()
        other.join(timeout=3)  # an export takes a fraction of a second: this one waits
        assert other.is_alive() and not (tmp_path / "gr2po-B-v0-10-trials.csv").exists()
    other.join(timeout=30)
    assert not other.is_alive()
    with (tmp_path / "studies.csv").open(newline="") as file:
        assert [row["study_name"] for row in csv.DictReader(file)] == ["gr2po-A-v0-10", "gr2po-B-v0-10"]
    assert (tmp_path / "gr2po-B-v0-10-trials.csv").exists() and not list(tmp_path.glob(".*.partial"))


@pytest.mark.parametrize("name", ["trials.csv", "gr2po-X-v0-10.csv"])
def test_restore_refuses_a_file_that_is_not_an_export(tmp_path, name):
    path = tmp_path / name
    path.write_text("number\n")
    with pytest.raises(restore_study.Refused, match=r"is not an export_trials\.py file"):
        restore_study.restore(f"sqlite:///{tmp_path / 'db.db'}", path)
