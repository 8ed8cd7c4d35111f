"""
Scheduling a suite: which runs are left, who runs them, and where their results go.

The suite's pending runs are the trials of an Optuna study named ``benchmark-<suite>``: each run is
enqueued once (its id in the trial's user attributes), and ``--jobs`` worker threads pop them in
order, each training its run in a child process (so a crash or an out-of-memory kill costs that run
only). Without ``--storage`` the study lives in memory; with an RDB URL
(``sqlite:///bench.db``, ``postgresql://user@host/db``) every machine that runs the same command
shares the queue, and heartbeats hand a dead worker's run back to the queue
(``RetryHeartbeatStaleTrialCallback``). Finished rows are stored in the study too, and each worker
copies them into its local CSV, so any machine ends with the whole table.

A run is *finished* when the suite CSV has its row with the current ``config_hash``; an
interrupted one restarts from its last checkpoint in ``<work_dir>/<suite>/<run_id>/``.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import optuna
from optuna.trial import TrialState

from sb3_gr2po.benchmark.configs import Run, Suite, config_hash, resolve_config
from sb3_gr2po.benchmark.results import locked, read_rows, record_run, row_key, suite_csv
from sb3_gr2po.benchmark.training import remove_checkpoints
from sb3_gr2po.common.optuna_storage import create_study, rdb_storage

HEARTBEAT_S = 60
GRACE_S = 300
MAX_RETRY = 3


class RunFailedError(RuntimeError):
    """A run's child process exited with an error (its log is in the run folder)."""


def study_name(suite: Suite) -> str:
    return f"benchmark-{suite.name}"


def make_storage(url: str | None) -> optuna.storages.BaseStorage:
    """
    In-memory for one machine; an RDB storage with heartbeats for several.

    :param url: ``None`` or an SQLAlchemy URL (sqlite, PostgreSQL, MySQL)
    """
    if url is None:
        return optuna.storages.InMemoryStorage()
    return rdb_storage(url, heartbeat_interval=HEARTBEAT_S, grace_period=GRACE_S, max_retry=MAX_RETRY)


def current_hashes(suite: Suite) -> dict[tuple[str, str, str], str]:
    """``(env, algo, config) -> config_hash`` of the configurations as they ship now."""
    return {
        (env, algo, config): config_hash(resolve_config(algo, config, env, suite.source))
        for algo, config, _ in suite.entries
        for env in suite.envs_of(algo, config)
    }


class OtherSecondsError(ValueError):
    """A wall-clock suite's CSV holds current rows trained for other seconds than the suite's ``wall_clock_s``."""


def pending_runs(suite: Suite, results_dir: Path, runs: list[Run]) -> list[Run]:
    """
    The runs of ``runs`` that have no row with the current config hash in the suite CSV.

    :param suite: the suite
    :param results_dir: where its CSV is
    :param runs: the runs asked for
    :raises OtherSecondsError: in a wall-clock suite whose CSV holds rows of its current configurations trained for
        other seconds (``wall_clock_s`` was edited): their keys are those of the new runs, whose rows could then never
        be recorded
    """
    hashes = current_hashes(suite)
    rows = read_rows(suite_csv(results_dir, suite.name))
    # rows whose keys the suite's runs have now (current configuration, the transitions cap), but not its seconds
    same_keys = [
        row
        for row in rows
        if hashes.get((row["env"], row["algo"], row["config"])) == row["config_hash"]
        and row["timesteps"] == suite.budget_of(row["env"])
    ]
    other_seconds = sorted({f"{row['wall_s']:.0f} s" for row in same_keys if not suite.made_at_its_budget(row)})
    if other_seconds:
        raise OtherSecondsError(
            f"suite {suite.name!r} now trains {suite.wall_clock_s:.0f} s a run, but its CSV holds runs of "
            f"{', '.join(other_seconds)}: give the new budget a suite of its own (its own CSV)"
        )
    done = {row_key(row) for row in rows}
    return [run for run in runs if (*run.key, hashes[(run.env, run.algo, run.config)]) not in done]


