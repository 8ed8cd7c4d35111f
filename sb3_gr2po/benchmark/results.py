"""
The benchmark's files: one CSV of finished runs per suite, one learning curve per run.

``benchmarks/results/<suite>.csv`` gets one row per finished run, appended under an exclusive
file lock and never twice for the same ``(env, algo, config, seed, timesteps, config_hash)``;
``benchmarks/results/curves/<suite>/<run_id>.csv`` holds that run's curve; when a run is made again
with another configuration (a changed default), the earlier row's curve is kept beside it as
``<run_id>@<config_hash>.csv``.
"""

from __future__ import annotations

import csv
import fcntl
import io
import os
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from sb3_gr2po.common.files import write_atomic  # re-exported: the benchmark's modules import it from here

FIELDS = (
    "env",
    "algo",
    "config",
    "config_hash",
    "seed",
    "timesteps",
    "train_return",
    "eval_return",
    "eval_std",
    "wall_s",
    "fps",
    "git_sha",
    "versions",
    "machine",
)
#: a curve point; ``action_std`` is the policy's mean action std at that point (its exploration noise; empty,
#: read as NaN, where the policy has no state-independent std, e.g. SAC, and in points made before it was recorded);
#: ``gradient_steps`` the optimizer steps of GR2PO's last update before the point (empty for other algorithms);
#: ``cpu_s`` the training process's CPU seconds up to the point, counted as ``wall_s`` is (empty in older points)
CURVE_FIELDS = ("timesteps", "wall_s", "train_return", "eval_return", "eval_std", "action_std", "gradient_steps", "cpu_s")
# fields an older curve (or an algorithm without them) leaves empty: NaN when read
OPTIONAL_CURVE_FIELDS = ("action_std", "gradient_steps", "cpu_s")
_INTS = {"seed", "timesteps"}
_FLOATS = {"train_return", "eval_return", "eval_std", "wall_s", "fps"}


def suite_csv(results_dir: Path, suite: str) -> Path:
    return results_dir / f"{suite}.csv"


def curve_csv(results_dir: Path, suite: str, run_id: str) -> Path:
    return results_dir / "curves" / suite / f"{run_id}.csv"


def stale_curve_csv(results_dir: Path, suite: str, run_id: str, config_hash: str) -> Path:
    """Where the curve of a row made with an earlier configuration is kept once its run is made again."""
    return results_dir / "curves" / suite / f"{run_id}@{config_hash}.csv"


def _parse(row: dict[str, str]) -> dict[str, Any]:
    parsed: dict[str, Any] = dict(row)
    for name in _INTS:
        parsed[name] = int(row[name])
    for name in _FLOATS:
        parsed[name] = float(row[name])
    return parsed


def row_key(row: dict[str, Any]) -> tuple[str, str, str, int, int, str]:
    return (row["env"], row["algo"], row["config"], int(row["seed"]), int(row["timesteps"]), row["config_hash"])


def read_rows(path: Path) -> list[dict[str, Any]]:
    """
    :param path: a suite CSV
    :return: its rows, numbers parsed (``[]`` if the file does not exist or is empty); a torn last line (an append
        cut off: see :func:`_repair_torn_tail`) is left out with a warning, the rest is read
    :raises ValueError: when the header is not the benchmark's schema, or a line inside has too few or many fields
    """
    if not path.exists():
        return []
    text = _read_raw(path)
    if _torn_tail(text):
        warnings.warn(f"{path}: a torn last line (an interrupted append) is left out", stacklevel=2)
        text = text[: text.rfind("\n") + 1]
    return _rows_of(path, text)


def _rows_of(path: Path, text: str) -> list[dict[str, Any]]:
    """The rows of a suite CSV's text (without a torn tail), numbers parsed; ``path`` names the file in errors."""
    if not text:
        return []
    reader = csv.DictReader(io.StringIO(text, newline=""))
    if tuple(reader.fieldnames or ()) != FIELDS:
        raise ValueError(f"{path}: columns {reader.fieldnames} are not the benchmark schema {list(FIELDS)}")
    rows = []
    for row in reader:
        if None in row or None in row.values():  # extra fields, or missing ones
            fields = sum(row[name] is not None for name in FIELDS) + len(row.get(None) or [])  # type: ignore[call-overload]
            raise ValueError(
                f"{path}, line {reader.line_num}: {fields} fields where the schema has {len(FIELDS)}: a line edited by "
                "hand, or two machines' appends interleaved"
            )
        rows.append(_parse(row))
    return rows


def _read_raw(path: Path) -> str:
    """The file's text with its line endings as written (csv's own reading)."""
    with open(path, newline="") as file:
        return file.read()


def _torn_tail(text: str) -> bool:
    """The text ends in a line without its newline that is not a whole row (nor the whole header)."""
    if not text or text.endswith("\n"):
        return False
    (fields,) = list(csv.reader([text[text.rfind("\n") + 1 :]])) or [[]]
    return len(fields) != len(FIELDS)


