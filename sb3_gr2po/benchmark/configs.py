"""
Suites and configurations of the benchmark: what a run *is*, fully resolved and hashed.

A run is ``(suite, env, algo, config, seed, budget)``. :func:`resolve_config` turns ``(algo, config,
env)`` into every setting that determines the training (sampler, number of envs, normalisation,
and *all* constructor arguments, defaults included, plus the policy class's defaults), and
:func:`config_hash` hashes that: a row made before a default changed no longer matches the
configuration as shipped, and the report leaves it out.
"""

from __future__ import annotations

import copy
import csv
import hashlib
import inspect
import json
import math
import re
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm

SUITES_FILE = Path(__file__).with_name("suites.yml")
ALGOS = ("gr2po", "grpo", "ppo", "sac", "random")
SAMPLERS = ("envpool", "gymnasium")
# Constructor arguments that are not hyperparameters (they never enter the hash).
_NOT_HYPERPARAMETERS = {"self", "policy", "env", "verbose", "seed", "device", "tensorboard_log", "_init_setup_model"}


@dataclass(frozen=True)
class Run:
    """One cell of a suite's grid."""

    suite: str
    env: str
    algo: str
    config: str
    seed: int
    budget: int

    @property
    def run_id(self) -> str:
        """A file-name-safe, unique name of the run within its suite."""
        return f"{self.env}__{self.algo}__{self.config}__seed{self.seed}__{self.budget}"

    @property
    def key(self) -> tuple[str, str, str, int, int]:
        """What identifies a finished run in the CSV (with the config hash)."""
        return (self.env, self.algo, self.config, self.seed, self.budget)


@dataclass(frozen=True)
class Figure:
    """A figure of some of a suite's entries (an ablation: one value changed each), with their legend labels."""

    name: str  # part of its file name (report.figure_path)
    title: str
    entries: tuple[tuple[str, str, str], ...]  # (algo, config, label)
    #: the entry the others are tested against (``reference:``, Welch's t-test per task), if any
    reference: tuple[str, str] | None = None
    #: transition counts before the budget at which the figure's table is repeated (``at:``), read off the
    #: curves: how fast each value learns, beside where it ends
    at: tuple[int, ...] = ()


@dataclass(frozen=True)
class PaperResult:
    """A number the paper reports for one of a suite's cells (its ``paper:`` key): mean and sample std."""

    env: str
    algo: str
    config: str
    train: tuple[float, float]
    eval: tuple[float, float]