_PRCTL: Any = None
with contextlib.suppress(OSError):  # loaded here, in the parent: between fork and exec the child only calls it
    _PRCTL = ctypes.CDLL("libc.so.6", use_errno=True).prctl


def _die_with_parent() -> None:  # pragma: no cover - runs in the child, between fork and exec
    """Linux: the child gets SIGKILL when the runner dies, so no orphan keeps training a run."""
    if _PRCTL is not None:
        _PRCTL(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


@dataclass
class SuiteRunner:
    """
    Runs the pending runs of a suite.

    :param suite: the suite
    :param results_dir: where ``<suite>.csv`` and ``curves/`` are written
    :param work_dir: where runs keep their checkpoints (``<work_dir>/<suite>/<run_id>/``)
    :param jobs: runs at a time on this machine
    :param threads_per_run: torch and EnvPool threads of each run; by default the machine's cores
        shared out among the ``jobs``. Set it when other processes (a second runner) share the cores:
        two runners of ``--jobs 1`` on this 2-core machine each took 2 threads, and a HalfCheetah-v5 run
        took 688 s instead of about 100 s
    :param storage: Optuna RDB URL shared by several machines, or ``None``
    :param progress: show progress bars (on a terminal)
    """

    suite: Suite
    results_dir: Path
    work_dir: Path
    jobs: int = 2
    threads_per_run: int | None = None
    storage: str | None = None
    progress: bool = True
    failures: list[str] = field(default_factory=list, init=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, init=False)
    _finished: int = field(default=0, init=False)
    _slots: set[int] = field(default_factory=set, init=False)
    _total: int = field(default=0, init=False)
    _overall: Any = field(default=None, init=False)

    @property
    def threads(self) -> int:
        if self.threads_per_run is not None:
            return self.threads_per_run
        return max(1, (os.cpu_count() or 1) // self.jobs)

    def run(self, runs: list[Run]) -> list[str]:
        """
        Enqueue what is pending of ``runs`` and work through the queue.

        :param runs: the runs asked for (those finished already are skipped)
        :return: the ids of the runs that failed
        :raises OtherSecondsError: before anything trains, as :func:`pending_runs`
        """
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        study = create_study(
            study_name=study_name(self.suite),
            storage=make_storage(self.storage),
            load_if_exists=True,
            sampler=optuna.samplers.RandomSampler(seed=0),  # never samples: every trial is enqueued
        )
        self.sync_rows(study)
        if self.storage is not None:
            # A worker killed mid-run left RUNNING trials: past the heartbeat's grace period they are failed
            # and re-enqueued now (Optuna does it otherwise only when a new trial starts, and with nothing
            # waiting none would). One killed less than GRACE_S ago is still RUNNING: run again later.
            optuna.storages.fail_stale_trials(study)
        pending = pending_runs(self.suite, self.results_dir, runs)
        queued = self._enqueue(study, pending)
        self._total = len(pending)
        print(f"{self.suite.name}: {len(runs) - len(pending)} of {len(runs)} runs already finished, {queued} newly queued")
        if self._waiting(study):
            self._overall = self._bar(total=self._total, desc=f"{self.suite.name} runs", position=0)
            study.optimize(self._objective, n_jobs=self.jobs, callbacks=[self._stop_when_drained], catch=(RunFailedError,))
            self._overall.close()
        self.sync_rows(study)
        return self.failures

    # -- queue -------------------------------------------------------------------------------------
    @staticmethod
    def _waiting(study: optuna.Study) -> list[optuna.trial.FrozenTrial]:
        return study.get_trials(deepcopy=False, states=(TrialState.WAITING,))

    def _enqueue(self, study: optuna.Study, pending: list[Run]) -> int:
        hashes = current_hashes(self.suite)
        queued = {
            (trial.user_attrs.get("run"), trial.user_attrs.get("config_hash"))
            for trial in study.get_trials(deepcopy=False, states=(TrialState.WAITING, TrialState.RUNNING))
        }
        count = 0
        for run in pending:
            run_hash = hashes[(run.env, run.algo, run.config)]
            if (run.run_id, run_hash) not in queued:
                study.enqueue_trial({}, user_attrs={"run": run.run_id, "config_hash": run_hash})
                count += 1
        return count

    def _stop_when_drained(self, study: optuna.Study, trial: optuna.trial.FrozenTrial) -> None:
        if not self._waiting(study):
            study.stop()

    def _objective(self, trial: optuna.Trial) -> float:
        run_id, run_hash = trial.user_attrs.get("run"), trial.user_attrs.get("config_hash")
        # by its id, whatever its seed: a machine sharing the queue runs another's fresh-seed re-check too
        run = None if run_id is None else self.suite.run_of(run_id)
        if run is None:  # a trial the queue did not make (queue drained under a race)
            trial.study.stop()
            raise optuna.TrialPruned("no queued run")
        if run_hash != current_hashes(self.suite)[(run.env, run.algo, run.config)]:
            # queued before a default changed: the run is queued again under the current configuration
            raise optuna.TrialPruned(f"{run_id} was queued with an older configuration")
        duplicate = any(
            other.number != trial.number
            and other.user_attrs.get("run") == run_id
            and other.user_attrs.get("config_hash") == run_hash
            and (other.state == TrialState.COMPLETE or (other.state == TrialState.RUNNING and other.number < trial.number))
            for other in trial.study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.RUNNING))
        )
        if duplicate:  # two workers enqueued the same run at the same moment: the earlier trial runs it
            raise optuna.TrialPruned(f"{run_id} is run by another trial")
        # Two runners of one suite on one work dir without a shared --storage each queued every run: the folder's
        # lock, held until the row is written and the checkpoints removed, lets one of them train it; the other
        # leaves a run it finds locked, or already finished since it was queued.
        with locked(self.run_dir(run), blocking=False) as held:
            if not held:
                message = f"{run_id} is being trained by another runner (its folder is locked): left to it"
            elif self._finished_row(run, run_hash):
                message = f"{run_id} was finished by another runner since it was queued"
            else:
                message = ""
            if message:
                print(message, file=sys.stderr, flush=True)
                raise optuna.TrialPruned(message)
            row, curve = self._train_in_child(run)
            if row["config_hash"] != run_hash:
                # The configuration changed while this runner ran (a suite, a yml, a default: this process read them
                # at its start, the child at its own): the row is of today's configuration, so it is recorded as the
                # current one, not as a stale row whose curve the report would never read.
                print(
                    f"{run_id} was queued under config {run_hash} and trained under {row['config_hash']} (the "
                    "configuration changed while this runner ran): recorded under the latter; restart the runner to "
                    "queue the other runs under it",
                    file=sys.stderr,
                    flush=True,
                )
                run_hash = row["config_hash"]
            trial.set_user_attr("row", row)
            trial.set_user_attr("curve", curve)
            self._record(run, row, curve, run_hash)
        return float(row["eval_return"])

    def _finished_row(self, run: Run, run_hash: str) -> bool:
        """Whether the suite's CSV holds ``run``'s row with ``run_hash`` (written by another runner)."""
        return any(row_key(row) == (*run.key, run_hash) for row in read_rows(suite_csv(self.results_dir, self.suite.name)))

    # -- one run -----------------------------------------------------------------------------------
    def run_dir(self, run: Run) -> Path:
        return self.work_dir / self.suite.name / run.run_id

    def _train_in_child(self, run: Run) -> tuple[dict[str, Any], list[dict[str, Any]]]:
        run_dir = self.run_dir(run)
        run_dir.mkdir(parents=True, exist_ok=True)
        (run_dir / "result.json").unlink(missing_ok=True)
        command = [
            sys.executable,
            "-m",
            "sb3_gr2po.benchmark",
            "--suites-file",
            self.suite.source,
            "_train",
            self.suite.name,
            run.run_id,
            "--run-dir",
            str(run_dir),
            "--threads",
            str(self.threads),
        ]
        # One thread per BLAS/OpenMP pool as well: two runs share the 2 cores.
        env = {**os.environ, "OMP_NUM_THREADS": str(self.threads), "OPENBLAS_NUM_THREADS": str(self.threads)}
        with self._lock:
            slot = self._free_slot()
        bar = self._bar(
            total=run.budget, desc=f"{run.env} {run.algo}/{run.config} s{run.seed}", position=slot + 1, leave=False
        )
        try:
            with open(run_dir / "log.txt", "ab") as log:
                process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env, preexec_fn=_die_with_parent)
                while process.poll() is None:
                    time.sleep(1.0)
                    self._show_progress(bar, run_dir)
        finally:
            bar.close()
            with self._lock:
                self._slots.discard(slot)
        result = run_dir / "result.json"
        if process.returncode != 0 or not result.exists():
            tail = (run_dir / "log.txt").read_text(errors="replace").splitlines()[-15:]
            message = f"{run.run_id} failed (exit {process.returncode}); last lines of {run_dir / 'log.txt'}:\n" + "\n".join(
                tail
            )
            self.failures.append(run.run_id)
            print(message, file=sys.stderr)
            raise RunFailedError(message)
        data = json.loads(result.read_text())
        return data["row"], data["curve"]

    def _record(self, run: Run, row: dict[str, Any], curve: list[dict[str, Any]], current_hash: str) -> None:
        """Curve and row (:func:`record_run`; ``current_hash``: the run's, checked current when it started), then clean-up."""
        record_run(self.results_dir, self.suite.name, run.run_id, row, curve, current_hash)
        run_dir = self.run_dir(run)
        remove_checkpoints(run_dir)
        for name in ("state.json", "progress.json"):
            (run_dir / name).unlink(missing_ok=True)
        with self._lock:
            self._finished += 1
            self._overall.update(1)
        self._say(
            f"[{self._finished}/{self._total}] {run.env} {run.algo}/{run.config} seed {run.seed}: eval "
            f"{row['eval_return']:.1f} ± {row['eval_std']:.1f}, train {row['train_return']:.1f}, {row['wall_s']:.0f} s"
        )

    def sync_rows(self, study: optuna.Study) -> int:
        """Copy finished rows (and curves) that other machines stored in the study into the local files."""
        written = 0
        hashes = current_hashes(self.suite)
        for trial in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)):
            row, curve, run_id = trial.user_attrs.get("row"), trial.user_attrs.get("curve"), trial.user_attrs.get("run")
            if row is None or run_id is None:
                continue
            current = hashes.get((row["env"], row["algo"], row["config"]), "")  # "" : a configuration no longer in the suite
            if record_run(self.results_dir, self.suite.name, run_id, row, curve, current):
                written += 1
        return written

    # -- display -----------------------------------------------------------------------------------
    def _free_slot(self) -> int:
        slot = 0
        while slot in self._slots:
            slot += 1
        self._slots.add(slot)
        return slot

    def _bar(self, **kwargs: Any) -> Any:
        from tqdm.auto import tqdm

        # disable=None: bars on a terminal only; a log file gets one line per finished run.
        return tqdm(disable=None if self.progress else True, unit="steps", dynamic_ncols=True, **kwargs)

    @staticmethod
    def _show_progress(bar: Any, run_dir: Path) -> None:
        try:
            progress = json.loads((run_dir / "progress.json").read_text())
        except (OSError, ValueError):
            return
        bar.update(max(0, int(progress["timesteps"]) - bar.n))

    def _say(self, line: str) -> None:
        if self._overall is not None and not self._overall.disable:
            self._overall.write(line)
        else:
            print(line, flush=True)
