"""
``docs/benchmark.md`` and its figures, generated from the suite CSVs and curves alone.

Nothing here is typed by hand: re-running the report on the same files reproduces the page and
the PNGs byte for byte (fixed bootstrap seed, sorted inputs, PNGs without time stamps). Rows whose
``config_hash`` is not the configuration as shipped now are left out and counted.

Statistics, as the field does them: per task, mean ± sample standard deviation over seeds; across
tasks, the interquartile mean (IQM) and the mean of normalised scores, with 95 % stratified-
bootstrap confidence intervals from ``rliable``; learning curves as the mean over seeds with a
95 % t-interval band (from 3 seeds on).
"""

from __future__ import annotations

import json
import math
import re
import textwrap
import warnings
from collections import Counter, defaultdict
from collections.abc import Callable
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from sb3_gr2po.benchmark.configs import Figure, Suite
from sb3_gr2po.benchmark.results import curve_csv, read_curve, read_rows, row_key, suite_csv, write_atomic
from sb3_gr2po.benchmark.training import EVAL_ENVS

BOOTSTRAP_REPS = 2000
BOOTSTRAP_SEED = 0
CURVE_POINTS = 50


def _fmt(value: float) -> str:
    if not math.isfinite(value):
        return "–"
    return f"{value:.0f}" if abs(value) >= 100 else f"{value:.1f}"


def _mean_std(values: list[float]) -> str:
    values = [value for value in values if math.isfinite(value)]
    if not values:
        return "–"
    if len(values) == 1:
        return _fmt(values[0])
    return f"{_fmt(float(np.mean(values)))} ± {_fmt(float(np.std(values, ddof=1)))}"


def _label(algo: str, config: str) -> str:
    return f"{algo}/{config}"


def welch_p(a: list[float], b: list[float]) -> float | None:
    """
    The two-sided p-value of Welch's t-test (unequal variances) that ``a`` and ``b`` have the same mean:
    how the report calls a difference between two entries' final returns real or not.

    :return: ``None`` where it is undefined (fewer than two finite values on a side, or no spread on either)
    """
    from scipy import stats

    a, b = [v for v in a if math.isfinite(v)], [v for v in b if math.isfinite(v)]
    if len(a) < 2 or len(b) < 2 or np.var(a) + np.var(b) == 0:
        return None
    with warnings.catch_warnings():  # one constant side: scipy's precision warning, not the report's business
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(stats.ttest_ind(a, b, equal_var=False).pvalue)


def holm(p_values: list[float | None]) -> list[float | None]:
    """
    Holm's step-down adjustment of a family of p-values (the family-wise error rate): the k-th smallest
    of m is multiplied by ``m - k + 1``, made monotone and capped at 1; an undefined p stays undefined and is
    not counted in m.

    :param p_values: the family's p-values, ``None`` where a test was undefined
    :return: the adjusted p-values, in the same order
    """
    defined = sorted((p, i) for i, p in enumerate(p_values) if p is not None)
    adjusted: list[float | None] = [None] * len(p_values)
    running = 0.0
    for k, (p, i) in enumerate(defined):
        running = max(running, min(1.0, (len(defined) - k) * p))
        adjusted[i] = running
    return adjusted


def _p(value: float | None) -> str:
    if value is None:
        return "–"
    if value < 0.001:
        return "< 0.001"
    shown = f"{value:.2g}"
    # a p of 0.0498 must not read as 0.05, the threshold the docs call a difference real at
    return f"{value:.3g}" if value < 0.05 <= float(shown) else shown


