"""Write Optuna studies as CSV, the form in which they are committed (the sqlite database is not).

    python benchmarks/tuning/export_trials.py STORAGE [FOLDER] [--study NAME ...]

Per study, ``FOLDER/<study>-trials.csv``: one row a trial, with everything ``trials_dataframe``
knows (number, value, state, start/end times, params, user and system attributes) plus the values
the pruner saw (``intermediate_values_<step>``, one column an evaluation step) and, where today's
converter reads the trial's parameters, ``yml_hyperparams``: the trial as a ``gr2po.yml`` entry (JSON,
full precision), which a benchmark configuration can name (``trial:`` in ``suites.yml``), and ``frozen_trial``:
the trial exactly as Optuna holds it (JSON: state, value, times, parameters with their distributions, user and
system attributes, intermediate values), from which ``restore_study.py`` rebuilds the study on another
machine (the sqlite file is not committed). ``FOLDER/studies.csv``:
one row a study (name, direction, number of trials, user attributes such as the zoo's command line,
and the search space as Optuna's distribution JSON); rows of studies not exported this time are kept.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import fcntl
import json
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TextIO

import optuna
import pandas as pd

from zoo_plugins.hyperparams_opt import yml_hyperparams

TRIAL_ATTRS = (
    "number",
    "value",
    "datetime_start",
    "datetime_complete",
    "duration",
    "params",
    "user_attrs",
    "system_attrs",
    "intermediate_values",
    "state",
)


def study_row(study: optuna.Study) -> dict[str, str]:
    trials = study.get_trials(deepcopy=False)
    distributions: dict[str, str] = {}
    for trial in trials:
        for name, distribution in trial.distributions.items():
            distributions.setdefault(name, optuna.distributions.distribution_to_json(distribution))
    return {
        "study_name": study.study_name,
        "direction": study.direction.name,
        "n_trials": str(len(trials)),
        **{f"user_attrs_{key}": str(value) for key, value in sorted(study.user_attrs.items())},
        "distributions": json.dumps({name: json.loads(d) for name, d in sorted(distributions.items())}, sort_keys=True),
    }


def trial_yml(trial: optuna.trial.FrozenTrial) -> str:
    """The trial as a ``gr2po.yml`` entry (JSON), or ``""`` if its parameters are not today's search space's."""
    try:
        return json.dumps(yml_hyperparams(trial.params), sort_keys=True)
    except KeyError:  # an older search space (e.g. without the group size): nothing to convert
        return ""


def frozen_trial_json(trial: optuna.trial.FrozenTrial) -> str:
    """The trial as Optuna holds it, as JSON: what ``restore_study.py`` needs to add it to a new storage."""
    times = {
        key: None if moment is None else moment.isoformat()
        for key, moment in (("datetime_start", trial.datetime_start), ("datetime_complete", trial.datetime_complete))
    }
    return json.dumps(
        {
            "number": trial.number,
            "state": trial.state.name,
            "value": trial.value,
            **times,
            "params": trial.params,
            "distributions": {
                name: json.loads(optuna.distributions.distribution_to_json(d)) for name, d in trial.distributions.items()
            },
            "user_attrs": trial.user_attrs,
            "system_attrs": trial.system_attrs,
            "intermediate_values": {str(step): value for step, value in trial.intermediate_values.items()},
        },
        sort_keys=True,
    )


def trials_frame(study: optuna.Study) -> pd.DataFrame:
    """The study's trials, a row each: ``trials_dataframe``'s columns, ``yml_hyperparams`` and ``frozen_trial``."""
    frame = study.trials_dataframe(attrs=TRIAL_ATTRS)
    if len(frame):
        trials = study.get_trials(deepcopy=False)
        entries = {trial.number: trial_yml(trial) for trial in trials}
        frame.insert(len(frame.columns) - 1, "yml_hyperparams", frame["number"].map(entries))
        frame["frozen_trial"] = frame["number"].map({trial.number: frozen_trial_json(trial) for trial in trials})
    return frame


@contextlib.contextmanager
def replaced_atomically(path: Path) -> Iterator[TextIO]:
    """A text file written beside ``path`` that replaces it once whole: a kill mid-write leaves the old one."""
    partial = path.with_name(f".{path.name}.partial")
    with partial.open("w", newline="") as file:
        yield file
    partial.replace(path)


def export_studies(storage: str, folder: Path, study_names: Iterable[str] | None = None) -> list[Path]:
    """Write ``<study>-trials.csv`` for each study (all of the storage's by default) and update studies.csv."""
    folder.mkdir(parents=True, exist_ok=True)
    names = list(study_names) if study_names is not None else optuna.get_all_study_names(storage)
    # tune.sh exports while its study runs, two studies at once (one core each), and by hand: one export at a
    # time in a folder, so that none drops another's row of studies.csv or writes over its file half-way.
    with (folder / ".export.lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        studies = {name: optuna.load_study(study_name=name, storage=storage) for name in names}
        frames = {name: trials_frame(study) for name, study in studies.items()}  # read before anything is written
        # The index first: a restore needs the study's row (direction, the zoo's command line) with its trials.
        index = folder / "studies.csv"
        rows = {name: study_row(study) for name, study in studies.items()}
        if index.exists():
            with index.open(newline="") as file:
                kept = {row["study_name"]: row for row in csv.DictReader(file)}
            rows = {**kept, **rows}
        fields = ["study_name", "direction", "n_trials"]
        extra = sorted({key for row in rows.values() for key in row} - {*fields, "distributions"})
        fields = [*fields, *extra, "distributions"]
        with replaced_atomically(index) as file:
            writer = csv.DictWriter(file, fieldnames=fields, restval="")
            writer.writeheader()
            writer.writerows(rows.values())
        written = [index]
        for name, frame in frames.items():
            path = folder / f"{name}-trials.csv"
            with replaced_atomically(path) as file:
                frame.to_csv(file, index=False)
            written.append(path)
    return written


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("storage", help="an Optuna storage URL, e.g. sqlite:///benchmarks/tuning/studies.db")
    parser.add_argument("folder", nargs="?", type=Path, default=Path(__file__).resolve().parent)
    parser.add_argument("--study", action="append", help="only this study (repeatable); default: every study")
    args = parser.parse_args(argv)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    for path in export_studies(args.storage, args.folder, args.study):
        print(path)


if __name__ == "__main__":
    main()