@dataclass(frozen=True)
class Suite:
    """A named grid of runs with its evaluation protocol."""

    name: str
    description: str
    envs: tuple[str, ...]
    budget: int
    entries: tuple[tuple[str, str, tuple[int, ...]], ...]  # (algo, config, seeds)
    evaluations: int = 20
    checkpoints: int = 10
    eval_episodes: int = 10
    normalize: dict[str, tuple[str, str]] | None = None
    source: str = str(SUITES_FILE)  # the YAML file the suite and its configurations come from
    #: a wall-clock suite: every run trains this many seconds (training time, evaluations excluded),
    #: ``budget`` is then only a cap on transitions; evaluations and checkpoints are spread in time
    wall_clock_s: float | None = None
    #: entries that run on some of the suite's envs only (``envs:`` in the entry), e.g. a trial tuned on one task
    entry_envs: tuple[tuple[tuple[str, str], tuple[str, ...]], ...] = ()
    #: figures of groups of entries (``figures:``), drawn instead of one figure of all entries
    figures: tuple[Figure, ...] = ()
    #: a budget per env (``budget: {env: transitions}``, tasks of different sizes); ``budget`` is then the largest
    env_budgets: tuple[tuple[str, int], ...] = ()
    #: the paper's numbers for some of the suite's cells (``paper: {source, results}``), and where they come from
    paper: tuple[PaperResult, ...] = ()
    paper_source: str = ""
    #: pairs of entries whose final eval returns the report tests against each other per task (``compare:``,
    #: Welch's t-test), e.g. a shipped trial against the default it replaced
    comparisons: tuple[tuple[tuple[str, str], tuple[str, str]], ...] = ()

    def budget_of(self, env: str) -> int:
        """The transitions a run on ``env`` trains for (its own budget, or the suite's)."""
        return dict(self.env_budgets).get(env, self.budget)

    def made_at_its_budget(self, row: dict[str, Any]) -> bool:
        """
        Whether a CSV row was trained for this suite's budget: its transitions (the row's key) and, in a wall-clock
        suite, its seconds, which the key does not hold (only the cap): a row of another ``wall_clock_s`` is not
        one of this suite's runs.

        :param row: a row of the suite's CSV (:func:`~sb3_gr2po.benchmark.results.read_rows`)
        """
        if row["timesteps"] != self.budget_of(row["env"]):
            return False
        if self.wall_clock_s is None or row["algo"] == "random":  # a random policy is evaluated, never trained
            return True
        # A run stops at its cap of transitions (fps x seconds reach it; 1 % for rounding of the stored fps), or
        # at the first rollout boundary past its seconds: at most one rollout late, which is well under half the
        # budget in any suite here, while an edited wall_clock_s is a factor (900 s against 600 or 1800). The
        # second of slack is the rounding of the stored seconds.
        reached_cap = row["fps"] * row["wall_s"] >= 0.99 * row["timesteps"]
        return reached_cap or self.wall_clock_s - 1.0 <= row["wall_s"] < 1.5 * self.wall_clock_s

    @property
    def budget_label(self) -> str:
        """The budget as the report and ``list`` print it: ``1,000,000``, or ``Env-a 50,000, Env-b 200,000``."""
        if self.env_budgets:
            return ", ".join(f"{env} {budget:,}" for env, budget in self.env_budgets)
        return f"{self.budget:,}"

    def envs_of(self, algo: str, config: str) -> tuple[str, ...]:
        """The envs the entry ``(algo, config)`` runs on: its own ``envs:`` or, by default, the suite's."""
        return dict(self.entry_envs).get((algo, config), self.envs)

    @property
    def seeds(self) -> tuple[int, ...]:
        """Every seed that some entry of the suite runs."""
        return tuple(sorted({seed for _, _, entry_seeds in self.entries for seed in entry_seeds}))

    def runs(self, seeds: Iterable[int] | None = None) -> list[Run]:
        """
        The grid in the order it is run: seed-major, so a suite stopped part-way has comparable
        seeds of every (env, algo, config) rather than all seeds of a few.

        :param seeds: only these seeds (each entry keeps its own seed list otherwise)
        """
        chosen = None if seeds is None else set(seeds)
        runs: list[Run] = []
        for seed in self.seeds:
            if chosen is not None and seed not in chosen:
                continue
            runs.extend(
                self._runs_on(seed, [(algo, config) for algo, config, entry_seeds in self.entries if seed in entry_seeds])
            )
        return runs

    def fresh_runs(self, seeds: Iterable[int]) -> list[Run]:
        """
        Each entry on those of ``seeds`` that it does not list (a re-check of a reported point on a seed
        of its own, from the documented command), seed-major as :meth:`runs`. An entry that lists a
        seed runs it in :meth:`runs`, not here.
        """
        return [
            run
            for seed in sorted(set(seeds))
            for run in self._runs_on(seed, [(algo, config) for algo, config, listed in self.entries if seed not in listed])
        ]

    def run_of(self, run_id: str) -> Run | None:
        """The run of the grid, or on a seed its entry does not list, that ``run_id`` names (``None``: no such run)."""
        seed = re.fullmatch(r".+__seed(-?\d+)__\d+", run_id)
        if seed is None:
            return None
        # every entry on that seed, matched by Run.run_id itself: the id's format lives in one place
        candidates = self._runs_on(int(seed[1]), [(algo, config) for algo, config, _ in self.entries])
        return next((run for run in candidates if run.run_id == run_id), None)

    def _runs_on(self, seed: int, entries: list[tuple[str, str]]) -> list[Run]:
        return [
            Run(self.name, env, algo, config, seed, self.budget_of(env))
            for algo, config in entries
            for env in self.envs_of(algo, config)
        ]


@cache
def _suites_file(path: str) -> dict[str, Any]:
    with open(path) as file:
        return yaml.safe_load(file)