class SuiteResults:
    """The current (non-stale) rows of one suite, grouped by ``(env, algo, config)``."""

    def __init__(self, suite: Suite, results_dir: Path):
        from sb3_gr2po.benchmark.runner import current_hashes

        self.suite = suite
        self.results_dir = results_dir
        hashes = current_hashes(suite)
        self.rows: dict[tuple[str, str, str], list[dict[str, Any]]] = defaultdict(list)
        #: rows made with an earlier configuration of a current ``(env, algo, config)``, by their hash
        self.stale_rows: dict[tuple[str, str, str, str], list[dict[str, Any]]] = defaultdict(list)
        self.stale = 0
        self.foreign = 0  # rows of a budget (transitions or seconds), env or configuration the suite no longer has
        #: current rows on a seed their entry does not list (``run --fresh-seeds``: a re-check of a reported point)
        self.rechecks: list[dict[str, Any]] = []
        listed = {(algo, config): seeds for algo, config, seeds in suite.entries}
        all_rows = read_rows(suite_csv(results_dir, suite.name))
        counts = Counter(row_key(row) for row in all_rows)
        duplicated = sorted(key for key, count in counts.items() if count > 1)
        if duplicated:  # the runner never appends one twice: a merge of two machines' CSVs or a hand edit did
            raise ValueError(
                f"{suite_csv(results_dir, suite.name)}: {len(duplicated)} run(s) recorded more than once, e.g. "
                f"{duplicated[0]} ({counts[duplicated[0]]} rows); keep one row per run (env, algo, config, seed, "
                "budget, config_hash) before reporting: a mean over duplicates would count a seed twice"
            )
        for row in all_rows:
            key = (row["env"], row["algo"], row["config"])
            if key not in hashes or not suite.made_at_its_budget(row):
                self.foreign += 1
            elif row["config_hash"] != hashes[key]:
                self.stale += 1
                self.stale_rows[(*key, row["config_hash"])].append(row)
            elif row["seed"] not in listed[key[1:]]:
                self.rechecks.append(row)
            else:
                self.rows[key].append(row)
        for rows in [*self.rows.values(), *self.stale_rows.values(), self.rechecks]:
            rows.sort(key=lambda row: row["seed"])

    @property
    def labels(self) -> list[tuple[str, str]]:
        """``(algo, config)`` in the suite's order, those with rows only."""
        present = {(algo, config) for _, algo, config in self.rows}
        return [(algo, config) for algo, config, _ in self.suite.entries if (algo, config) in present]

    def mean_eval(self, env: str, algo: str, config: str) -> float | None:
        rows = self.rows.get((env, algo, config))
        return None if not rows else float(np.mean([row["eval_return"] for row in rows]))

    @cached_property
    def _reference_scale(self) -> tuple[dict[str, tuple[float, float]], tuple[str, ...]]:
        references, notes = {}, []
        if self.suite.normalize is not None:
            low, high = self.suite.normalize["low"], self.suite.normalize["high"]
            for env in self.suite.envs:
                lo, hi = self.mean_eval(env, *low), self.mean_eval(env, *high)
                if lo is None or hi is None:
                    continue
                if hi <= lo:  # the scale would flip or divide by zero: the task is left out, and said so
                    notes.append(f"{env}: {_label(*high)} ({_fmt(hi)}) is not above {_label(*low)} ({_fmt(lo)})")
                    continue
                references[env] = (lo, hi)
        return references, tuple(notes)

    @property
    def references(self) -> dict[str, tuple[float, float]]:
        """
        Per task on which eval returns can be normalised, the means of the suite's low and high reference
        configurations there (both have rows, the high one above the low one; the tasks left out are in
        :attr:`reference_notes`); empty without references.
        """
        return self._reference_scale[0]

    @property
    def reference_notes(self) -> tuple[str, ...]:
        """Why a task with rows of both references is left out of the normalisation."""
        return self._reference_scale[1]

    def normalise(self, env: str, value: float) -> float:
        """``(value - low) / (high - low)`` with the :attr:`references` of ``env``."""
        lo, hi = self.references[env]
        return (value - lo) / (hi - lo)

    def normalised(self) -> tuple[dict[str, np.ndarray], list[str], str] | None:
        """
        Per (algo, config): a ``(seeds, tasks)`` matrix of normalised eval returns over the
        :attr:`references`' tasks and the seeds present on every one of them (the aggregate's input).

        :return: the score matrices, the tasks used, and a note on what was left out; ``None``
            without references
        """
        tasks, notes = list(self.references), list(self.reference_notes)
        if not tasks or self.suite.normalize is None:
            return None
        scores: dict[str, np.ndarray] = {}
        for algo, config in self.labels:
            if (algo, config) == self.suite.normalize["low"]:
                continue
            if not set(tasks) <= set(self.suite.envs_of(algo, config)):
                notes.append(f"{_label(algo, config)}: runs on {', '.join(self.suite.envs_of(algo, config))} only")
                continue
            seed_sets = [{row["seed"] for row in self.rows.get((env, algo, config), [])} for env in tasks]
            seeds = sorted(set.intersection(*seed_sets)) if seed_sets else []
            if not seeds:
                notes.append(f"{_label(algo, config)}: no seed finished on every task")
                continue
            matrix = np.empty((len(seeds), len(tasks)))
            for j, env in enumerate(tasks):
                by_seed = {row["seed"]: row["eval_return"] for row in self.rows[(env, algo, config)]}
                matrix[:, j] = [self.normalise(env, by_seed[seed]) for seed in seeds]
            scores[_label(algo, config)] = matrix
        return scores, tasks, "; ".join(notes)


def aggregate_table(scores: dict[str, np.ndarray]) -> list[str]:
    """Markdown rows: IQM and mean normalised score with 95 % stratified-bootstrap CIs (rliable)."""
    from rliable import library as rly
    from rliable import metrics

    def aggregates(matrix: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_iqm(matrix), metrics.aggregate_mean(matrix)])

    # rliable's StratifiedBootstrap draws its indices from numpy's *global* generator (np.random.choice),
    # whatever random_state it is given: seeded here, and put back after, so the page is reproducible. Seeded
    # again for each entry, so an entry's interval does not depend on which entries were resampled before it.
    global_state = np.random.get_state()
    point, interval = {}, {}
    try:
        for label, matrix in scores.items():
            np.random.seed(BOOTSTRAP_SEED)
            with warnings.catch_warnings():
                # arch (rliable's bootstrap) deprecates the RandomState that rliable 1.2 passes it
                warnings.filterwarnings("ignore", message="random_state is deprecated", category=FutureWarning)
                estimate, ci = rly.get_interval_estimates(
                    {label: matrix}, aggregates, reps=BOOTSTRAP_REPS, random_state=np.random.RandomState(BOOTSTRAP_SEED)
                )
            point[label], interval[label] = estimate[label], ci[label]
    finally:
        np.random.set_state(global_state)
    lines = ["| algo/config | runs per task | IQM [95 % CI] | mean [95 % CI] |", "|---|---|---|---|"]
    for label in scores:
        (iqm, mean), ci = point[label], interval[label]
        runs = scores[label].shape[0]
        if runs < 2:  # resampling one run per task gives back that run: a zero-width "interval" that means nothing
            lines.append(f"| {label} | {runs} | {iqm:.2f} [no CI: 1 run] | {mean:.2f} [no CI: 1 run] |")
            continue
        lines.append(
            f"| {label} | {runs} | {iqm:.2f} [{ci[0, 0]:.2f}, {ci[1, 0]:.2f}] | {mean:.2f} [{ci[0, 1]:.2f}, {ci[1, 1]:.2f}] |"
        )
    return lines


def aggregate_caveats(results: SuiteResults, tasks: list[str]) -> str:
    """
    What the aggregate's intervals leave out, and how far its 0 and 1 carry, from the suite's own rows and curves:
    the high reference's spread (its means are taken as constants), where the untrained policies' first evaluation
    already scores high on the scale, what the IQM of few tasks is, and the bootstrap's coverage with few runs.
    """
    normalize = results.suite.normalize
    assert normalize is not None
    high_algo, high_config = normalize["high"]
    spreads = []
    for env in tasks:
        rows = results.rows.get((env, high_algo, high_config), [])
        returns = [row["eval_return"] for row in rows if math.isfinite(row["eval_return"])]
        if len(returns) >= 2 and np.mean(returns) != 0:
            spreads.append(abs(float(np.std(returns, ddof=1) / np.mean(returns))))
    sentences = []
    if spreads:
        sentences.append(
            f"1 is {_label(high_algo, high_config)}'s mean, which the intervals take as a constant: its own spread "
            f"(a sample std of {min(spreads):.0%} to {max(spreads):.0%} of its mean on these tasks) is not in them, "
            "and that entry scores 1 on average by construction."
        )
    learners = [label for label in results.labels if label[0] != "random"]
    high_starts = []
    for env in tasks:
        start = _untrained_return(_learner_curves(results, env, learners))
        if start is not None and results.normalise(env, start) >= 0.5:
            high_starts.append(f"{env} {_fmt(start)}, {results.normalise(env, start):.2f} on the scale")
    if high_starts:
        sentences.append(
            "Where the untrained policies' first evaluation already scores high (" + "; ".join(high_starts) + "), "
            "a score near it says the policy kept what it started with, not that it learned."
        )
    sentences.append(
        f"With {len(tasks)} tasks the IQM of the pooled runs (the middle half) trims whole tasks when they lie apart: "
        "read it beside the table's per-task *normalised* column. With 3 to 5 runs a task the percentile bootstrap "
        f"covers less than its nominal 95 %, and {BOOTSTRAP_REPS} resamples move an interval's ends by about 0.01."
    )
    return " ".join(sentences)


