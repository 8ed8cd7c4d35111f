"""benchmarks/tuning: a study exported to CSV (export_trials.py) is rebuilt on another machine (restore_study.py)."""

from __future__ import annotations

import csv
import importlib.util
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
    """A study as a session leaves it when its machine goes: finished trials of every kind, one still running."""
    study = optuna.create_study(study_name="gr2po-Task-v0-1000", storage=storage, direction="maximize")
    study.set_user_attr("command", "python -m rl_zoo3.train --algo gr2po -optimize ...")
    params = [
        {"lr": 3.1e-4, "n_steps_pow": 7, "target_kl": None, "net_arch": "tiny"},
        {"lr": 1.234567890123e-3, "n_steps_pow": 10, "target_kl": 0.05, "net_arch": "small"},
        {"lr": 2e-5, "n_steps_pow": 5, "target_kl": 0.01, "net_arch": "small"},
        {"lr": 7e-3, "n_steps_pow": 6},  # a conditional space: this trial never drew the other two
    ]
    for number, (state, value) in enumerate([("COMPLETE", 812.5), ("PRUNED", None), ("FAIL", None), ("COMPLETE", -3.25)]):
        distributions = {name: DISTRIBUTIONS[name] for name in params[number]}
        trial = optuna.trial.create_trial(
            params=params[number],
            distributions=distributions,
            value=value,
            state=optuna.trial.TrialState[state],
            user_attrs={"n_steps": 2 ** params[number]["n_steps_pow"]},
            system_attrs={"tpe:relative_params": ["lr"]} if number == 0 else {},
            intermediate_values={1: 10.0 * number, 2: 20.5 * number} if state != "FAIL" else {},
        )
        study.add_trial(trial)
    running = study.ask(fixed_distributions=DISTRIBUTIONS)  # the trial under way when the machine went
    running.report(42.0, step=1)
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


def test_a_restored_study_holds_every_trial_as_it_was_and_reruns_the_one_cut_off(tmp_path):
    before = session_cut_off(f"sqlite:///{tmp_path / 'old.db'}")
    export_trials.export_studies(f"sqlite:///{tmp_path / 'old.db'}", tmp_path)
    storage = f"sqlite:///{tmp_path / 'new.db'}"  # the next session's machine: an empty storage
    after = restore_study.restore(storage, tmp_path / "gr2po-Task-v0-1000-trials.csv")
    old, new = before.trials, optuna.load_study(study_name=before.study_name, storage=storage).trials
    assert [comparable(trial) for trial in new[:4]] == [comparable(trial) for trial in old[:4]]  # numbers kept
    assert new[0].params["target_kl"] is None and new[0].params["lr"] == 3.1e-4
    assert new[1].params["lr"] == 1.234567890123e-3  # full precision through the CSV
    assert new[3].params == {"lr": 7e-3, "n_steps_pow": 6}  # a parameter it never drew is not invented
    # the cut-off trial: FAIL (it counts towards nothing), its parameters queued to run again
    assert new[4].state.name == "FAIL" and new[4].intermediate_values == {1: 42.0}
    assert new[5].state.name == "WAITING" and new[5].params == {} and len(new) == 6
    assert after.get_trials(states=(optuna.trial.TrialState.WAITING,))[0].system_attrs["fixed_params"] == old[4].params
    assert after.user_attrs == before.user_attrs and after.direction == before.direction
    assert after.best_trial.number == 0 and after.best_value == 812.5
    # the pruner sees what it saw: the same intermediate values at the same steps of finished trials
    assert [t.intermediate_values for t in new[:4]] == [t.intermediate_values for t in old[:4]]


def test_restore_refuses_a_storage_that_holds_the_study_and_an_old_export(tmp_path):
    storage = f"sqlite:///{tmp_path / 'old.db'}"
    session_cut_off(storage)
    export_trials.export_studies(storage, tmp_path)
    exported = tmp_path / "gr2po-Task-v0-1000-trials.csv"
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
    (old_export.parent / "studies.csv").write_bytes((tmp_path / "studies.csv").read_bytes())
    fresh = f"sqlite:///{tmp_path / 'new.db'}"
    refused = subprocess.run([*command[:2], fresh, str(old_export)], capture_output=True, text=True)
    assert refused.returncode == 2 and "has no frozen_trial column" in refused.stderr
    assert optuna.get_all_study_names(fresh) == []  # nothing half-made
    restored = subprocess.run([*command[:2], fresh, str(exported)], capture_output=True, text=True)
    assert restored.returncode == 0, restored.stderr
    assert "6 trials (2 complete, 2 fail, 1 pruned, 1 waiting)" in restored.stdout


def test_export_keeps_every_studys_row_in_the_index(tmp_path):
    """Two studies exported one after the other (tune.sh exports while it runs): studies.csv keeps both rows."""
    storage = f"sqlite:///{tmp_path / 'db.db'}"
    for name in ("gr2po-A-v0-10", "gr2po-B-v0-10"):
        study = optuna.create_study(study_name=name, storage=storage)
        study.add_trial(optuna.trial.create_trial(params={"lr": 1e-3}, distributions={"lr": DISTRIBUTIONS["lr"]}, value=1.0))
        export_trials.export_studies(storage, tmp_path, [name])
    with (tmp_path / "studies.csv").open(newline="") as file:
        assert [row["study_name"] for row in csv.DictReader(file)] == ["gr2po-A-v0-10", "gr2po-B-v0-10"]
    assert not list(tmp_path.glob(".*.partial"))


@pytest.mark.parametrize("name", ["trials.csv", "gr2po-X-v0-10.csv"])
def test_restore_refuses_a_file_that_is_not_an_export(tmp_path, name):
    path = tmp_path / name
    path.write_text("number\n")
    with pytest.raises(restore_study.Refused, match=r"is not an export_trials\.py file"):
        restore_study.restore(f"sqlite:///{tmp_path / 'db.db'}", path)