def load_suites(path: str | Path = SUITES_FILE) -> dict[str, Suite]:
    """
    :param path: a suites YAML file (default: the package's ``suites.yml``)
    :return: the suites by name
    :raises ValueError: on an unknown algorithm or configuration, or a malformed entry
    """
    data = _suites_file(str(path))
    suites = {}
    for name, spec in data["suites"].items():
        entries: list[tuple[str, str, tuple[int, ...]]] = []
        entry_envs: list[tuple[tuple[str, str], tuple[str, ...]]] = []
        for entry in spec["runs"]:
            algo, config, seeds = entry["algo"], entry["config"], tuple(int(seed) for seed in entry["seeds"])
            _config_spec(algo, config, str(path), read_trials=False)  # a typo fails when the suite is read
            if any((algo, config) == (a, c) for a, c, _ in entries):
                raise ValueError(f"suite {name!r} lists {algo}/{config} twice: give it one entry with all its seeds")
            entries.append((algo, config, seeds))
            if "envs" in entry:
                unknown = sorted(set(entry["envs"]) - set(spec["envs"]))
                if unknown or not entry["envs"]:
                    raise ValueError(
                        f"suite {name!r}, {algo}/{config}: envs must be a non-empty subset of the suite's "
                        f"{list(spec['envs'])}, got {entry['envs']!r}"
                    )
                entry_envs.append(((algo, config), tuple(env for env in spec["envs"] if env in entry["envs"])))
        normalize = spec.get("normalize")
        if not isinstance(spec.get("figures") or {}, dict):
            raise ValueError(f"suite {name!r}: figures must be a mapping of a figure's name to its title and entries")
        env_budgets = _env_budgets(name, spec["budget"], spec["envs"])
        smallest = min(budget for _, budget in env_budgets)
        figures = tuple(_figure(name, key, figure, entries, smallest) for key, figure in (spec.get("figures") or {}).items())
        for key in ("evaluations", "checkpoints", "eval_episodes"):
            if key in spec and not _whole_positive(spec[key]):
                raise ValueError(f"suite {name!r}: {key} must be a whole number >= 1, got {spec[key]!r}")
        if isinstance(spec["budget"], dict) and spec.get("wall_clock_s") is not None:
            raise ValueError(f"suite {name!r}: a wall-clock suite (wall_clock_s) takes one budget (a cap), not one per env")
        paper = _paper(name, spec.get("paper"), entries, spec["envs"])
        comparisons = _comparisons(name, spec.get("compare"), entries, dict(entry_envs), spec["envs"])
        suites[name] = Suite(
            name=name,
            description=spec.get("description", ""),
            envs=tuple(spec["envs"]),
            budget=max(budget for _, budget in env_budgets),
            entries=tuple(entries),
            evaluations=int(spec.get("evaluations", 20)),
            checkpoints=int(spec.get("checkpoints", 10)),
            eval_episodes=int(spec.get("eval_episodes", 10)),
            normalize=None if normalize is None else {k: (v[0], v[1]) for k, v in normalize.items()},
            source=str(path),
            wall_clock_s=None if spec.get("wall_clock_s") is None else float(spec["wall_clock_s"]),
            entry_envs=tuple(entry_envs),
            figures=figures,
            env_budgets=env_budgets if isinstance(spec["budget"], dict) else (),
            paper=paper,
            paper_source="" if not paper else str(spec["paper"]["source"]),
            comparisons=comparisons,
        )
    return suites


def _paper(suite: str, spec: Any, entries: list[tuple[str, str, tuple[int, ...]]], envs: list[str]) -> tuple[PaperResult, ...]:
    """
    A suite's ``paper:`` key, what the paper reports for some of its cells: ``{source: "Table I ...", results:
    [{env, algo, config, train: [mean, std], eval: [mean, std]}, ...]}``.
    """
    if spec is None:
        return ()
    where = f"suite {suite!r}, paper"
    if not isinstance(spec, dict) or set(spec) != {"source", "results"} or not str(spec["source"]).strip():
        raise ValueError(f"{where}: give a non-empty source and the results, got {spec!r}")
    results = []
    for item in spec["results"]:
        cell = (item.get("env"), item.get("algo"), item.get("config"))
        if cell[0] not in envs or not any(cell[1:] == (algo, config) for algo, config, _ in entries):
            raise ValueError(f"{where}: {cell} is not a cell of the suite (its envs {envs} and entries)")
        pairs = []
        for key in ("train", "eval"):
            pair = item.get(key)
            if not (
                isinstance(pair, list)
                and len(pair) == 2
                and all(isinstance(v, int | float) and math.isfinite(v) for v in pair)
            ):
                raise ValueError(f"{where}: {cell} {key} must be [mean, sample std], got {pair!r}")
            pairs.append((float(pair[0]), float(pair[1])))
        results.append(PaperResult(cell[0], cell[1], cell[2], pairs[0], pairs[1]))
    return tuple(results)