BAND_MIN_SEEDS = 3  # with 2 seeds the t-interval is +-12.7 standard errors: it would fill the axes and say little


def _band(curves: list[list[dict[str, float]]], x_key: str, grid: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Mean over seeds and the half-width of the 95 % t-interval of the mean, on ``grid`` (``None`` under
    :data:`BAND_MIN_SEEDS` seeds)."""
    from scipy import stats

    values = np.array([np.interp(grid, [p[x_key] for p in curve], [p["eval_return"] for p in curve]) for curve in curves])
    mean = values.mean(axis=0)
    if len(curves) < BAND_MIN_SEEDS:
        return mean, None
    half = stats.t.ppf(0.975, len(curves) - 1) * values.std(axis=0, ddof=1) / math.sqrt(len(curves))
    return mean, half


def figure_path(out_dir: Path, suite: Suite, figure: Figure | None = None) -> Path:
    """
    Where a suite's figure goes: ``img/benchmark-<suite>.png``, or a ``figures:`` item's
    ``img/benchmark-<suite>/<name>.png`` (a folder of its own: no suite's name can clash with it).
    """
    name = f"benchmark-{suite.name}.png" if figure is None else f"benchmark-{suite.name}/{figure.name}.png"
    return out_dir / "img" / name


def _image(path: Path, out_dir: Path, alt: str) -> list[str]:
    return [f"![{alt}]({path.relative_to(out_dir).as_posix()})", ""]


def plot_curves(results: SuiteResults, path: Path, figure: Figure | None = None) -> bool:
    """
    Eval return against transitions (top) and against training wall-clock (bottom), one column per task;
    each entry keeps its colour and line style in every column, one legend for all.

    :param figure: only its entries, with its legend labels and title (default: every entry of the suite)
    :return: whether anything was drawn; without a single curve no file is written
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    suite = results.suite
    if figure is None:
        learners = [(algo, config, _label(algo, config)) for algo, config in results.labels if algo != "random"]
    else:
        learners = [entry for entry in figure.entries if (entry[0], entry[1]) in results.labels]
    curves = {}  # (env, algo, config) -> the curves of its rows
    for env in suite.envs:
        for algo, config, _ in learners:
            rows = results.rows.get((env, algo, config), [])
            if found := [curve for row in rows if (curve := _run_curve(results, row))]:
                curves[(env, algo, config)] = found
    if not curves:
        return False
    fig, axes = plt.subplots(2, len(suite.envs), figsize=(4.2 * len(suite.envs), 6.4), squeeze=False, layout="constrained")
    handles, legend = [], []
    for number, (algo, config, label) in enumerate(learners):
        style = {"color": f"C{number % 10}", "linestyle": ("-", "--", ":", "-.")[number // 10 % 4]}
        counts = [len(curves[(env, algo, config)]) for env in suite.envs if (env, algo, config) in curves]
        if not counts:
            continue
        for column, env in enumerate(suite.envs):
            found = curves.get((env, algo, config), [])
            for row_axis, x_key in enumerate(("timesteps", "wall_s") if found else ()):
                # only where every seed has points: no extrapolation before the first or after the last
                start, end = max(curve[0][x_key] for curve in found), min(curve[-1][x_key] for curve in found)
                grid = np.linspace(start, end, CURVE_POINTS)
                mean, half = _band(found, x_key, grid)
                (line,) = axes[row_axis, column].plot(grid, mean, label=label, **style)
                if half is not None:
                    axes[row_axis, column].fill_between(grid, mean - half, mean + half, alpha=0.2, color=style["color"])
        handles.append(line)
        legend.append(f"{label} ({counts[0] if min(counts) == max(counts) else f'{min(counts)}–{max(counts)}'})")
    for column, env in enumerate(suite.envs):
        axes[0, column].set_title(env)
        axes[0, column].set_xlabel("transitions")
        axes[1, column].set_xlabel("training wall-clock [s]")
        for row_axis in range(2):
            axes[row_axis, column].set_ylabel("deterministic eval return")
            axes[row_axis, column].grid(alpha=0.3)
    columns = max(1, min(len(legend), int(1.2 * len(suite.envs))))
    fig.legend(handles, legend, loc="outside lower center", ncols=columns, fontsize=8, title="(seeds)", title_fontsize=8)
    title = suite.name if figure is None else f"{suite.name}, {figure.title}"
    width = int(4.2 * len(suite.envs) * 12)  # characters of a 10 pt title across the figure
    band = f"95 % t-interval band (with {BAND_MIN_SEEDS} seeds or more)"
    fig.suptitle(textwrap.fill(f"{title}: mean over seeds, {band}", width), fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    # No time stamp or version in the PNG: the same CSVs give the same bytes.
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=80, metadata={"Software": None})
    plt.close(fig)
    tmp.replace(path)
    return True


def time_to_reach_table(results: SuiteResults) -> list[str]:
    """
    A wall-clock suite's question: how long each algorithm needs to reach a fixed return. Per task the
    target is halfway from the untrained policies' return (the curves' first evaluations) to the best
    (algo, config)'s mean final evaluation; per (algo, config) the median over all its seeds of the
    training seconds at which a curve first reaches it (linear between the two evaluations around it), a seed
    that never does counted as later than any that does; and how many seeds got there. A median that falls on
    such a seed reads "> budget". A task where no entry ends above where the untrained policies started has no
    target: it is named under the table, with both returns.
    """
    suite = results.suite
    learners = [(algo, config) for algo, config in results.labels if algo != "random"]
    listed = {(algo, config): len(seeds) for algo, config, seeds in suite.entries}
    header = "| env | target return | " + " | ".join(_label(algo, config) for algo, config in learners) + " |"
    lines = [header, "|" + "---|" * (len(learners) + 2)]
    untrained: list[str] = []  # tasks where no entry ends above the untrained policies' return
    for env in suite.envs:
        curves = _learner_curves(results, env, learners)
        start = _untrained_return(curves)
        finals = [np.mean([row["eval_return"] for row in results.rows[(env, *label)]]) for label in learners if curves[label]]
        if start is None or not finals:
            continue
        if max(finals) <= start:  # nothing learned past where it started: no halfway, and the page says so
            untrained.append(f"{env} (untrained {_fmt(start)}, best final mean {_fmt(max(finals))})")
            continue
        target = float(start + 0.5 * (max(finals) - start))
        cells = [env, _fmt(target)]
        for label in learners:
            if env not in suite.envs_of(*label):
                cells.append("—")
                continue
            times = [_time_to_reach(curve, target) for curve in curves[label]]
            reached, total = sum(math.isfinite(t) for t in times), len(times)
            # while seeds are still to run, say so: "(1/1)" would read as every listed seed
            finished = len(results.rows.get((env, *label), []))
            unrun = f", {listed[label] - finished} to run" if finished < listed[label] else ""
            median = float(np.median(times)) if times else math.inf  # inf for each seed that never got there
            if not times:
                cells.append(f"not run yet ({listed[label]} to run)" if not finished else f"no curves ({finished} rows)")
            elif math.isfinite(median):
                cells.append(f"{_fmt(median)} s ({reached}/{total}{unrun})")
            elif reached:
                cells.append(f"> {_fmt(suite.wall_clock_s or 0.0)} s ({reached}/{total}{unrun})")
            else:
                cells.append(f"not reached (0/{total}{unrun})")
        lines.append("| " + " | ".join(cells) + " |")
    if untrained:
        lines += ["", "No target where no entry's mean final return is above the untrained policies' (their curves' "
                  f"first evaluations): {'; '.join(untrained)}."]  # fmt: skip
    return lines


def _learner_curves(
    results: SuiteResults, env: str, learners: list[tuple[str, str]]
) -> dict[tuple[str, str], list[list[dict[str, float]]]]:
    """The learning curves of each (algo, config) on ``env`` (none for an entry that does not run there)."""
    return {
        label: [curve for row in results.rows.get((env, *label), []) if (curve := _run_curve(results, row))]
        if env in results.suite.envs_of(*label)
        else []
        for label in learners
    }


def _untrained_return(curves: dict[tuple[str, str], list[list[dict[str, float]]]]) -> float | None:
    """Where the untrained policies start: the mean of the curves' first evaluations (None without a curve)."""
    starts = [curve[0]["eval_return"] for found in curves.values() for curve in found if curve]
    return float(np.mean(starts)) if starts else None


def best_entry_table(results: SuiteResults) -> list[str]:
    """
    A wall-clock suite's answer: per task, the (algo, config) with the highest mean final eval return for the
    same seconds, the next best, by how much (the difference and the ratio of the means) and Welch's p between
    the two: "ahead" where p < 0.05, "not separated" otherwise. Written only once every entry on the task has
    all its listed seeds ("under way" before, since a best of the seeds in so far is not the answer), and a
    best that ends no higher than the untrained policies started is said to be so.
    """
    suite = results.suite
    # every listed learner, not only those with rows: an entry not run yet anywhere must hold the answer back
    listed = {(algo, config): len(seeds) for algo, config, seeds in suite.entries if algo != "random"}
    lines = ["| env | best (eval return) | next (eval return) | best − next | best / next | Welch's p | verdict |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    for env in suite.envs:
        entries = [label for label in listed if env in suite.envs_of(*label)]
        finished = sum(len(results.rows.get((env, *label), [])) for label in entries)  # listed seeds only
        expected = sum(listed[label] for label in entries)
        if len(entries) < 2 or finished < expected:
            lines.append(f"| {env} | | | | | | under way ({finished} of {expected} runs) |")
            continue
        returns = {label: [row["eval_return"] for row in results.rows[(env, *label)]] for label in entries}
        best, after = sorted(entries, key=lambda label: float(np.mean(returns[label])), reverse=True)[:2]
        first, second = float(np.mean(returns[best])), float(np.mean(returns[after]))
        p = welch_p(returns[best], returns[after])
        ratio = f"{first / second:.2f}" if second > 0 < first else "–"  # a ratio of negative returns says nothing
        verdict = f"{_label(*best)} ahead" if p is not None and p < 0.05 else "not separated"
        start = _untrained_return(_learner_curves(results, env, entries))
        if start is not None and first <= start:
            verdict += f"; no entry above the untrained policies ({_fmt(start)})"
        cells = [env, f"{_label(*best)} ({_mean_std(returns[best])})", f"{_label(*after)} ({_mean_std(returns[after])})"]
        lines.append("| " + " | ".join([*cells, _fmt(first - second), ratio, _p(p), verdict]) + " |")
    return lines


def _time_to_reach(curve: list[dict[str, float]], target: float) -> float:
    """
    The training seconds at which ``curve`` first reaches ``target``: linear between the last evaluation
    below it and the first at or above it (evaluations are far apart in a wall-clock suite); ``inf`` if never.
    """
    for before, point in zip([None, *curve], curve, strict=False):
        if point["eval_return"] >= target:
            if before is None:
                return float(point["wall_s"])
            share = (target - before["eval_return"]) / (point["eval_return"] - before["eval_return"])
            return float(before["wall_s"] + share * (point["wall_s"] - before["wall_s"]))
    return math.inf


def _run_curve(results: SuiteResults, row: dict[str, Any]) -> list[dict[str, float]]:
    """The learning curve of a row's run (empty where it has none)."""
    path = curve_csv(results.results_dir, results.suite.name, _run_id(results.suite, row))
    return read_curve(path) if path.exists() else []


def _last_timesteps(results: SuiteResults, row: dict[str, Any]) -> int | None:
    """The transitions a row's run reached: its curve's last point (None without a curve)."""
    curve = _run_curve(results, row)
    return int(curve[-1]["timesteps"]) if curve else None


def _threads_per_run(row: dict[str, Any]) -> int | None:
    """The most threads a row's run had (its ``machine`` field: "...; N thread(s) per run", one per machine that
    trained it, "A > B"), or None if not stated."""
    found = re.findall(r"(\d+) thread\(s\) per run", str(row.get("machine", "")))
    return max(int(threads) for threads in found) if found else None


def load_table(results: SuiteResults, low: float = 0.9) -> list[str]:
    """
    A wall-clock suite's check that each run had its core: per (env, algo/config), the training process's CPU
    seconds over its training seconds at the end of each run (``cpu_s``/``wall_s`` of the curve's last point;
    near 1.0 for a run alone on its core, less where it waited for the CPU or was paused), and the runs below
    ``low``. Only for runs of one thread (``--threads 1``, as the suites here run): a run of several threads
    may use a core or all of them, so its share says nothing about waiting. "–": a curve made before ``cpu_s``
    was recorded, or a run of several threads.
    """
    suite = results.suite
    lines = ["| env | algo/config | CPU s / training s (per seed) | below " + f"{low} |", "|---|---|---|---|"]
    for env in suite.envs:
        for algo, config in results.labels:
            shares = []
            for row in sorted(results.rows.get((env, algo, config), []), key=lambda row: row["seed"]):
                curve = _run_curve(results, row)
                last = curve[-1] if curve and _threads_per_run(row) == 1 else None
                shares.append((row["seed"], last["cpu_s"] / last["wall_s"] if last and last["wall_s"] > 0 else math.nan))
            if not any(math.isfinite(share) for _, share in shares):
                continue  # no run of one thread with cpu_s recorded
            shown = ", ".join(f"{share:.2f}" if math.isfinite(share) else "–" for _, share in shares)
            below = ", ".join(f"seed {seed}" for seed, share in shares if share < low) or "none"
            lines.append(f"| {env} | {_label(algo, config)} | {shown} | {below} |")
    return lines if len(lines) > 2 else []


def comparison_table(results: SuiteResults) -> list[str]:
    """The suite's ``compare:`` pairs per task: both entries' eval return, their difference and Welch's p."""
    suite = results.suite
    rows, p_values = [], []
    for first, second in suite.comparisons:
        for env in suite.envs:
            if env not in suite.envs_of(*first) or env not in suite.envs_of(*second):
                continue
            a, b = (
                [row["eval_return"] for row in results.rows.get((env, *entry), []) if math.isfinite(row["eval_return"])]
                for entry in (first, second)
            )
            difference = _fmt(float(np.mean(a) - np.mean(b))) if a and b else "–"
            rows.append([env, _label(*first), f"{_mean_std(a)} ({len(a)})", _label(*second), f"{_mean_std(b)} ({len(b)})",
                         difference])  # fmt: skip
            p_values.append(welch_p(a, b))
    lines = [
        "| env | entry | eval return (runs) | against | its eval return (runs) | entry − against | Welch's p | Holm's p |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for cells, p, adjusted in zip(rows, p_values, holm(p_values), strict=True):
        lines.append("| " + " | ".join([*cells, _p(p), _p(adjusted)]) + " |")
    return lines


def _run_id(suite: Suite, row: dict[str, Any]) -> str:
    from sb3_gr2po.benchmark.configs import Run

    return Run(suite.name, row["env"], row["algo"], row["config"], row["seed"], row["timesteps"]).run_id


def suite_section(results: SuiteResults, figure: Path | None, out_dir: Path) -> list[str]:
    suite = results.suite
    seeds = sorted({seed for _, _, entry_seeds in suite.entries for seed in entry_seeds})
    seed_range = f"seed {seeds[0]}" if len(seeds) == 1 else f"seeds {seeds[0]}–{seeds[-1]}"
    if suite.wall_clock_s is not None:
        budget = (
            f"Budget: {suite.wall_clock_s:,.0f} s of training a run (evaluations excluded; at most {suite.budget:,} "
            f"transitions); {seed_range}; evaluation every {suite.wall_clock_s / suite.evaluations:,.0f} s"
        )
    elif suite.env_budgets:
        budget = f"Budget: {suite.budget_label} transitions a run; {seed_range}; {suite.evaluations} evaluations a run"
    else:
        budget = (
            f"Budget: {suite.budget:,} transitions a run; {seed_range}; "
            f"evaluation every {suite.budget // suite.evaluations:,} transitions"
        )
    lines = [
        f"## Suite `{suite.name}`",
        "",
        f"{suite.description} {budget} and at the end, {suite.eval_episodes} episodes each. "
        f"Command: `python -m sb3_gr2po.benchmark run {suite.name}`.",
        "",
        f"Rows: {sum(len(rows) for rows in results.rows.values())} current"
        + (
            f", {results.stale} left out because their `config_hash` is not the configuration as shipped"
            if results.stale
            else ""
        )
        + (
            f", {results.foreign} left out because the suite no longer has their env/configuration/budget"
            if results.foreign
            else ""
        )
        + (f", {len(results.rechecks)} on seeds their entry does not list (re-checks, below)" if results.rechecks else "")
        + ".",
        "",
    ]
    if suite.wall_clock_s is not None:
        lines += _machines_note([row for rows in results.rows.values() for row in rows])
    normalised = results.normalised()
    low, high = (suite.normalize["low"], suite.normalize["high"]) if suite.normalize is not None else (None, None)
    header = "| env | algo/config | seeds | eval return | train return | wall-clock [s] | transitions/s |"
    timed = suite.wall_clock_s is not None  # then the transitions each run reached in its seconds is a result
    if timed:
        header += " transitions reached |"
    if normalised is not None:
        header += " normalised |"
    lines += [header, "|" + "---|" * (header.count("|") - 1)]
    for env in suite.envs:
        for algo, config, listed in suite.entries:  # every entry, so one with no rows yet reads "0/N", not nothing
            if env not in suite.envs_of(algo, config):
                continue
            rows = results.rows.get((env, algo, config), [])
            expected = len(listed)
            if not rows:
                empty = " |" * (int(timed) + int(normalised is not None))
                lines.append(f"| {env} | {_label(algo, config)} | 0/{expected} | | | | |" + empty)
                continue
            learning = algo != "random"
            cells = [
                env,
                _label(algo, config),
                f"{len(rows)}/{expected}",
                _mean_std([row["eval_return"] for row in rows]),
                _mean_std([row["train_return"] for row in rows]) if learning else "",
                _fmt(float(np.mean([row["wall_s"] for row in rows]))) if learning else "",
                _fmt(float(np.mean([row["fps"] for row in rows]))) if learning else "",
            ]
            if timed:  # the mean of the runs' last curve points
                reached = [_last_timesteps(results, row) for row in rows]
                known = [value for value in reached if value is not None]
                cells.append(f"{np.mean(known):,.0f}" if learning and known else "")
            if normalised is not None:  # the mean of all this task's rows (the aggregate takes the seeds every task has)
                mean = results.mean_eval(env, algo, config)
                shown = env in results.references and (algo, config) != low
                cells.append(f"{results.normalise(env, mean):.2f}" if shown and mean is not None else "")
            lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    if normalised is not None:
        scores, tasks, note = normalised
        assert low is not None and high is not None
        lines += [
            f"**Across tasks** ({', '.join(tasks)}): normalised eval return, 0 = {_label(*low)} and "
            f"1 = {_label(*high)} (their per-task means), {BOOTSTRAP_REPS} stratified-bootstrap resamples "
            "(`rliable`), over the seeds finished on every task (the table's *normalised* column takes all of a "
            "task's rows). With fewer than 5 runs per task the intervals are rough.",
            "",
            *aggregate_table(scores),
            "",
            aggregate_caveats(results, tasks),
            "",
        ]
        if note:
            lines += [f"Left out of the aggregate: {note}.", ""]
    if suite.comparisons:
        lines += [
            "**Compared** (the suite's `compare:` pairs): the final eval returns of two entries on the same task, "
            "mean ± sample std (runs), and the two-sided p-value of Welch's t-test (unequal variances) that their "
            "means are equal; with a few seeds a side only a large difference reaches p < 0.05. *Holm's p* adjusts "
            "it for the table's tests taken together (Holm's step-down correction of the family-wise error rate): "
            "a difference is one of the table's real ones at the 5 % level where it is below 0.05.",
            "",
            *comparison_table(results),
            "",
        ]
    if results.stale_rows:
        lines += [
            "**Rows made with an earlier configuration** of the entries above (their `config_hash` is not "
            "the configuration as shipped: a default changed since): left out of the table above and of "
            "the aggregates, shown as they were made.",
            "",
            "| env | algo/config | config_hash | seeds | eval return | train return | commits |",
            "|---|---|---|---|---|---|---|",
        ]
        order = [(env, *label) for env in suite.envs for label in ((a, c) for a, c, _ in suite.entries)]
        in_suite_order = sorted(results.stale_rows.items(), key=lambda item: (order.index(item[0][:3]), item[0][3]))
        for (env, algo, config, made_with), rows in in_suite_order:
            commits = ", ".join(sorted({f"`{row['git_sha']}`" for row in rows}))
            cells = [env, _label(algo, config), f"`{made_with}`", str(len(rows))]
            cells += [_mean_std([row["eval_return"] for row in rows]), _mean_std([row["train_return"] for row in rows])]
            lines.append("| " + " | ".join([*cells, commits]) + " |")
        lines.append("")
    if suite.paper:
        lines += [
            f"**Against the paper** ({suite.paper_source}): this suite's rows beside the paper's numbers for the "
            "same task and method; *ratio*: the mean here over the paper's mean.",
            "",
            "| env | algo/config | seeds | eval return | the paper's | ratio | train return | the paper's | ratio |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for paper in suite.paper:
            rows = results.rows.get((paper.env, paper.algo, paper.config), [])
            cells = [paper.env, _label(paper.algo, paper.config), str(len(rows))]
            for column, (mean, std) in (("eval_return", paper.eval), ("train_return", paper.train)):
                values = [row[column] for row in rows if math.isfinite(row[column])]
                ratio = f"{np.mean(values) / mean:.2f}" if values and mean != 0 else "–"
                cells += [_mean_std(values), f"{_fmt(mean)} ± {_fmt(std)}", ratio]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    if results.rechecks:
        lines += [
            "**Re-checks** (`run --fresh-seeds`: a point of the table on a seed its entry does not list), left "
            "out of the table and the aggregates, next to the entry's listed seeds: their mean ± sample std "
            "and range.",
            "",
            "| env | algo/config | seed | eval return | listed seeds: mean ± std | listed seeds: range |",
            "|---|---|---|---|---|---|",
        ]
        for row in sorted(results.rechecks, key=lambda row: (row["env"], row["algo"], row["config"], row["seed"])):
            key = (row["env"], row["algo"], row["config"])
            reported = [other["eval_return"] for other in results.rows.get(key, [])]
            spread = _mean_std(reported) if reported else "no rows"
            extent = f"{_fmt(min(reported))} to {_fmt(max(reported))}" if reported else ""
            cells = [row["env"], _label(row["algo"], row["config"]), str(row["seed"]), _fmt(row["eval_return"])]
            lines.append("| " + " | ".join([*cells, spread, extent]) + " |")
        lines.append("")
    if suite.wall_clock_s is not None and results.rows:
        lines += [
            f"**Best for the same {suite.wall_clock_s:,.0f} s**: per task the entry with the highest mean final eval "
            'return, the next best, and Welch\'s p between the two ("ahead" where p < 0.05); written once every '
            "entry on the task has all its seeds.",
            "",
            *best_entry_table(results),
            "",
            "**Time to reach a return** (halfway from the untrained policies' return to the best mean final "
            "return of the task): the median over all seeds of the training seconds at which a seed's curve first "
            "reaches it (linear between the evaluations around it; a seed that never does counts as later than "
            "the budget), and the seeds that reached it. A run stops at its first environment step after the "
            "budget, so an update under way then finishes first: the rows' `wall_s` shows by how much.",
            "",
            *time_to_reach_table(results),
            "",
        ]
        load = load_table(results)
        if load:
            lines += [
                "**Did each run have its core?** CPU seconds of the training process (all its threads) over its "
                "training seconds, both without evaluations and checkpoints, for runs of one thread: near 1 for a "
                "run alone on its core, lower where it shared the core or was paused; a run below 0.9 had less than "
                "its budget's compute.",
                "",
                *load,
                "",
            ]
    if figure is not None:
        lines += _image(figure, out_dir, f"{suite.name} learning curves")
    return lines


def figure_sections(results: SuiteResults, out_dir: Path) -> list[str]:
    """
    One section per figure of the suite (``figures:``, e.g. one per ablation): the final eval return of
    its entries per task, mean ± sample std (seeds), the best mean of a task with two or more entries in
    bold, each entry's Welch p against the figure's reference (if it names one), and their curves; then
    the same table at each of the figure's ``at:`` transition counts, read off the curves.
    """
    suite = results.suite
    lines: list[str] = []
    for figure in suite.figures:
        lines += [f"### {suite.name}: {figure.title}", ""]
        if figure.reference is not None:
            lines += [
                "*p*: Welch's t-test (two-sided, unequal variances) of the entry's "
                + ("eval returns" if figure.at else "final eval returns")
                + f" against `{_label(*figure.reference)}`'s on the same task"
                + (": the final ones in the first table, those at the stated transitions in the next." if figure.at else "."),
                "",
            ]
        lines += [*_figure_table(results, figure, lambda row: row["eval_return"]), ""]
        for point in figure.at:
            lines += [
                f"At {point:,} transitions (each curve's eval return there, linear between the two evaluations "
                "around it; a run whose curve ends before has no value):",
                "",
                *_figure_table(results, figure, _curve_value_at(results, point)),
                "",
            ]
        path = figure_path(out_dir, suite, figure)
        if plot_curves(results, path, figure):
            lines += _image(path, out_dir, f"{suite.name}: {figure.title}")
    return lines


def _figure_table(results: SuiteResults, figure: Figure, value_of: Callable[[dict[str, Any]], float | None]) -> list[str]:
    """
    A figure's table: per entry and task the mean ± sample std of ``value_of(row)`` over its rows (``None``
    left out) with their count, Welch's p against the reference's, and each task's best mean in bold.
    """
    suite = results.suite
    values: dict[tuple[str, str, str], list[float]] = {}
    for env in suite.envs:
        for algo, config, _ in figure.entries:
            read = (value_of(row) for row in results.rows.get((env, algo, config), []))
            values[(env, algo, config)] = [float(value) for value in read if value is not None]
    best = {}  # per task, the best mean as printed, where two or more entries have values
    for env in suite.envs:
        shown = [float(np.mean(found)) for (task, *_), found in values.items() if task == env and found]
        best[env] = _fmt(max(shown)) if len(shown) > 1 else None
    lines = ["| " + " | ".join(["value (algo/config)", *suite.envs]) + " |", "|" + "---|" * (len(suite.envs) + 1)]
    for algo, config, label in figure.entries:
        cells = [f"{label} (`{_label(algo, config)}`)"]
        for env in suite.envs:
            found = values[(env, algo, config)]
            if not found:
                cells.append("—")
                continue
            cell = f"{_mean_std(found)} ({len(found)})"
            if figure.reference is not None and (algo, config) != figure.reference:
                cell += f", p {_p(welch_p(found, values[(env, *figure.reference)]))}"
            cells.append(f"**{cell}**" if _fmt(float(np.mean(found))) == best[env] else cell)
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _curve_value_at(results: SuiteResults, timesteps: int) -> Callable[[dict[str, Any]], float | None]:
    """A row's eval return at ``timesteps`` transitions, read off its run's curve (:func:`_value_at`)."""
    return lambda row: _value_at(_run_curve(results, row), timesteps)


def _value_at(curve: list[dict[str, float]], timesteps: int) -> float | None:
    """A curve's eval return at ``timesteps`` transitions: linear between the evaluations around it; ``None`` past its end."""
    for before, point in zip([None, *curve], curve, strict=False):
        if point["timesteps"] == timesteps:
            return float(point["eval_return"])
        if point["timesteps"] > timesteps:
            if before is None:  # the curve starts after it
                return None
            share = (timesteps - before["timesteps"]) / (point["timesteps"] - before["timesteps"])
            return float(before["eval_return"] + share * (point["eval_return"] - before["eval_return"]))
    return None


#: what ``benchmarks/zoo_check.py`` writes into the results folder
ZOO_CHECK = "zoo_check.json"
#: an entry comment's claim in ``hyperparams/gr2po.yml``: "validated at 1M transitions: eval 1114 +- 333 ..."
_VALIDATED = re.compile(
    r"validated at ([^:]+): eval (-?\d+(?:\.\d+)?) \+- (\d+(?:\.\d+)?) \(mean \+- sample std over seeds (\d+)-(\d+)\)"
)


def prediction_interval(mean: float, std: float, n: int, level: float = 0.95) -> tuple[float, float]:
    """
    Where one more draw from the distribution that gave ``n`` values of mean ``mean`` and sample std ``std``
    lands with probability ``level`` (normal values): ``mean ± t(n - 1) · std · sqrt(1 + 1/n)``.
    """
    from scipy import stats

    half = float(stats.t.ppf(0.5 + level / 2, n - 1)) * std * math.sqrt(1 + 1 / n)
    return mean - half, mean + half


def zoo_check_section(path: Path) -> tuple[list[str], list[dict[str, Any]]]:
    """
    The shipped zoo entries trained through the zoo on fresh seeds (``benchmarks/zoo_check.py``), each
    beside what its yml comment claims (the validated mean ± sample std over the reported seeds).

    :param path: the zoo check's JSON
    :return: the section's lines (none without the file) and its rows (for the provenance lines)
    """
    if not path.exists():
        return [], []
    data = json.loads(path.read_text())
    lines = [
        "## The shipped zoo entries through the zoo",
        "",
        f"`python benchmarks/zoo_check.py` ({path.name}): {data['protocol']} *Claim*: the entry's comment in "
        "`hyperparams/gr2po.yml` when the run was made (validated mean ± sample std over the reported seeds); "
        "*95 % prediction interval*: where a fresh seed's eval return lands 19 times in 20 if the claim holds "
        "(mean ± t · std · √(1 + 1/n) over its n seeds, returns taken as normal); *within*: whether it did.",
        "",
        "| env | seed | eval return | transitions | wall-clock [s] | claim | 95 % prediction interval | within |",
        "|---|---|---|---|---|---|---|---|",
    ]
    rows = []
    for env_id, seeds in sorted(data["results"].items()):
        for seed, row in sorted(seeds.items(), key=lambda item: int(item[0])):
            rows.append(row)
            comment = row["entry_comment"]
            claim = _VALIDATED.match(comment)
            if claim is None and comment.startswith("validated at"):
                raise ValueError(f"{path}: {env_id}'s comment claims a validation the report cannot read: {comment[:120]!r}")
            if claim is None:
                claimed, interval, within = "not validated", "–", "–"
            else:
                budget, mean, std = claim.group(1), float(claim.group(2)), float(claim.group(3))
                low, high = prediction_interval(mean, std, int(claim.group(5)) - int(claim.group(4)) + 1)
                claimed, interval = f"{claim.group(2)} ± {claim.group(3)} at {budget}", f"{_fmt(low)} to {_fmt(high)}"
                within = "yes" if low <= row["eval_return"] <= high else "**no**"
            cells = [env_id, seed, _fmt(row["eval_return"]), f"{row['timesteps']:,}", _fmt(row["wall_s"]), claimed]
            cells += [interval, within]
            lines.append("| " + " | ".join(cells) + " |")
    return [*lines, ""], rows


def _machines_note(rows: list[dict[str, Any]]) -> list[str]:
    """
    A wall-clock suite's rows are comparable only on one machine (its seconds buy different work elsewhere), and
    the runner does not keep another machine's rows out (several machines may share a queue): say which it was,
    or that there were several, with the rows of each. Machines are told apart by the rows' ``machine`` field (CPU
    model, cores, threads per run): two identical boxes read as one, a box at two thread counts as two.

    :param rows: the suite's current rows
    """
    machines = Counter(str(row["machine"]) for row in rows)  # the row's description: CPU, cores, threads per run
    if len(machines) <= 1:
        return [f"Every row on one machine description: `{next(iter(machines))}`.", ""] if machines else []
    counts = "; ".join(f"{count} on `{machine}`" for machine, count in sorted(machines.items()))
    return [
        f"**Rows from {len(machines)} machine descriptions** (rows: {counts}): seconds of training buy different "
        "work on each, so the wall-clock comparisons below mix them; compare rows of one machine.",
        "",
    ]


def _provenance(all_rows: list[dict[str, Any]]) -> list[str]:
    lines = ["Made with:", ""]
    for field, title in (("versions", "versions"), ("machine", "machine"), ("git_sha", "commits")):
        values = sorted({row[field] for row in all_rows})
        lines.append(f"- {title}: " + "; ".join(f"`{value}`" for value in values))
    return [*lines, ""]


def write_report(suites: list[Suite], results_dir: Path, out: Path) -> Path:
    """
    :param suites: the suites to report, in page order
    :param results_dir: where their CSVs and curves are
    :param out: the Markdown page; figures go to ``<out folder>/img/`` (:func:`figure_path`)
    :return: ``out``
    """
    out_dir = out.parent
    lines = [
        "# Benchmark",
        "",
        "<!-- Generated by `python -m sb3_gr2po.benchmark report` from benchmarks/results/*.csv: do not edit. -->",
        "",
        "Every number on this page is computed from the per-seed rows in `benchmarks/results/<suite>.csv` "
        "(curves in `benchmarks/results/curves/`), which `python -m sb3_gr2po.benchmark run <suite>` writes, and "
        "from `benchmarks/results/zoo_check.json` (`benchmarks/zoo_check.py`); "
        "suites and configurations are defined in `sb3_gr2po/benchmark/suites.yml`.",
        "",
        "Protocol: *eval return* is the mean return of deterministic actions over the suite's evaluation "
        f"episodes on gymnasium's own env ({EVAL_ENVS} envs, seeds apart from training), under the training "
        "run's observation-normalisation statistics, frozen; *train return* is the mean of the last 100 "
        "training episodes (the paper's training return); *wall-clock* is training time without evaluation. "
        "Per task: mean ± sample standard deviation over seeds. Seeds 42–46 are the reported seeds: no tuning "
        "ran on them (Optuna's trials and the validations use seeds ≥ 1000), but one choice was made after "
        'seeing them, the constructor\'s defaults (docs/experiments.md, "Not a held-out test"; re-checked on '
        "fresh seeds 3000–3004, defaults-1m's re-checks). Wall-clock and "
        "transitions/s depend on the machine and on how many runs shared it (the machine line at the end gives "
        "the threads per run): compare them within this page only.",
        "",
    ]
    all_rows: list[dict[str, Any]] = []
    for suite in suites:
        results = SuiteResults(suite, results_dir)
        all_rows += [row for rows in results.rows.values() for row in rows] + results.rechecks
        figure = figure_path(out_dir, suite)
        drawn = not suite.figures and plot_curves(results, figure)  # a suite with figures: theirs instead
        lines += suite_section(results, figure if drawn else None, out_dir)
        lines += figure_sections(results, out_dir)
    zoo_lines, zoo_rows = zoo_check_section(results_dir / ZOO_CHECK)
    lines += zoo_lines
    all_rows += zoo_rows
    if all_rows:
        lines += _provenance(all_rows)
    page = "\n".join(lines).rstrip() + "\n"
    write_atomic(out, page.encode())
    _remove_unlinked_figures(out_dir, page)
    return out


def _remove_unlinked_figures(out_dir: Path, page: str) -> None:
    """The report's figures the page no longer links (a suite whose rows all went stale, or that got ``figures:``)."""
    linked = {out_dir / link for link in re.findall(r"!\[[^]]*\]\((img/benchmark-[^)]+\.png)\)", page)}
    for path in [*out_dir.glob("img/benchmark-*.png"), *out_dir.glob("img/benchmark-*/*.png")]:
        if path not in linked:
            path.unlink()
    for folder in out_dir.glob("img/benchmark-*/"):
        if folder.is_dir() and not any(folder.iterdir()):
            folder.rmdir()
