"""
The benchmark runner: named suites of (env, algo, config, seed, budget), resumable, one CSV row per
finished run, and a report generated from the CSVs alone.

    python -m sb3_gr2po.benchmark list
    python -m sb3_gr2po.benchmark run mujoco-1m --jobs 2
    python -m sb3_gr2po.benchmark run mujoco-1m --only ppo/zoo --seeds 42 43
    python -m sb3_gr2po.benchmark run ablations --only "gr2po/n_envs=32" --envs Hopper-v5 --fresh-seeds 47
    python -m sb3_gr2po.benchmark run mujoco-1m --storage postgresql://user@dbhost/bench   # on every machine
    python -m sb3_gr2po.benchmark report     # a fresh seed's row is set beside the listed seeds' spread

Suites and configurations: ``sb3_gr2po/benchmark/suites.yml``. Protocol and results:
``docs/benchmark.md``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from sb3_gr2po.benchmark.configs import SUITES_FILE, Run, Suite, load_suites
from sb3_gr2po.benchmark.results import read_rows, suite_csv, write_atomic
from sb3_gr2po.common.mujoco_warnings import route_mujoco_warnings


def _select(runs: list[Run], only: list[str] | None, envs: list[str] | None) -> list[Run]:
    if only:
        allowed = {tuple(item.split("/", 1)) if "/" in item else (item, None) for item in only}
        runs = [run for run in runs if (run.algo, run.config) in allowed or (run.algo, None) in allowed]
    if envs:
        runs = [run for run in runs if run.env in envs]
    return runs


def _unknown_filters(suite: Suite, only: list[str] | None, envs: list[str] | None) -> str:
    """What of ``--only`` / ``--envs`` names nothing of the suite (a typo would drop silently), as one message."""
    entries = {(algo, config) for algo, config, _ in suite.entries}
    algos = {algo for algo, _ in entries}
    wrong_only = [item for item in only or []
                  if (tuple(item.split("/", 1)) not in entries if "/" in item else item not in algos)]  # fmt: skip
    wrong_envs = [env for env in envs or [] if env not in suite.envs]
    parts = []
    if wrong_only:
        parts.append(f"--only {' '.join(wrong_only)} (its entries: {' '.join(sorted(f'{a}/{c}' for a, c in entries))})")
    if wrong_envs:
        parts.append(f"--envs {' '.join(wrong_envs)} (its envs: {' '.join(suite.envs)})")
    return "; ".join(parts)


def _list(args: argparse.Namespace) -> int:
    from sb3_gr2po.benchmark.runner import OtherSecondsError, pending_runs

    suites = load_suites(args.suites_file)
    if args.suite and args.suite not in suites:
        print(f"unknown suite {args.suite!r}; known: {sorted(suites)}", file=sys.stderr)
        return 2
    refused = 0
    for name, suite in suites.items():
        if args.suite and name != args.suite:
            continue
        runs = suite.runs()
        try:
            pending = pending_runs(suite, Path(args.results_dir), runs)
        except OtherSecondsError as error:  # the other suites are still listed
            print(f"{name}: {error}", file=sys.stderr)
            refused += 1
            continue
        print(f"{name}: {suite.description}")
        grid = f"{len(suite.envs)} envs x {len(suite.entries)} (algo, config) entries"
        print(f"  {grid}, {suite.budget_label} transitions a run")
        for algo, config, seeds in suite.entries:
            todo = sum(1 for run in pending if (run.algo, run.config) == (algo, config))
            total = len(seeds) * len(suite.envs_of(algo, config))
            print(f"    {algo}/{config}: seeds {list(seeds)}: {total - todo} of {total} finished")
    return 2 if refused else 0


def _run(args: argparse.Namespace) -> int:
    from sb3_gr2po.benchmark.runner import OtherSecondsError, SuiteRunner

    suites = load_suites(args.suites_file)
    if args.suite not in suites:
        print(f"unknown suite {args.suite!r}; known: {sorted(suites)}", file=sys.stderr)
        return 2
    if args.jobs < 1:
        print(f"--jobs must be >= 1, got {args.jobs}", file=sys.stderr)
        return 2
    if args.threads is not None and args.threads < 1:
        print(f"--threads must be >= 1, got {args.threads}", file=sys.stderr)
        return 2
    suite = suites[args.suite]
    unknown = _unknown_filters(suite, args.only, args.envs)
    if unknown:
        print(f"suite {suite.name!r} has no {unknown}", file=sys.stderr)
        return 2
    unlisted = sorted(set(args.seeds or []) - set(suite.seeds))
    if unlisted:
        print(f"--seeds {unlisted}: not among suite {suite.name!r}'s seeds {list(suite.seeds)}; "
              "a seed of its own (a re-check) takes --fresh-seeds", file=sys.stderr)  # fmt: skip
        return 2
    fresh = args.fresh_seeds or []
    # --fresh-seeds alone runs only them (for the entries that do not list them); with --seeds, both
    listed_runs = suite.runs(args.seeds) if args.seeds or not fresh else []
    runs = _select(listed_runs + suite.fresh_runs(fresh), args.only, args.envs)
    if not runs:
        chosen = " ".join(f"--{name.replace('_', '-')} {value}" for name, value in vars(args).items()
                          if name in ("seeds", "fresh_seeds", "only", "envs") and value)  # fmt: skip
        why = " (an entry that lists a seed runs it with --seeds)" if fresh else ""
        print(f"nothing of suite {suite.name!r} matches {chosen}{why}", file=sys.stderr)
        return 2
    runner = SuiteRunner(
        suite,
        Path(args.results_dir),
        Path(args.work_dir),
        jobs=args.jobs,
        threads_per_run=args.threads,
        storage=args.storage,
        progress=not args.no_progress,
    )
    try:  # checked before anything trains, after the rows of the other machines sharing the queue are copied in
        failures = runner.run(runs)
    except OtherSecondsError as error:
        print(error, file=sys.stderr)
        return 2
    if failures:
        print(f"{len(failures)} run(s) failed: {failures}", file=sys.stderr)
        return 1
    return 0


def _train(args: argparse.Namespace) -> int:
    """Internal: one run, in its own process (the runner starts it)."""
    from sb3_gr2po.benchmark.training import FINAL_MODEL, FINAL_STATISTICS, RunTrainer

    suite = load_suites(args.suites_file)[args.suite]
    run = suite.run_of(args.run_id)
    if run is None:
        raise ValueError(f"suite {suite.name!r} has no run {args.run_id!r}")
    run_dir = Path(args.run_dir)
    trainer = RunTrainer(suite, run, run_dir, threads=args.threads)
    row = trainer.train()
    if trainer.model is not None:
        trainer.model.save(run_dir / FINAL_MODEL)
        env = trainer.model.get_env()
        if hasattr(env, "obs_rms"):
            env.save(str(run_dir / FINAL_STATISTICS))  # type: ignore[union-attr]
    write_atomic(run_dir / "result.json", json.dumps({"row": row, "curve": trainer.curve}).encode())
    return 0


def _report(args: argparse.Namespace) -> int:
    from sb3_gr2po.benchmark.report import write_report

    suites = load_suites(args.suites_file)
    results_dir = Path(args.results_dir)
    unknown = sorted(set(args.suites or []) - set(suites))
    if unknown:
        print(f"unknown suite(s) {unknown}; known: {sorted(suites)}", file=sys.stderr)
        return 2
    names = args.suites or [name for name in suites if read_rows(suite_csv(results_dir, name))]
    path = write_report([suites[name] for name in names], results_dir, Path(args.out))
    print(f"wrote {path}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_gr2po.benchmark", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--results-dir", default="benchmarks/results", help="suite CSVs and curves (default: %(default)s)")
    parser.add_argument("--suites-file", default=str(SUITES_FILE), help="suites and configurations (default: the package's)")
    commands = parser.add_subparsers(dest="command", required=True)

    listing = commands.add_parser("list", help="suites, their grids and how much of each is finished")
    listing.add_argument("suite", nargs="?")
    listing.set_defaults(handler=_list)

    run = commands.add_parser("run", help="run (or resume) what is left of a suite")
    run.add_argument("suite")
    run.add_argument("--seeds", type=int, nargs="+", help="only these of the suite's seeds")
    run.add_argument(
        "--fresh-seeds",
        type=int,
        nargs="+",
        help="seeds an entry does not list, run for each such entry selected (a re-check of a reported point)",
    )
    run.add_argument("--only", nargs="+", metavar="ALGO[/CONFIG]", help="only these algorithms/configurations")
    run.add_argument("--envs", nargs="+", help="only these envs")
    run.add_argument("--jobs", type=int, default=2, help="runs at a time on this machine (default: %(default)s)")
    run.add_argument(
        "--threads",
        type=int,
        default=None,
        help="threads of each run (default: the cores / --jobs); e.g. 1 for each of two runners sharing 2 cores",
    )
    run.add_argument("--storage", help="Optuna RDB URL shared by every machine of the suite")
    run.add_argument("--work-dir", default="benchmarks/runs", help="checkpoints of unfinished runs (default: %(default)s)")
    run.add_argument("--no-progress", action="store_true", help="no progress bars")
    run.set_defaults(handler=_run)

    train = commands.add_parser("_train", help=argparse.SUPPRESS)
    train.add_argument("suite")
    train.add_argument("run_id")
    train.add_argument("--run-dir", required=True)
    train.add_argument("--threads", type=int, default=1)
    train.set_defaults(handler=_train)

    report = commands.add_parser("report", help="write docs/benchmark.md and its figures from the CSVs")
    report.add_argument("--out", default="docs/benchmark.md", help="(default: %(default)s)")
    report.add_argument("--suites", nargs="+", help="these suites (default: every suite with rows)")
    report.set_defaults(handler=_report)

    args = parser.parse_args(argv)
    route_mujoco_warnings()  # once per message on stderr, no MUJOCO_LOG.TXT in the working folder
    return int(args.handler(args))


if __name__ == "__main__":
    sys.exit(main())