def _comparisons(
    suite: str,
    spec: Any,
    entries: list[tuple[str, str, tuple[int, ...]]],
    entry_envs: dict[tuple[str, str], tuple[str, ...]],
    envs: list[str],
) -> tuple[tuple[tuple[str, str], tuple[str, str]], ...]:
    """A suite's ``compare:`` key: a list of ``[algo/config, algo/config]`` pairs of its entries."""
    if spec is None:
        return ()
    listed = {f"{algo}/{config}": (algo, config) for algo, config, _ in entries}
    if not isinstance(spec, list):
        raise ValueError(f"suite {suite!r}: compare must be a list of [algo/config, algo/config] pairs, got {spec!r}")
    pairs: list[tuple[tuple[str, str], tuple[str, str]]] = []
    for pair in spec:
        if not (
            isinstance(pair, list)
            and len(pair) == 2
            and all(isinstance(key, str) and key in listed for key in pair)
            and pair[0] != pair[1]
        ):
            raise ValueError(
                f"suite {suite!r}: each item of compare must be two different entries of the suite {sorted(listed)}, "
                f"got {pair!r}"
            )
        first, second = listed[pair[0]], listed[pair[1]]
        if (first, second) in pairs or (second, first) in pairs:
            raise ValueError(f"suite {suite!r}: compare lists {pair[0]} and {pair[1]} twice")
        if not set(entry_envs.get(first, envs)) & set(entry_envs.get(second, envs)):
            raise ValueError(f"suite {suite!r}: compare pairs {pair[0]} and {pair[1]}, which share no env")
        pairs.append((first, second))
    return tuple(pairs)


def _env_budgets(suite: str, spec: Any, envs: list[str]) -> tuple[tuple[str, int], ...]:
    """A suite's ``budget:``, one positive number of transitions or a mapping of each of its envs to one."""
    transitions = "a whole number of transitions >= 1"
    if not isinstance(spec, dict):
        if not _whole_positive(spec):
            raise ValueError(f"suite {suite!r}: budget must be {transitions}, or {{env: transitions}}, got {spec!r}")
        return tuple((env, int(spec)) for env in envs)
    if set(spec) != set(envs):
        raise ValueError(
            f"suite {suite!r}: budget: as a mapping must give each of the suite's envs {list(envs)} its transitions, "
            f"got {sorted(spec)}"
        )
    for env in envs:
        if not _whole_positive(spec[env]):
            raise ValueError(f"suite {suite!r}: budget ({env}) must be {transitions}, got {spec[env]!r}")
    return tuple((env, int(spec[env])) for env in envs)


def _whole_positive(value: Any) -> bool:
    """A count a suite gives (transitions, evaluations, checkpoints): a finite whole number >= 1."""
    is_number = not isinstance(value, bool) and isinstance(value, int | float)
    return is_number and math.isfinite(value) and value >= 1 and value == int(value)


