"""Rebuild a committed study in a storage that does not hold it (a new machine), so that tune.sh continues it.

    python benchmarks/tuning/restore_study.py STORAGE benchmarks/tuning/gr2po-Ant-v5-1000000-trials.csv

The study's working database (``studies.db``) is a local file that git ignores and a new machine does not
have; what is committed is ``export_trials.py``'s CSV. Its ``frozen_trial`` column holds each trial as
Optuna held it, so the trials are added back unchanged and with their numbers (a suite's ``trial:``
names one by number): values, parameters with their distributions, the pruner's intermediate values,
times, user and system attributes. The study's direction and user attributes (the zoo's command line)
come from ``studies.csv`` in the same folder (without its row: the zoo's direction, maximize). A trial
that was RUNNING when it was exported (the exporting session ended mid-trial) comes back FAIL, and the
heartbeat's own retry callback queues it again (as on the machine that ran it: the same parameters, at
most ``MAX_RETRY`` times, after the restored trials so that their numbers stay); a queued (WAITING) trial
comes back queued. TPE resumes with the full history and nothing counts twice. Refuses (exit 2), leaving
the storage as it was, when the storage already holds the study, the CSV predates the ``frozen_trial``
column or a trial cannot be rebuilt.
"""

from __future__ import annotations

import argparse
import csv
import datetime
import json
import sys
from pathlib import Path
from typing import Any

import optuna

from sb3_gr2po.common.optuna_storage import create_study, retry_stale_trial_callback
from zoo_plugins.experiment_manager import MAX_RETRY

SUFFIX = "-trials.csv"


class Refused(Exception):
    """The study cannot be restored from this file into this storage (the message says why)."""


def frozen_trial(record: dict[str, Any]) -> optuna.trial.FrozenTrial:
    """A trial of ``export_trials.frozen_trial_json``'s JSON, as Optuna's ``FrozenTrial`` (a running one as FAIL)."""
    state = "FAIL" if record["state"] == "RUNNING" else record["state"]
    times = {
        key: None if record[key] is None else datetime.datetime.fromisoformat(record[key])
        for key in ("datetime_start", "datetime_complete")
    }
    if state in ("FAIL", "PRUNED", "COMPLETE") and times["datetime_complete"] is None:  # a finished trial has an end
        times["datetime_complete"] = times["datetime_start"]
    return optuna.trial.FrozenTrial(
        number=record["number"],
        state=optuna.trial.TrialState[state],
        value=record["value"] if state == "COMPLETE" else None,
        params=record["params"],
        distributions={
            name: optuna.distributions.json_to_distribution(json.dumps(d)) for name, d in record["distributions"].items()
        },
        user_attrs=record["user_attrs"],
        system_attrs=record["system_attrs"],
        intermediate_values={int(step): value for step, value in record["intermediate_values"].items()},
        trial_id=record["number"],  # ignored by add_trial, which gives the storage's own id
        **times,
    )


def study_index_row(folder: Path, study_name: str) -> dict[str, str]:
    """The study's row in ``folder/studies.csv``, or the zoo's direction alone if it has none."""
    index = folder / "studies.csv"
    rows: dict[str, dict[str, str]] = {}
    if index.exists():
        with index.open(newline="") as file:
            rows = {row["study_name"]: row for row in csv.DictReader(file)}
    if study_name not in rows:
        print(f"restore_study.py: {index} has no row for {study_name}: direction maximize (the zoo's)", file=sys.stderr)
        return {"direction": "MAXIMIZE"}
    return rows[study_name]


def restore(storage: str, trials_csv: Path) -> optuna.Study:
    """Create the study of ``trials_csv`` in ``storage`` and add its trials back in order; return it."""
    if not trials_csv.name.endswith(SUFFIX):
        raise Refused(f"{trials_csv} is not an export_trials.py file (NAME{SUFFIX})")
    study_name = trials_csv.name[: -len(SUFFIX)]
    if study_name in optuna.get_all_study_names(storage):
        raise Refused(f"{storage} holds study {study_name} already: nothing to restore")
    with trials_csv.open(newline="") as file:
        rows = list(csv.DictReader(file))
    if rows and "frozen_trial" not in rows[0]:
        raise Refused(f"{trials_csv} has no frozen_trial column (exported before it): cannot restore")
    records = sorted((json.loads(row["frozen_trial"]) for row in rows), key=lambda record: record["number"])
    if [record["number"] for record in records] != list(range(len(records))):
        raise Refused(f"{trials_csv} does not hold trials 0..{len(records) - 1}: cannot keep numbers")
    trials = [frozen_trial(record) for record in records]
    index = study_index_row(trials_csv.parent, study_name)
    study = create_study(study_name=study_name, storage=storage, direction=index["direction"].lower())
    try:
        for key, value in index.items():
            if key.startswith("user_attrs_") and value != "":
                study.set_user_attr(key[len("user_attrs_") :], value)
        for record, trial in zip(records, trials, strict=True):
            try:
                study.add_trial(trial)  # checks the trial (its state against its times and value)
            except ValueError as error:
                raise Refused(f"trial {record['number']} ({record['state']}) cannot be rebuilt: {error}") from error
        retry = retry_stale_trial_callback(MAX_RETRY)  # as the zoo's studies have it
        for record, trial in zip(records, trials, strict=True):
            if record["state"] == "RUNNING":  # cut off with its session: queued again, after the numbered ones
                retry(study, study.trials[trial.number])
    except BaseException:
        optuna.delete_study(study_name=study_name, storage=storage)  # no half-made study to continue from
        raise
    return study


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("storage", help="an Optuna storage URL, e.g. sqlite:///benchmarks/tuning/studies.db")
    parser.add_argument("trials_csv", type=Path, help="export_trials.py's NAME-trials.csv (studies.csv beside it)")
    args = parser.parse_args(argv)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        study = restore(args.storage, args.trials_csv)
    except Refused as refusal:
        print(f"restore_study.py: {refusal}", file=sys.stderr)
        sys.exit(2)
    states = [trial.state.name for trial in study.trials]
    counts = ", ".join(f"{states.count(state)} {state.lower()}" for state in sorted(set(states)))
    print(f"restored study {study.study_name} in {args.storage}: {len(states)} trials ({counts})")


if __name__ == "__main__":
    main()
