"""
Optuna RDB storages shared by several workers: heartbeats, and a safe start on a fresh database.

Used by the zoo integration (tuning studies) and the benchmark runner (its run queue). Workers that
start at the same moment on a fresh database race to create the schema and the study; the losers
get a unique-violation / "already exists" / "database is locked" error that succeeds on a second
try, so exactly those are retried. Anything else (a bad URL, a missing driver, a read-only file)
fails at once. Optuna is imported here only when a storage is made.
"""

from __future__ import annotations

import time
import warnings
from typing import Any

CREATE_ATTEMPTS = 6


def _transient(error: Exception) -> bool:
    """Whether ``error`` is the concurrent-creation race (or a lock), which a retry resolves."""
    from sqlalchemy.exc import IntegrityError, OperationalError, ProgrammingError

    if isinstance(error, IntegrityError):
        return True  # unique violation: another worker inserted the same schema row / study first
    text = str(error).lower()
    if isinstance(error, OperationalError):
        return "locked" in text or "already exists" in text  # sqlite's lock, or its CREATE race
    return isinstance(error, ProgrammingError) and "already exists" in text  # PostgreSQL's CREATE race


def retry_creation(make: Any, attempts: int = CREATE_ATTEMPTS) -> Any:
    """
    ``make()``, retried (with a short back-off) while it fails with the concurrent-creation race.

    :param make: creates the schema or the study, e.g. ``lambda: optuna.create_study(...)``
    :param attempts: how often to try
    """
    import optuna
    from sqlalchemy.exc import SQLAlchemyError

    for attempt in range(attempts):
        try:
            return make()
        except (SQLAlchemyError, optuna.exceptions.DuplicatedStudyError) as error:
            retry = isinstance(error, optuna.exceptions.DuplicatedStudyError) or _transient(error)
            if not retry or attempt == attempts - 1:
                raise
            time.sleep(0.5 * (attempt + 1))  # another worker is creating the schema or the study
    raise AssertionError("unreachable")  # pragma: no cover


def rdb_storage(url: str, heartbeat_interval: int, grace_period: int, max_retry: int) -> Any:
    """
    An ``RDBStorage`` whose workers beat every ``heartbeat_interval`` seconds; a trial whose worker
    has been silent for ``grace_period`` seconds is marked FAIL by the next worker to start a trial,
    and re-enqueued (``max_retry`` times at most) with the same parameters and user attributes.

    :param url: SQLAlchemy URL (``sqlite:///file.db``, ``postgresql://user@host/db``, ...)
    :param heartbeat_interval: seconds between heartbeats
    :param grace_period: seconds of silence after which a running trial is stale
    :param max_retry: how often a stale trial is re-enqueued
    """
    import optuna

    retry = retry_stale_trial_callback(max_retry)
    # Optuna >= 4.9 takes it as heartbeat_stale_trial_callback, older releases as failed_trial_callback
    name = (
        "failed_trial_callback" if retry.__class__.__name__ == "RetryFailedTrialCallback" else "heartbeat_stale_trial_callback"
    )
    callback: dict[str, Any] = {name: retry}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        storage = retry_creation(
            lambda: optuna.storages.RDBStorage(
                url, heartbeat_interval=heartbeat_interval, grace_period=grace_period, **callback
            )
        )
    in_memory = storage.engine.url.database in (None, "", ":memory:")  # one connection, one process: nothing to race
    if storage.engine.dialect.name == "sqlite" and not in_memory:
        serialise_sqlite_transactions(storage.engine)
    return storage


def serialise_sqlite_transactions(engine: Any) -> None:
    """
    Make every transaction on a SQLite ``engine`` take the database's write lock when it begins.

    Optuna pops a queued trial by reading it ``FOR UPDATE``, checking that it is WAITING and setting it
    RUNNING. SQLite has no ``FOR UPDATE``, and Python's sqlite3 driver starts a transaction only at the
    first write, so two processes could both read WAITING and both set RUNNING: they trained the same
    run, and the second to finish crashed on ``UpdateFinishedTrialError``. With ``BEGIN IMMEDIATE`` the
    read and the write are one locked step; the other process waits (the driver's busy timeout) and then
    reads RUNNING. This is SQLAlchemy's documented pysqlite recipe, with IMMEDIATE in place of BEGIN
    (a deferred BEGIN would make the second writer fail with "database is locked" instead). Other
    databases honour ``FOR UPDATE`` and are left as they are. A storage unpickled elsewhere
    (``RDBStorage.__setstate__`` makes a new engine) has lost the listeners: call this on it again.

    :param engine: the storage's SQLAlchemy engine (``RDBStorage.engine``)
    """
    from sqlalchemy import event

    @event.listens_for(engine, "connect")
    def _no_driver_transactions(dbapi_connection: Any, _record: Any) -> None:
        dbapi_connection.isolation_level = None  # the driver emits no BEGIN of its own; the listener below does

    @event.listens_for(engine, "begin")
    def _begin_immediate(connection: Any) -> None:
        connection.exec_driver_sql("BEGIN IMMEDIATE")

    engine.dispose()  # the connections RDBStorage opened to create the schema were made without the listener


def retry_stale_trial_callback(max_retry: int) -> Any:
    """
    Optuna's retry of a stale trial: a FAIL trial's parameters queued again as a WAITING trial, at most
    ``max_retry`` times (its ``retry_history``); the storages' heartbeat calls it, ``restore_study.py`` too.

    :param max_retry: how often a trial is retried
    """
    import optuna

    # Optuna >= 4.9 names the callback for what it does; RetryFailedTrialCallback is its deprecated alias.
    callback_class = getattr(optuna.storages, "RetryHeartbeatStaleTrialCallback", None)
    if callback_class is None:  # pragma: no cover - Optuna < 4.9
        callback_class = optuna.storages.RetryFailedTrialCallback
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return callback_class(max_retry=max_retry)


def create_study(*args: Any, **kwargs: Any) -> Any:
    """``optuna.create_study(*args, **kwargs)``, retried through the creation race (pass ``load_if_exists=True``)."""
    import optuna

    return retry_creation(lambda: optuna.create_study(*args, **kwargs))