def _figure(suite: str, name: str, spec: Any, entries: list[tuple[str, str, tuple[int, ...]]], budget: int) -> Figure:
    """
    A suite's ``figures:`` item: ``name: {title: ..., entries: {algo/config: legend label, ...}}``, and
    optionally ``reference: algo/config``, one of the entries, the one the others are tested against, and
    ``at: [transitions, ...]``, points before ``budget`` (the suite's smallest per-env budget) at which the
    table is repeated.
    """
    where = f"suite {suite!r}, figure {name!r}"
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", str(name)):
        raise ValueError(f"{where}: a figure's name is part of its file name: letters, digits, '_', '.', '-'")
    if not isinstance(spec, dict) or not {"title", "entries"} <= set(spec) <= {"title", "entries", "reference", "at"}:
        got = sorted(spec) if isinstance(spec, dict) else type(spec).__name__
        raise ValueError(
            f"{where}: give the keys title and entries (and, if the others are tested against one, reference; "
            f"for tables before the budget, at), got {got}"
        )
    at = spec.get("at", [])
    counts = isinstance(at, list) and all(_whole_positive(point) for point in at)
    if not counts or not all(point < budget for point in at) or at != sorted(set(at)):
        raise ValueError(
            f"{where}: at must be a list of increasing whole numbers of transitions below the budget {budget:,}, got {at!r}"
        )
    if not isinstance(spec["title"], str) or not spec["title"].strip():
        raise ValueError(f"{where}: title must be a non-empty string, got {spec['title']!r}")
    if not isinstance(spec["entries"], dict) or not spec["entries"]:
        raise ValueError(f"{where}: entries must be a non-empty mapping of algo/config to its legend label")
    listed = {f"{algo}/{config}": (algo, config) for algo, config, _ in entries}
    unknown = sorted(set(spec["entries"]) - set(listed))
    if unknown:
        raise ValueError(f"{where}: entries must be some of the suite's runs {sorted(listed)}, got unknown {unknown}")
    for key, label in spec["entries"].items():
        if not isinstance(label, str) or not label.strip() or "|" in label:
            raise ValueError(f"{where}: the label of {key} must be a non-empty string without '|', got {label!r}")
    reference = spec.get("reference")
    if reference is not None and not (isinstance(reference, str) and reference in spec["entries"]):
        raise ValueError(f"{where}: reference must be one of its entries {list(spec['entries'])}, got {reference!r}")
    return Figure(
        name,
        spec["title"],
        tuple((*listed[key], label) for key, label in spec["entries"].items()),
        None if reference is None else listed[reference],
        tuple(int(point) for point in at),
    )


def _config_spec(algo: str, config: str, path: str = str(SUITES_FILE), read_trials: bool = True) -> dict[str, Any]:
    """
    :param read_trials: read a ``trial:`` reference's CSV (``False`` only checks that the configuration
        exists, so reading a suites file never needs the repository's tuning files)
    """
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")
    configs = _suites_file(path)["configs"].get(algo, {})
    if config not in configs:
        raise ValueError(f"unknown config {config!r} for algo {algo!r}; known: {sorted(configs)}")
    spec = copy.deepcopy(configs[config])
    if "trial" in spec and read_trials:  # a tuning trial's hyperparameters, from its committed CSV; explicit ones win
        try:
            tuned = trial_hyperparams(spec.pop("trial"), path)
        except ValueError as error:
            raise ValueError(f"config {algo}/{config}: {error}") from None
        spec.setdefault("n_envs", tuned.pop("n_envs"))
        spec["hyperparams"] = {**tuned, **spec.get("hyperparams", {})}
    if "like" in spec:  # inherit everything, then override the hyperparameters named here
        like_algo, like_config = spec.pop("like")
        base = _config_spec(like_algo, like_config, path, read_trials)  # a trial met through `like` too
        base["hyperparams"] = {**base.get("hyperparams", {}), **spec.pop("hyperparams", {})}
        base.update(spec)
        spec = base
    return spec