def _repair_torn_tail(path: Path) -> str:
    """Mend the end of a suite CSV before a row is appended (the caller holds the lock): a whole last row without
    its newline (a hand edit) gets one; a torn line (an append killed part-way: a power cut, a full disk) is cut.
    The row a torn line began is not in the file, so its run is not finished: the runner records it again.

    :return: the file's text as mended (``""`` if there is no file), so that the caller need not read it again
    """
    if not path.exists():
        return ""
    text = _read_raw(path)
    if not text or text.endswith("\n"):
        return text
    with open(path, "r+b") as file:
        if not _torn_tail(text):
            file.seek(0, os.SEEK_END)
            file.write(b"\n")
            text += "\n"
        else:
            keep = len(text[: text.rfind("\n") + 1].encode())
            file.truncate(keep)
            warnings.warn(f"{path}: cut a torn last line of {len(text.encode()) - keep} bytes (an interrupted append)",
                          stacklevel=3)  # fmt: skip
            text = text[: text.rfind("\n") + 1]
        file.flush()
        os.fsync(file.fileno())
    return text


@contextmanager
def locked(path: Path, blocking: bool = True) -> Iterator[bool]:
    """
    Hold an exclusive lock on ``path`` (a hidden file beside it): the lock under which the runner writes a suite's
    CSV, so that a script rewriting the file (``benchmarks/relabel_rows.py``) never loses a row a concurrent run
    appends; and the lock on a run's folder while the run trains and is recorded, so that a second runner of the
    suite on the same work dir leaves it alone.

    :param path: what the lock guards (a suite's CSV, a run's folder)
    :param blocking: wait for the lock (``True``) or give up at once if another process holds it
    :return: whether this process holds the lock (always ``True`` when blocking)
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_name(f".{path.name}.lock"), "w") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def record_run(
    results_dir: Path,
    suite: str,
    run_id: str,
    row: dict[str, Any],
    curve: list[dict[str, Any]] | None,
    current_hash: str,
) -> bool:
    """
    Write a finished run's curve, then its row (the row is what marks the run finished), under the
    suite CSV's lock, unless the row is there already. The run's curve path holds the curve of its
    row made with the configuration that ships (``current_hash``); a row made with another one keeps
    its curve at :func:`stale_curve_csv`. So a current row first moves the curve at the path to the
    place of the last earlier row whose curve is not kept there yet (none: the curve at the path has
    no row, e.g. left by a crash, and is replaced), and an earlier row that arrives late (from another
    machine) does not take the path from the current one.

    :param results_dir: the results folder
    :param suite: the suite's name
    :param run_id: the run's id (its curve's file name)
    :param row: the run's CSV row
    :param curve: its learning curve (``None``: a row without one, from an older worker)
    :param current_hash: the ``config_hash`` of the run's configuration as it ships now
    :return: whether the row was written
    """
    if set(row) != set(FIELDS):
        raise ValueError(f"a benchmark row has the columns {list(FIELDS)}, got {sorted(row)}")
    path = suite_csv(results_dir, suite)
    with locked(path):
        rows = _rows_of(path, _repair_torn_tail(path))
        if any(row_key(existing) == row_key(row) for existing in rows):
            return False
        current = curve_csv(results_dir, suite, run_id)
        if row["config_hash"] != current_hash:
            target = stale_curve_csv(results_dir, suite, run_id, row["config_hash"])
        else:
            target = current
            # the curve at the path is that of the last earlier row whose curve is not kept aside yet
            owners = [
                old["config_hash"]
                for old in rows
                if row_key(old)[:5] == row_key(row)[:5]
                and old["config_hash"] != current_hash
                and not stale_curve_csv(results_dir, suite, run_id, old["config_hash"]).exists()
            ]
            if owners and current.exists():
                os.replace(current, stale_curve_csv(results_dir, suite, run_id, owners[-1]))
        if curve is not None:
            write_curve(target, curve)
        _append(path, row)
        return True


def _append(path: Path, row: dict[str, Any]) -> None:
    """Append one row (the caller holds the lock and checked for duplicates)."""
    new = not path.exists() or path.stat().st_size == 0
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=FIELDS, lineterminator="\n")
    if new:
        writer.writeheader()
    writer.writerow(row)
    with open(path, "a", newline="") as file:
        file.write(buffer.getvalue())
        file.flush()
        os.fsync(file.fileno())


def write_curve(path: Path, curve: list[dict[str, Any]]) -> None:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=CURVE_FIELDS, lineterminator="\n", restval="")  # older points lack fields
    writer.writeheader()
    writer.writerows(curve)
    write_atomic(path, buffer.getvalue().encode())


def read_curve(path: Path) -> list[dict[str, float]]:
    with open(path, newline="") as file:
        return [_curve_point(row) for row in csv.DictReader(file)]


def _curve_point(row: dict[str, str]) -> dict[str, float]:
    """A curve CSV's row as numbers; an optional field is NaN where it is empty or its column is missing (older files)."""
    point = {key: float(row[key]) for key in CURVE_FIELDS if key not in OPTIONAL_CURVE_FIELDS}
    point.update({key: float(row.get(key) or "nan") for key in OPTIONAL_CURVE_FIELDS})
    return point