def trial_hyperparams(reference: Any, suites_file: str | Path = SUITES_FILE) -> dict[str, Any]:
    """
    The hyperparameters of one Optuna trial as a ``gr2po.yml`` entry holds them, from the study's committed
    CSV (``benchmarks/tuning/export_trials.py`` writes its ``yml_hyperparams`` column), so that a
    configuration validating a trial is the trial, not a copy of it typed by hand.

    :param reference: ``{"file": CSV path, relative to the suites file's folder, "number": trial number}``
    :param suites_file: the suites YAML file that names the trial
    :return: the trial's hyperparameters, ``n_envs`` included
    :raises ValueError: on a malformed reference, a missing file, an unknown trial, or a trial without
        ``yml_hyperparams``
    """
    if not (isinstance(reference, dict) and set(reference) == {"file", "number"} and isinstance(reference["number"], int)):
        raise ValueError(f"trial must be {{file: <trials CSV>, number: <int>}}, got {reference!r}")
    path = Path(suites_file).parent / reference["file"]
    if not path.is_file():
        raise ValueError(
            f"trial file {path} does not exist: trial configurations need the repository's benchmarks/tuning/ "
            "files (a source checkout, not the installed package)"
        )
    with path.open(newline="") as file:
        rows = [row for row in csv.DictReader(file) if row["number"] == str(reference["number"])]
    if not rows:
        raise ValueError(f"trial {reference['number']} is not in {path}")
    if not rows[0].get("yml_hyperparams"):
        raise ValueError(f"trial {reference['number']} of {path} has no yml_hyperparams (re-export the study)")
    return dict(json.loads(rows[0]["yml_hyperparams"]))


def algorithm_class(algo: str) -> type[BaseAlgorithm]:
    """The SB3 class that trains ``algo`` (``grpo`` is GR2PO with another estimator)."""
    if algo in ("gr2po", "grpo"):
        from sb3_gr2po.gr2po import GR2PO

        return GR2PO
    if algo == "ppo":
        from stable_baselines3 import PPO

        return PPO
    if algo == "sac":
        from stable_baselines3 import SAC

        return SAC
    raise ValueError(f"{algo!r} has no learning algorithm")


def _signature_defaults(function: Any) -> dict[str, Any]:
    return {
        name: parameter.default
        for name, parameter in inspect.signature(function).parameters.items()
        if name not in _NOT_HYPERPARAMETERS and parameter.default is not inspect.Parameter.empty
    }


def _zoo_entry(algo: str, env_id: str) -> tuple[str, dict[str, Any]]:
    """RL Zoo's published hyperparameters of ``algo`` for ``env_id`` (its -v4 entry for a -v5 id)."""
    import rl_zoo3

    with open(Path(rl_zoo3.__file__).parent / "hyperparams" / f"{algo}.yml") as file:
        entries = yaml.safe_load(file)
    for candidate in (env_id, env_id.replace("-v5", "-v4")):
        if candidate in entries:
            return candidate, dict(entries[candidate])
    raise ValueError(f"RL Zoo publishes no {algo} hyperparameters for {env_id} (nor its -v4 version)")


def zoo_normalize(value: Any) -> dict[str, Any] | None:
    """
    A zoo entry's ``normalize`` as VecNormalize keyword arguments: ``None`` for none, ``{}`` for ``True``,
    the zoo's string convention (``"dict(norm_obs=True, norm_reward=False)"``) evaluated as the zoo does.
    """
    if isinstance(value, str):
        value = eval(value)
    if value is True:
        return {}
    return dict(value) if isinstance(value, dict) else None


def resolve_config(algo: str, config: str, env_id: str, source: str | Path = SUITES_FILE) -> dict[str, Any]:
    """
    Every setting of a run (what :func:`config_hash` hashes): ``sampler``, ``n_envs``, ``normalize`` (VecNormalize
    keyword arguments or ``None``), ``policy``, ``hyperparams`` (all constructor arguments,
    defaults included; ``policy_kwargs`` as the zoo's string) and ``policy_defaults``.

    :param algo: one of :data:`ALGOS`
    :param config: a configuration name of ``suites.yml``
    :param env_id: the task
    :param source: the suites YAML file that defines the configuration
    """
    spec = _config_spec(algo, config, str(source))
    if "zoo" in spec:
        unsupported = sorted(set(spec) - {"zoo", "hyperparams"})
        if unsupported:  # they would be dropped: the run and its hash would both ignore them
            raise ValueError(
                f"config {algo}/{config}: a `zoo:` configuration takes the zoo's sampler, n_envs and normalisation; "
                f"it can override only `hyperparams`, got {unsupported}"
            )
        not_hyperparams = sorted(set(spec.get("hyperparams", {})) & {"n_envs", "normalize", "policy", "n_timesteps"})
        if not_hyperparams:  # the zoo's keys that are not the algorithm's arguments: the branch below takes them apart
            raise ValueError(
                f"config {algo}/{config}: {not_hyperparams} of a `zoo:` configuration are the zoo's entry's, not "
                "hyperparameters to override (the suite's budget is the run's n_timesteps)"
            )
        entry_name, entry = _zoo_entry(spec["zoo"], env_id)
        entry.update(spec.get("hyperparams", {}))  # overrides of the published entry: run and hashed
        normalize = zoo_normalize(entry.pop("normalize", False))
        if normalize is not None and "gamma" in entry:
            normalize = {**normalize, "gamma": entry["gamma"]}  # as the zoo: VecNormalize uses the agent's γ
        spec = {
            "sampler": "gymnasium",
            "n_envs": int(entry.pop("n_envs", 1)),
            "normalize": normalize,
            "policy": entry.pop("policy", "MlpPolicy"),
            "hyperparams": {k: v for k, v in entry.items() if k != "n_timesteps"},
            "zoo_entry": f"rl_zoo3/hyperparams/{spec['zoo']}.yml:{entry_name}",
        }
    spec.setdefault("policy", "MlpPolicy")
    spec.setdefault("normalize", None)
    spec.setdefault("hyperparams", {})
    if spec["sampler"] not in SAMPLERS:
        raise ValueError(f"sampler must be one of {SAMPLERS}, got {spec['sampler']!r}")
    if algo == "random":
        return {"algo": algo, **spec}
    cls = algorithm_class(algo)
    hyperparams = {**_signature_defaults(cls), **spec["hyperparams"]}
    hyperparams.pop("n_envs", None)  # GR2PO's env-id convenience; the runner builds the VecEnv
    if algo in ("gr2po", "grpo") and hyperparams.get("batch_size") is None:
        # the value GR2PO's batch_size=None resolves to, so the hash names the minibatch actually used
        hyperparams["batch_size"] = cls.default_batch_size(hyperparams["n_steps"] * spec["n_envs"])  # type: ignore[attr-defined]
    if isinstance(hyperparams.get("policy_kwargs"), dict):
        raise ValueError('policy_kwargs must be written as the zoo\'s string, e.g. "dict(net_arch=[64, 64])"')
    policy_class = cls.policy_aliases[spec["policy"]] if isinstance(spec["policy"], str) else spec["policy"]
    if algo in ("gr2po", "grpo"):
        # "auto" as the run decides it (the runner passes the decision), so the hash names what was trained
        from sb3_gr2po.common.normalization import policy_adds_normalizer
        from sb3_gr2po.gr2po.policies import ActorPolicy

        normalize = spec["normalize"]
        hyperparams["normalize_observations"] = policy_adds_normalizer(
            hyperparams["normalize_observations"],
            observation_space(env_id),
            parse_policy_kwargs(hyperparams.get("policy_kwargs")),
            env_normalizes=normalize is not None and bool(normalize.get("norm_obs", True)),
            policy_is_flat=policy_class is ActorPolicy,
        )
    return {
        "algo": algo,
        **spec,
        "hyperparams": hyperparams,
        "policy_defaults": {**_signature_defaults(policy_class), **_relative_noise(policy_class, hyperparams, env_id)},
    }


def _relative_noise(policy_class: Any, hyperparams: dict[str, Any], env_id: str) -> dict[str, float]:
    """``{"relative_log_std_init": factor}`` where a run's initial noise is GR2PO's relative default and the factor is
    not :data:`NEUTRAL_RELATIVE_LOG_STD_INIT`; ``{}`` otherwise."""
    from gymnasium import spaces

    from sb3_gr2po.gr2po.policies import RELATIVE_LOG_STD_INIT, ActorPolicy

    if RELATIVE_LOG_STD_INIT == NEUTRAL_RELATIVE_LOG_STD_INIT:
        return {}
    if not (isinstance(policy_class, type) and issubclass(policy_class, ActorPolicy)):
        return {}
    # the subclasses take **kwargs: the default is ActorPolicy's, and an explicit None is the default too
    default = _signature_defaults(ActorPolicy)["log_std_init"]
    log_std_init = (parse_policy_kwargs(hyperparams.get("policy_kwargs")) or {}).get("log_std_init", default)
    if log_std_init is not None or hyperparams.get("use_sde") or not isinstance(action_space(env_id), spaces.Box):
        return {}  # an absolute log std, gSDE's own (0.0), or no Gaussian: the factor is not used
    return {"relative_log_std_init": RELATIVE_LOG_STD_INIT}


@cache
def _spaces(env_id: str) -> tuple[Any, Any]:
    """The task's gymnasium observation and action spaces (EnvPool's are the same; tested in ``tests/test_envpool.py``)."""
    import gymnasium as gym

    env = gym.make(env_id)
    try:
        return env.observation_space, env.action_space
    finally:
        env.close()


def observation_space(env_id: str) -> Any:
    """The task's gymnasium observation space."""
    return _spaces(env_id)[0]


def action_space(env_id: str) -> Any:
    """The task's gymnasium action space."""
    return _spaces(env_id)[1]


def _canonical(value: Any) -> Any:
    """JSON-able form of a resolved setting: classes and functions by their qualified name."""
    if isinstance(value, dict):
        return {str(key): _canonical(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_canonical(item) for item in value]
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    if isinstance(value, type) or callable(value):
        return f"{getattr(value, '__module__', '?')}.{getattr(value, '__qualname__', repr(value))}"
    return repr(value)


#: constructor arguments added after benchmark rows were made, with the value that reproduces the code
#: before them: left out of the hash at that value, so those rows stay current (any other value is hashed)
NEUTRAL_DEFAULTS: dict[str, Any] = {
    "group_by": "rollout_index",
    "return_lookahead": 0,
    "state_baseline": False,
    "normalize_observations": False,  # as resolve_config decides "auto" for the run
}


#: GR2PO policy defaults that changed after benchmark rows were made, with their earlier value. A
#: configuration that sets the key in its ``policy_kwargs`` never used the default, so it is hashed
#: with the earlier value and its rows stay current; one that does not set it is hashed with the new
#: default (its runs changed, its rows are stale).
SUPERSEDED_POLICY_DEFAULTS: dict[str, Any] = {"log_std_init": 0.0}

#: ``log_std_init=None`` scales a factor to the action range (:data:`sb3_gr2po.gr2po.policies.RELATIVE_LOG_STD_INIT`),
#: which the policy's signature does not show. A configuration whose initial noise is that relative default (a Box
#: action space, no gSDE, ``log_std_init`` left to the policy) is resolved with the factor in its ``policy_defaults``,
#: except at this value, the one every earlier row ran with (their hashes stay as they were).
NEUTRAL_RELATIVE_LOG_STD_INIT = -1.0


def parse_policy_kwargs(text: str | None) -> dict[str, Any] | None:
    """
    :param text: ``policy_kwargs`` in the zoo's string form, ``"dict(net_arch=[64, 64], activation_fn=nn.ReLU)"``
    :return: the keyword arguments (``None`` for ``None``)
    """
    if text is None:
        return None
    from torch import nn

    from sb3_gr2po.common.normalization import POLICY_KWARGS_NAMES

    # the zoo's convention for policy_kwargs in YAML, with the names its strings use (nn.ReLU, ...) and GR2PO's own
    return eval(text, {"nn": nn, **POLICY_KWARGS_NAMES})


def config_hash(resolved: dict[str, Any]) -> str:
    """
    :param resolved: the output of :func:`resolve_config`
    :return: 12 hex digits of the SHA-256 of its canonical JSON
    """
    hyperparams = {
        key: value
        for key, value in resolved.get("hyperparams", {}).items()
        if not (key in NEUTRAL_DEFAULTS and value == NEUTRAL_DEFAULTS[key])
    }
    resolved = {**resolved, "hyperparams": hyperparams}
    if resolved.get("algo") in ("gr2po", "grpo") and "policy_defaults" in resolved:
        overridden = set(parse_policy_kwargs(hyperparams.get("policy_kwargs")) or {}) & set(SUPERSEDED_POLICY_DEFAULTS)
        overridden &= set(resolved["policy_defaults"])  # a policy without that argument has no default to replace
        earlier = {key: SUPERSEDED_POLICY_DEFAULTS[key] for key in overridden}
        resolved["policy_defaults"] = {**resolved["policy_defaults"], **earlier}
    text = json.dumps(_canonical(resolved), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:12]
