"""The README's quick start runs as written, also in the environment the README's own install makes."""

import csv
import itertools
import math
import re
import statistics
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.mark.slow
def test_readme_quick_start_runs(tmp_path, monkeypatch):
    block = re.search(r"## Quick start\n\n```python\n(.*?)```", README.read_text(), re.S)
    assert block is not None, "README lost its quick-start block"
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(block.group(1), "README.md quick start", "exec"), namespace)
    assert (tmp_path / "gr2po_cartpole.zip").is_file()
    assert namespace["action"].shape == (16,)


def _python_blocks() -> list[tuple[str, int, str]]:
    """Every ```python block of the README and docs/: (page, line, code)."""
    blocks = []
    for page in [README, *sorted((README.parent / "docs").glob("*.md"))]:
        text = page.read_text()
        for match in re.finditer(r"```python\n(.*?)```", text, re.S):
            blocks.append((page.name, text[: match.start()].count("\n") + 1, match.group(1)))
    return blocks


def test_every_docs_python_block_defines_what_it_uses_and_imports_what_exists():
    """A snippet a user pastes must not stop at a NameError (docs/distributed.md called make_vec_env without
    importing it) or an ImportError: every name a block reads is assigned, imported or a builtin, and every
    ``from module import name`` names something the module has."""
    import ast
    import builtins
    import importlib
    import symtable

    blocks = _python_blocks()
    assert len(blocks) >= 7, [(page, line) for page, line, _ in blocks]
    for page, line, code in blocks:
        top = symtable.symtable(code, f"{page}:{line}", "exec")
        defined = {symbol.get_name() for symbol in top.get_symbols() if symbol.is_assigned() or symbol.is_imported()}
        undefined: set[str] = set()
        tables = [top]
        while tables:
            table = tables.pop()
            tables += table.get_children()
            for symbol in table.get_symbols():
                reads_a_global = symbol.is_referenced() and (table is top or symbol.is_global())
                if reads_a_global and symbol.get_name() not in defined and not hasattr(builtins, symbol.get_name()):
                    undefined.add(symbol.get_name())
        assert not undefined, (page, line, sorted(undefined))
        for node in ast.walk(ast.parse(code)):
            if isinstance(node, ast.ImportFrom) and node.module:
                module = importlib.import_module(node.module)
                for alias in node.names:
                    assert hasattr(module, alias.name), (page, line, node.module, alias.name)
            elif isinstance(node, ast.Import):  # onnxruntime too: the tests' extras install it
                for alias in node.names:
                    importlib.import_module(alias.name)


@pytest.mark.slow
def test_readme_quick_start_runs_after_the_readmes_own_install(tmp_path):
    """A fresh venv with only `pip install -e ".[mujoco]"` (torch first, as the README says): no test extras."""
    root = README.parent
    install = re.search(r'^pip install (-e "\.\[mujoco\]") && python -m sb3_gr2po$', README.read_text(), re.M)
    assert install is not None, "README lost its install line"
    block = re.search(r"## Quick start\n\n```python\n(.*?)```", README.read_text(), re.S)
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "-q"]
    # the README's PyTorch line fetches PyTorch's CPU wheel; CI's machine has it as a local file instead
    subprocess.run([*pip, f"torch=={torch_version()}"], check=True, timeout=900)
    subprocess.run([*pip, "-e", f"{root}[mujoco]"], check=True, timeout=900)
    script = tmp_path / "quick_start.py"
    script.write_text(block.group(1))
    run = subprocess.run(
        [str(venv / "bin" / "python"), str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=600
    )
    assert run.returncode == 0, run.stderr[-3000:]
    assert (tmp_path / "gr2po_cartpole.zip").is_file()


def torch_version() -> str:
    import torch

    return torch.__version__.split("+")[0]


def test_the_parameters_table_states_the_constructors_defaults():
    """docs/gr2po.md gives the reason for each default; the defaults themselves come from the signature."""
    import ast
    import inspect

    from sb3_gr2po import GR2PO

    page = (README.parent / "docs" / "gr2po.md").read_text()
    table = page.split("\n## Parameters\n", 1)[1].split("\n## ", 1)[0]
    signature = inspect.signature(GR2PO.__init__).parameters
    checked = []
    for line in table.splitlines():
        cells = [cell.strip() for cell in line.strip("|").split("|")]
        name = re.match(r"`(\w+)`", cells[0]) if len(cells) >= 3 else None  # a reason may hold a "|"
        if name is None or name.group(1) == "parameter":
            continue
        documented = ast.literal_eval(cells[1].split("→")[0].strip().strip("`"))
        assert name.group(1) in signature, f"docs/gr2po.md documents {name.group(1)}, which GR2PO does not take"
        assert documented == signature[name.group(1)].default, (name.group(1), documented)
        checked.append(name.group(1))
    assert {"n_envs", "n_steps", "batch_size", "learning_rate", "gamma", "advantage_clip", "advantage_estimator"} <= set(
        checked
    )


def test_the_readmes_test_command_is_what_ci_runs():
    """README's install + test line, the Makefile's `pytest` target and .ci/run (`make ci`) agree."""
    root = README.parent
    line = re.search(r'^pip install -e "\.\[tests\]" && (.+)$', README.read_text(), re.M)
    assert line is not None, "README lost its test line"
    makefile = (root / "Makefile").read_text()
    recipe = re.search(r"^pytest:\n\t(.+)$", makefile, re.M)
    assert recipe is not None and recipe.group(1) == line.group(1)
    assert re.search(r"^ci:.*\bpytest\b", makefile, re.M)
    ci = (root / ".ci" / "run").read_text()
    assert re.search(r'^python -m pip install -q -e "\.\[tests\]"$', ci, re.M)
    assert re.search(r"^make ci$", ci, re.M)


def test_the_distributed_table_is_the_committed_measurement():
    """docs/distributed.md's cost table states what benchmarks/results/distributed_scaling.json holds."""
    import json

    root = README.parent
    record = json.loads((root / "benchmarks" / "results" / "distributed_scaling.json").read_text())
    page = (root / "docs" / "distributed.md").read_text()
    for world in ("1", "2"):
        medians = record["medians"][world]
        measured = record["bytes_per_update_measured"][world]
        timings = f"{medians['fps']:,.0f} | {medians['rollout_seconds_mean']:.2f} | {medians['update_seconds_mean']:.3f}"
        row = f"| {world} | {timings} | {measured:,} (measured) = {record['bytes_per_update_computed']:,} (computed) |"
        assert row in page, row
    assert f"{record['fps_ratio_2_over_1']:.2f}× the transitions per second" in page
    assert f"took {record['update_seconds_ratio_2_over_1']:.1f}× as long" in page


def test_the_learning_check_numbers_are_the_committed_ones():
    """docs/gr2po.md's Pendulum means and ranges are those of benchmarks/results/pendulum_learning.json."""
    import json

    root = README.parent
    record = json.loads((root / "benchmarks" / "results" / "pendulum_learning.json").read_text())
    page = (root / "docs" / "gr2po.md").read_text()

    def shown(value: float) -> str:
        return f"{value:,.0f}".replace("-", "−")

    for estimator in ("return", "reward"):
        scores = list(record["eval_mean_return_per_seed"][estimator].values())
        assert len(scores) == 5
        text = f"{shown(sum(scores) / len(scores))}"
        assert text in page and f"({shown(max(scores))} to {shown(min(scores))})" in page, (estimator, text)


def test_the_distributed_projection_is_computed():
    """docs/distributed.md's 8-host x 8-GPU projection is bytes_per_update of the paper's Walker2d actor, not typed."""
    import gymnasium as gym
    import numpy as np

    from sb3_gr2po.distributed.group import bytes_per_update
    from sb3_gr2po.gr2po.policies import ActorPolicy

    observation_space = gym.spaces.Box(-np.inf, np.inf, (17,), np.float32)  # Walker2d-v5
    action_space = gym.spaces.Box(-1.0, 1.0, (6,), np.float32)
    policy = ActorPolicy(observation_space, action_space, lambda _: 3e-4, net_arch=[256, 256, 128])
    parameters = sum(p.numel() for p in policy.parameters())
    # 17*256+256 + 256*256+256 + 256*128+128 + 128*6+6 + 6 (log-std), by hand
    assert parameters == 104_076
    total = bytes_per_update(n_steps=256, minibatch_steps=40, parameters=parameters, normalized_observation_size=17)
    gradients, statistics = 40 * parameters * 4, 40 * 256
    assert total == gradients + statistics + (1 + 2 * 17) * 8 + 8  # + the update's finite-policy vote
    page = (README.parent / "docs" / "distributed.md").read_text()
    assert f"P = {parameters:,}" in page
    assert (
        f"40 × {parameters * 4 / 1000:.0f} kB = {gradients / 1e6:.1f} MB of gradients and {statistics / 1000:.0f} kB" in page
    )


def _rows(suite: str) -> list[dict[str, str]]:
    with open(README.parent / "benchmarks" / "results" / f"{suite}.csv") as file:
        return list(csv.DictReader(file))


def _evals(suite: str, algo: str, config: str, env: str, seeds: tuple[int, ...] | None = None) -> list[float]:
    """Eval returns of the rows; ``"<config>@earlier"`` / ``"@current"``: only those made with an earlier
    configuration / with the one that ships."""
    from sb3_gr2po.benchmark.configs import config_hash, resolve_config

    config, _, made = config.partition("@")
    shipped = config_hash(resolve_config(algo, config, env)) if made else None
    values = [
        float(r["eval_return"])
        for r in _rows(suite)
        if (r["algo"], r["config"], r["env"]) == (algo, config, env)
        and (seeds is None or int(r["seed"]) in seeds)
        and (shipped is None or (r["config_hash"] == shipped) == (made == "current"))
    ]
    assert values and (seeds is None or len(values) == len(seeds)), (suite, algo, config, env, seeds)
    return values


def _shown(value: float) -> str:
    return f"{value:,.0f}".replace("-", "−")  # the page's minus sign


def _shown_pair(values: list[float]) -> str:
    """Mean ± sample std as the page prints them ("1,097 ± 547")."""
    return f"{_shown(statistics.mean(values))} ± {_shown(statistics.stdev(values))}"


def _shown_percent(fraction: float) -> str:
    return f"{fraction:.0%}".replace("%", " %")  # the page's "56 %"


def _shown_ratio(value: float, reference: float) -> str:
    """A ratio as the page prints it: a percentage below 1, a multiple (two significant digits) from 1 on."""
    return _shown_percent(value / reference) if value < reference else f"{value / reference:.2g}×"


def _sci(value: float) -> str:
    """A hyperparameter as the page prints it: two significant digits, the exponent unpadded ("8.8e-5")."""
    return re.sub(r"e([+-])0*(\d)", r"e\1\2", f"{value:.1e}").replace("e+", "e")


def _shown_p(p: float | None) -> str:
    """A Welch p as the page prints it: two significant digits (three where two would round it up to the 0.05
    threshold), or the exponent below 0.001."""
    from sb3_gr2po.benchmark.report import _p

    assert p is not None
    return f"{p:.0e}" if p < 1e-3 else _p(p)


def test_the_diagnosis_numbers_are_the_committed_rows():
    """Every number docs/gr2po.md's diagnosis cites is a mean (or std) of committed benchmark rows or JSON."""
    import json
    import statistics

    root = README.parent
    page = (root / "docs" / "experiments.md").read_text()
    section = " ".join(page[page.index("## Why GR2PO lags PPO") : page.index("## The paper's ablations at CPU scale")].split())

    evals, shown = _evals, _shown

    four = ["Hopper-v5", "Walker2d-v5", "HalfCheetah-v5", "Ant-v5"]
    # (suite, algo, config, seeds or None for all of the rows) -> the envs whose mean eval return is cited
    cited = {
        ("mujoco-1m", "ppo", "same-sampler", None): four,
        # the std-1 default's rows (mujoco-1m is being re-run with the default as shipped)
        ("mujoco-1m", "gr2po", "default@earlier", None): four,
        ("mujoco-1m", "grpo", "default@earlier", None): ["Ant-v5"],
        ("mujoco-1m", "gr2po", "default@current", None): four,
        ("mujoco-1m", "grpo", "default@current", None): four,
        # the diagnosis's first pass ran with the std-1 default (docs: "Points 1-3 and 5 ran with SB3's initial std of 1")
        ("diagnosis-1m", "gr2po", "default@earlier", None): ["Hopper-v5", "Walker2d-v5"],
        ("diagnosis-1m", "gr2po", "ppo-like-update@earlier", None): ["Hopper-v5", "Walker2d-v5"],
        ("diagnosis-1m", "gr2po", "T-128@earlier", None): ["Hopper-v5", "Walker2d-v5"],
        ("diagnosis-1m", "gr2po", "T-1024@earlier", None): ["Hopper-v5", "Walker2d-v5"],
        ("candidates-1m", "gr2po", "lookahead-256", None): ["Hopper-v5", "Walker2d-v5"],
        ("candidates-1m", "gr2po", "default", (1000,)): four,
        ("candidates-1m", "gr2po", "default", (1000, 1001, 1002)): four,
        ("candidates-1m", "gr2po", "state-baseline", None): four,
        ("candidates-1m", "gr2po", "state-baseline-gae", None): four,
        ("candidates-1m", "gr2po", "log-std-1", (1000, 1001, 1002)): four,
        ("candidates-1m", "gr2po", "log-std-0.5", (1000, 1001, 1002)): four,
        ("candidates-1m", "gr2po", "log-std-1.5", (1000, 1001, 1002)): four,
        ("candidates-1m", "gr2po", "state-baseline-gae-rollout-norm", None): ["Hopper-v5", "Walker2d-v5", "HalfCheetah-v5"],
    }
    # point 6: the diagnosis re-run from the default as shipped, seed 1000: each pair where the text gives it
    point_6 = {
        "default": "the default reaches Hopper {} and Walker2d {}",
        "N-256": "N = 256 (T = 256, 65,536 transitions an update, 15 updates in 1M) gives {} and {}",
        "N-1024-T-64": "N = 1,024 with T = 64 (the same rollout size) {} and {}",
        "paper-actor": "The paper's 256-256-128 actor gives {} and {}",
        "no-obs-norm": '`GR2PO("MlpPolicy", "Hopper-v5")`, was before `normalize_observations`) {} and {}',
        "obs-and-reward-norm": "reward scaling on top gives {} and {}",
    }
    for config, phrase in point_6.items():
        pair = [
            shown(evals("diagnosis-1m", "gr2po", f"{config}@current", env, (1000,))[0]) for env in ("Hopper-v5", "Walker2d-v5")
        ]
        assert phrase.format(*pair) in section, (config, phrase.format(*pair))
    for (suite, algo, config, seeds), envs in cited.items():
        for env in envs:
            value = shown(statistics.mean(evals(suite, algo, config, env, seeds)))
            assert value in section, (suite, algo, config, env, seeds, value)
    ppo = {env: statistics.mean(evals("mujoco-1m", "ppo", "same-sampler", env)) for env in four}
    gae_state = {env: evals("candidates-1m", "gr2po", "state-baseline-gae", env, (1000,))[0] for env in four}
    # point 3: "PPO is still 2-5x ahead on Hopper, Walker2d and HalfCheetah (level on Ant)"
    assert all(2 <= ppo[env] / gae_state[env] < 5 for env in four[:3]) and abs(ppo["Ant-v5"] / gae_state["Ant-v5"] - 1) < 0.1
    assert "PPO is still 2–5× ahead on Hopper, Walker2d and HalfCheetah (level on Ant)" in section
    ant_037 = statistics.mean(evals("candidates-1m", "gr2po", "log-std-1", "Ant-v5", (1000, 1001, 1002)))
    assert f"std 0.37's {shown(ant_037)} on Ant is above the {shown(ppo['Ant-v5'])} of PPO on the same sampler" in section
    cheetah_ppo = evals("mujoco-1m", "ppo", "same-sampler", "HalfCheetah-v5")
    assert f"(its mean {shown(statistics.mean(cheetah_ppo))}, sample std {shown(statistics.stdev(cheetah_ppo))})" in section
    tuning = (1000, 1001, 1002)
    std_1, std_037, std_022 = (
        evals("candidates-1m", "gr2po", c, "Hopper-v5", tuning) for c in ("default", "log-std-1", "log-std-1.5")
    )
    assert f"std 1's three seeds spread from {shown(min(std_1))} to {shown(max(std_1))}" in section
    assert f"std 0.37's from {shown(min(std_037))} to {shown(max(std_037))}" in section
    loss = 100 * (1 - statistics.mean(std_022) / statistics.mean(std_037))
    assert f"loses {loss:.0f} % on Hopper" in " ".join(page.split())
    hopper, walker = (
        shown(statistics.stdev(evals("mujoco-1m", "gr2po", "default@earlier", env))) for env in ("Hopper-v5", "Walker2d-v5")
    )
    assert f"std of {hopper} (Hopper) and {walker} (Walker2d)" in section
    for env in four:  # the shipped default on the reported seeds: mean ± sample std, and its ratio to PPO
        current = evals("mujoco-1m", "gr2po", "default@current", env)
        assert len(current) == 5 and f"{shown(statistics.mean(current))} ± {shown(statistics.stdev(current))}" in section
    ratio = [statistics.mean(evals("mujoco-1m", "gr2po", "default@current", env)) /
             statistics.mean(evals("mujoco-1m", "ppo", "same-sampler", env)) for env in four]  # fmt: skip
    assert (
        f"{100 * ratio[0]:.0f} % on Hopper, {100 * ratio[1]:.0f} % on Walker2d, {100 * ratio[2]:.0f} % on HalfCheetah"
        in section
    )
    assert f"{ratio[3]:.2f}× on Ant" in section
    means = {  # the lists of "What ships", as phrases (a bare number could match elsewhere in the section)
        which: [statistics.mean(evals("mujoco-1m", algo, config, env)) for env in four]
        for which, (algo, config) in {
            "earlier": ("gr2po", "default@earlier"),
            "grpo": ("grpo", "default@current"),
            "ppo": ("ppo", "same-sampler"),
            "ours": ("gr2po", "default@current"),
        }.items()
    }
    assert f"(the std-1 default on the same seeds: {', '.join(map(shown, means['earlier']))};" in section
    assert f"Against PPO on the same sampler ({', '.join(map(shown, means['ppo']))})" in section
    over_grpo = [ours / grpo for ours, grpo in zip(means["ours"], means["grpo"], strict=True)]
    assert (
        f"against GRPO ({', '.join(map(shown, means['grpo']))}) it is {over_grpo[0]:.1f}× on Hopper, "
        f"{over_grpo[1]:.1f}× on Walker2d and {over_grpo[3]:.1f}× on Ant" in section
    )
    validated = [evals("validation-1m", "gr2po", "hopper-1m-trial-32", "Hopper-v5", (seed,))[0] for seed in (2000, 2001, 2002)]
    first, second, third = map(shown, validated)
    assert f"trial 32's 2,345 on its tuning seed became {first}, {second} and {third}" in section
    zoo = {env: statistics.mean(evals("mujoco-1m", "ppo", "zoo", env, (42, 43, 44))) for env in four}
    # the goals against PPO's best configuration per task, zoo or same sampler
    same = dict(zip(four, means["ppo"], strict=True))
    ours = dict(zip(four, means["ours"], strict=True))
    best = {env: max(zoo[env], same[env]) for env in four}
    assert best["Ant-v5"] == same["Ant-v5"] < ours["Ant-v5"]
    assert f"PPO's best there is the same sampler's {shown(best['Ant-v5'])}; RL Zoo's published settings," in section
    assert over_grpo[0] >= 3 > max(over_grpo[1], over_grpo[3])  # the GRPO goal: met on Hopper, missed on Walker2d and Ant
    assert f"missed on Walker2d ({over_grpo[1]:.1f}×) and Ant ({over_grpo[3]:.1f}×). Against PPO they" in section
    assert f"seeds 42–44, reach {shown(zoo['Ant-v5'])})" in section
    cheetah = best["HalfCheetah-v5"]
    assert best["HalfCheetah-v5"] == zoo["HalfCheetah-v5"] and best["Hopper-v5"] == same["Hopper-v5"]
    assert best["Walker2d-v5"] == zoo["Walker2d-v5"]
    assert f"the zoo's PPO reaches {shown(cheetah)} (GR2PO's {shown(ours['HalfCheetah-v5'])} is " \
        f"{100 * ours['HalfCheetah-v5'] / cheetah:.0f} % of it)" in section  # fmt: skip
    hopper, walker = (100 * ours[env] / best[env] for env in ("Hopper-v5", "Walker2d-v5"))
    assert f"is {shown(best['Hopper-v5'])} (same sampler: GR2PO {hopper:.0f} %)" in section
    assert f"and {shown(best['Walker2d-v5'])} (zoo: GR2PO {walker:.0f} %)" in section
    tasks = json.loads((root / "benchmarks" / "results" / "advantage_variance.json").read_text())["tasks"]
    order = ("Hopper-v5", "Walker2d-v5", "Ant-v5", "HalfCheetah-v5")
    state = [f"{100 * tasks[env]['advantage_r2_state']:.0f} %" for env in order]
    hopper, walker, ant, cheetah = state
    assert (
        f"predicts {hopper} of its variance on Hopper, {walker} on Walker2d, {ant} on Ant and {cheetah} on HalfCheetah"
        in section
    )
    both = [f"{100 * tasks[env]['advantage_r2_state_and_action']:.0f} %" for env in order]
    assert f"predicts no more ({', '.join(both)})" in section
    removed = [f"{100 * tasks[env]['return_variance_removed_by_index_mean']:.0f} %" for env in order[:2]]
    assert f"removes only {removed[0]} and {removed[1]} of the returns' variance" in section
    ant = json.loads((root / "benchmarks" / "results" / "action_cost.json").read_text())["results"]["Ant-v5"]
    noise = {row["log_std_init"]: row for row in ant}
    assert f"control cost (0.5 Σ a² over 8 joints) is {-noise[0.0]['per_step']['reward_ctrl']:.2f} a step" in section
    assert f"healthy reward ({noise[0.0]['per_step']['reward_survive']:.2f} a step" in section
    assert f"0.5 · 8 · E[clip(σZ)²]: {noise[0.0]['ctrl_cost_closed_form']:.2f})" in section
    assert f"`log_std_init=-1`, control cost {-noise[-1.0]['per_step']['reward_ctrl']:.2f} a step" in section


def _study(env: str) -> tuple[list[dict[str, str]], tuple[int, int, int, int], list[dict[str, str]]]:
    """A 1M-transition study's trials, its (trials, complete, pruned, failed) counts and its five best complete trials."""
    with open(README.parent / "benchmarks" / "tuning" / f"gr2po-{env}-1000000-trials.csv") as file:
        trials = list(csv.DictReader(file))
    states = [trial["state"] for trial in trials]
    counts = (len(trials), states.count("COMPLETE"), states.count("PRUNED"), states.count("FAIL"))
    best = sorted((t for t in trials if t["state"] == "COMPLETE"), key=lambda t: -float(t["value"]))[:5]
    return trials, counts, best


def test_no_committed_study_s_best_trial_has_fewer_than_four_updates_in_its_budget():
    """docs/zoo.md: the studies ran before MIN_UPDATES_PER_TRIAL; their winners would not have been pruned by it."""
    from zoo_plugins.hyperparams_opt import MIN_UPDATES_PER_TRIAL

    studies = sorted((README.parent / "benchmarks" / "tuning").glob("gr2po-*-*-trials.csv"))
    assert len(studies) >= 10
    for path in studies:
        budget = int(path.name.rsplit("-", 2)[1])
        with open(path) as file:
            done = [t for t in csv.DictReader(file) if t["state"] == "COMPLETE"]
        best = max(done, key=lambda t: float(t["value"]))
        rollout = int(best["params_n_envs"]) * 2 ** int(best["params_n_steps_pow"])
        if path.name == "gr2po-Ant-v5-100000-trials.csv":  # the exception docs/zoo.md names
            assert (best["number"], rollout, budget // rollout) == ("5", 32768, 3)
            assert not re.search(r"gr2po-Ant-v5-100000\b", (README.parent / "hyperparams" / "gr2po.yml").read_text())
            continue
        assert rollout * MIN_UPDATES_PER_TRIAL <= budget, (path.name, best["number"], rollout)
    zoo_md = " ".join((README.parent / "docs" / "zoo.md").read_text().split())
    assert "fewer than 4 updates in the budget `-n` is pruned before it trains" in zoo_md
    assert "Ant-v5 study at 100k transitions (its trial 5: a rollout of 32,768, 3 updates)" in zoo_md


def test_the_hopper_tuning_numbers_are_the_committed_trials_and_rows():
    """docs/gr2po.md's "Tuned at 1M transitions (Hopper)": the study's counts and shared settings, the validation means."""
    import math
    import statistics

    page = (README.parent / "docs" / "experiments.md").read_text()
    text = " ".join(page[page.index("**Tuned at 1M transitions (Hopper).**") :].split())
    trials, counts, best = _study("Hopper-v5")
    assert f"ran {counts[0]} trials, {counts[1]} complete, {counts[2]} pruned and {counts[3]} failed" in text
    assert f"five best complete trials ({', '.join(t['number'] for t in best)})" in text
    shared = {key: {float(t[f"params_{key}"]) for t in best} for key in ("n_envs", "advantage_clip", "clip_range", "n_epochs")}
    assert shared == {"n_envs": {4.0}, "advantage_clip": {1.0}, "clip_range": {0.3}, "n_epochs": {5.0}}
    assert min(1 - float(t["params_one_minus_gamma"]) for t in best) >= 0.9995 and "γ ≥ 0.9995" in text
    assert min(2 ** int(t["params_n_steps_pow"]) for t in best) == 512 and "T ≥ 512" in text
    seeds = (2000, 2001, 2002)
    means = [_shown(statistics.mean(_evals("validation-1m", "gr2po", f"hopper-1m-trial-{t['number']}", "Hopper-v5", seeds)))
             for t in best]  # fmt: skip
    numbers = [t["number"] for t in best]
    cited = f"means of {means[0]} (trial {numbers[0]}), " + ", ".join(
        f"{m} ({n})" for m, n in zip(means[1:-1], numbers[1:-1], strict=True)
    )
    assert cited + f" and {means[-1]} ({numbers[-1]})" in text
    assert (
        f"against the default's {_shown(statistics.mean(_evals('validation-1m', 'gr2po', 'default', 'Hopper-v5', seeds)))}"
        in text
    )
    assert means[0] == max(means, key=lambda m: float(m.replace(",", ""))) and f"Trial {numbers[0]} (" in text
    reported = _evals("mujoco-1m", "gr2po", "hopper-1m-trial-38@current", "Hopper-v5", (42, 43, 44, 45, 46))
    mean, std = statistics.mean(reported), statistics.stdev(reported)
    assert f"it gives {_shown(mean)} ± {_shown(std)} ({_shown(min(reported))} to {_shown(max(reported))})" in text
    default = statistics.mean(_evals("mujoco-1m", "gr2po", "default@current", "Hopper-v5"))
    ppo = statistics.mean(_evals("mujoco-1m", "ppo", "same-sampler", "Hopper-v5"))
    assert f"{mean / default:.1f}× the default's {_shown(default)} but {100 * mean / ppo:.0f} % of" in text
    assert f"on the same sampler ({_shown(ppo)})" in text
    trial = next(t for t in trials if t["number"] == "38")
    assert f"initial std {math.exp(float(trial['params_log_std_init'])):.2f}" in text
    # and on the other tasks, on tuning seeds, against the shipped default (log-std-1 is the default's value)
    tuning = (1000, 1001, 1002)
    transfer, shipped = [], []
    for env in ("Walker2d-v5", "HalfCheetah-v5", "Ant-v5"):
        transfer.append(statistics.mean(_evals("candidates-1m", "gr2po", "hopper-1m-trial-38@current", env, tuning)))
        shipped.append(statistics.mean(_evals("candidates-1m", "gr2po", "log-std-1@current", env, tuning)))
    assert f"Walker2d {_shown(transfer[0])}, HalfCheetah {_shown(transfer[1])} and Ant {_shown(transfer[2])}" in text
    assert f"against 0.1.0's default's {', '.join(_shown(v) for v in shipped[:2])} and {_shown(shipped[2])}" in text
    below = [f"{100 * (1 - t / d):.0f} %" for t, d in zip(transfer[1:], shipped[1:], strict=True)]
    assert f"{below[0]} and {below[1]} below the default on HalfCheetah and Ant" in text
    assert abs(transfer[0] / shipped[0] - 1) < 0.15 and "level on Walker2d" in text
    walker, counts, best = _study("Walker2d-v5")
    assert f"40 trials: {counts[1]} complete, {counts[2]} pruned," in text and len(walker) == 40
    five = [float(t["value"]) for t in best]
    assert f"its best trial scored {five[0]:.0f} on its tuning seed, its five best {five[-1]:.0f} to {five[0]:.0f}" in text
    assert {float(t["params_n_envs"]) for t in best} == {8.0} and "all with N = 8," in text
    assert sum(float(t["params_advantage_clip"]) == 1.0 for t in best) == 4 and "four with an advantage clip of 1" in text
    seeds = (2000, 2001, 2002)

    def validated(env: str, trial: str) -> list[float]:
        return _evals(
            "validation-1m", "gr2po", f"{env.lower()}-1m-trial-{trial}" if trial != "default" else trial, f"{env}-v5", seeds
        )

    walker = sorted(((statistics.mean(validated("Walker2d", t["number"])), t["number"]) for t in best), reverse=True)
    walker_means = [_shown(mean) for mean, _ in walker]
    cited = ", ".join(f"{_shown(m)} ({n})" for m, n in walker[1:-1])
    assert (
        f"their means are {walker_means[0]} (trial {walker[0][1]}), {cited} and {walker_means[-1]} ({walker[-1][1]})" in text
    )
    default = validated("Walker2d", "default")
    assert f"the default's {_shown(statistics.mean(default))} ({', '.join(map(_shown, default))})" in text
    assert all(float(m.replace(",", "")) < statistics.mean(default) for m in walker_means), (
        "none of the five beats the default"
    )
    # HalfCheetah's study and its validation
    _, counts, best = _study("HalfCheetah-v5")
    assert f"({counts[0]} trials: {counts[1]} complete, {counts[2]} pruned, {counts[3]} failed" in text
    five = [_shown(float(t["value"])) for t in best]
    assert f"its best trial scored {five[0]} on its tuning seed and its five best {five[-1]} to {five[0]}" in text

    def ranking(env: str, numbers: list[str]) -> tuple[dict[str, float], list[str], list[float]]:
        """The trials' means on the fresh seeds, best first as the page cites them, and the default's values there."""
        means = {n: statistics.mean(validated(env, n)) for n in numbers}
        ranked = sorted(means, key=lambda n: -means[n])
        first = validated(env, ranked[0])
        assert f"trial {ranked[0]} is the best ({', '.join(map(_shown, first))}: mean {_shown(means[ranked[0]])} ± " \
            f"{_shown(statistics.stdev(first))}), then " + ", ".join(f"{n} ({_shown(means[n])})" for n in ranked[1:-1]) + \
            f" and {ranked[-1]} ({_shown(means[ranked[-1]])})" in text, env  # fmt: skip
        default = validated(env, "default")
        shown = f"{_shown(statistics.mean(default))} ± {_shown(statistics.stdev(default))} ({', '.join(map(_shown, default))})"
        assert f"against the default's {shown}" in text, env
        return means, ranked, default

    keys = ("clip_range", "advantage_clip", "n_epochs", "target_kl", "activation_fn")
    assert {key: {t[f"params_{key}"] for t in best} for key in keys} == {
        key: {value} for key, value in zip(keys, ("0.4", "2.0", "20", "0.1", "tanh"), strict=True)
    }
    gammas = [1 - float(t["params_one_minus_gamma"]) for t in best]
    stds = [math.exp(float(t["params_log_std_init"])) for t in best]
    assert max(stds) < 0.37  # the default's 0.37 (log-std -1)
    assert (
        "All five share a ratio clip of 0.4, an advantage clip of 2, 20 epochs, target_kl 0.1,"
        f" γ between {min(gammas):.3f} and {max(gammas):.3f}, a tanh actor and less initial noise than the default"
        f" (std {min(stds):.2f} to {max(stds):.2f})" in text
    )
    means, ranked, _ = ranking("HalfCheetah", [t["number"] for t in best])
    assert ranked[0] == "35"
    t35 = next(t for t in best if t["number"] == "35")
    assert (t35["params_net_arch"], t35["params_activation_fn"]) == ("paper", "tanh")  # the 256-256-128 tanh actor
    assert (
        f"Trial 35 (T = {2 ** int(t35['params_n_steps_pow'])}, minibatch {t35['user_attrs_batch_size']},"
        f" {t35['params_n_epochs']} epochs, lr {_sci(float(t35['params_learning_rate']))},"
        f" ratio clip {t35['params_clip_range']}, advantage clip {float(t35['params_advantage_clip']):g},"
        f" target_kl {t35['params_target_kl']}, γ = {float(t35['user_attrs_gamma']):.3f}, the 256-256-128 tanh actor,"
        f" initial std {math.exp(float(t35['params_log_std_init'])):.2f}) ships" in text
    )
    reported = _evals("mujoco-1m", "gr2po", "halfcheetah-1m-trial-35@current", "HalfCheetah-v5", (42, 43, 44, 45, 46))
    zoo = statistics.mean(_evals("mujoco-1m", "ppo", "zoo", "HalfCheetah-v5", (42, 43, 44)))
    assert f"it gives {_shown(statistics.mean(reported))} ± {_shown(statistics.stdev(reported))}," in text
    assert f"{_shown_percent(statistics.mean(reported) / zoo)} of RL Zoo's PPO ({_shown(zoo)})" in text
    # Ant's study and its validation: its five best complete trials and trial 20, the sixth, queued while it ran
    from sb3_gr2po.benchmark.report import welch_p

    ant_trials, counts, best = _study("Ant-v5")
    assert f"The Ant study at 1M ({counts[0]} trials: {counts[1]} complete, {counts[2]} pruned, {counts[3]} failed" in text
    assert counts[1] + counts[2] >= 40  # the study's 40, counted as tune.sh counts them
    five = [_shown(float(t["value"])) for t in best]
    assert f"its best trial scored {five[0]} on its tuning seed and its five best {five[-1]} to {five[0]}" in text
    keys = ("n_envs", "n_steps_pow", "n_minibatches", "n_epochs", "clip_range", "advantage_clip", "net_arch", "activation_fn")
    shared = {key: {t[f"params_{key}"] for t in best} for key in keys}
    common = ("256", "6", "32", "5", "0.3", "2.0", "paper", "relu")  # N, log2 T, minibatches, epochs, ε, c, actor
    assert shared == {key: {value} for key, value in zip(keys, common, strict=True)}
    assert "All five share N = 256, the largest group the search space offers, T = 64, 32 minibatches" in text
    assert "On Ant-v5 a tuning study points the other way: its five best trials all have N = 256 and T = 64" in text
    stds = [math.exp(float(t["params_log_std_init"])) for t in best]
    assert f"less initial noise than the default (std {min(stds):.2f} to {max(stds):.2f} against 0.37)" in text
    rates = [float(t["params_learning_rate"]) for t in best]
    gammas = [float(t["user_attrs_gamma"]) for t in best]
    assert (
        f"they differ in the learning rate ({_sci(min(rates))} to {_sci(max(rates))}) and γ ({min(gammas):.3f} to"
        f" {max(gammas):.4f})" in text
    )
    candidates = [t["number"] for t in best]
    assert "20" not in candidates and "20 (the sixth" in text
    t20 = next(t for t in ant_trials if t["number"] == "20")
    assert float(t20["value"]) < float(best[-1]["value"]) and f"trial 20 (the sixth, {_shown(float(t20['value']))} on" in text
    t32 = next(t for t in best if t["number"] == "32")
    assert (
        f"Trial 32 (N = {t32['params_n_envs']}, T = {2 ** int(t32['params_n_steps_pow'])}, {t32['params_n_minibatches']}"
        f" minibatches of {t32['user_attrs_batch_size']}, {t32['params_n_epochs']} epochs,"
        f" lr {_sci(float(t32['params_learning_rate']))}, ratio clip {t32['params_clip_range']},"
        f" advantage clip {float(t32['params_advantage_clip']):g}, entropy {_sci(float(t32['params_ent_coef']))},"
        f" target_kl {t32['params_target_kl']}, γ = {float(t32['user_attrs_gamma']):.4f}, the 256-256-128 ReLU actor,"
        f" initial std {math.exp(float(t32['params_log_std_init'])):.2f}) ships" in text
    )
    means, ranked, default = ranking("Ant", [*candidates, "20"])
    tuned = {t["number"]: float(t["value"]) for t in ant_trials if t["number"] in means}
    assert all(tuned[n] > means[n] for n in means) and "every trial's value on its tuning seed was above" in text
    assert f"trial 15's {_shown(tuned['15'])} became " + ", ".join(map(_shown, validated("Ant", "15")[:2])) + \
        f" and {_shown(validated('Ant', '15')[2])}" in text  # fmt: skip
    assert ranked[0] == "32" and means["32"] > statistics.mean(default)  # the one that ships
    reported = _evals("mujoco-1m", "gr2po", "ant-1m-trial-32@current", "Ant-v5", (42, 43, 44, 45, 46))
    ours = _evals("mujoco-1m", "gr2po", "default@current", "Ant-v5")
    p = welch_p(reported, ours)
    assert f"it gives {_shown(statistics.mean(reported))} ± {_shown(statistics.stdev(reported))}" in text
    assert f"the default's {_shown(statistics.mean(ours))} ± {_shown(statistics.stdev(ours))} on the same seeds " \
        f"(Welch p = {_shown_p(p)}" in text  # fmt: skip
    ppo = statistics.mean(_evals("mujoco-1m", "ppo", "same-sampler", "Ant-v5"))
    assert f"{statistics.mean(reported) / ppo:.1f}× PPO on the same sampler ({_shown(ppo)})" in text
    assert p > 0.05 and statistics.mean(reported) < statistics.mean(ours)  # level, lower mean
    spread = statistics.stdev(reported) / statistics.stdev(ours)
    assert f"here with a lower mean and {spread:.1f}× the default's spread" in text
    zoo = statistics.mean(_evals("mujoco-1m", "ppo", "zoo", "Ant-v5", (42, 43, 44)))
    assert f"against the default's {_shown(statistics.mean(ours))} on the reported seeds (PPO: {_shown(ppo)} same " \
        f"sampler, {_shown(zoo)} zoo)" in text  # fmt: skip
    trial = next(t for t in ant_trials if t["number"] == "32")
    assert f"initial std {math.exp(float(trial['params_log_std_init'])):.2f}) ships as Ant-v5's entry" in text


def test_the_p_values_the_docs_cite_are_welch_s_on_the_rows():
    """docs/gr2po.md and the HalfCheetah yml comment cite Welch p-values: each is report.welch_p of the committed rows."""
    from sb3_gr2po.benchmark.report import welch_p

    page = " ".join((README.parent / "docs" / "experiments.md").read_text().split())
    yml = (README.parent / "hyperparams" / "gr2po.yml").read_text()
    default = {env: _evals("ablations", "gr2po", "default", env) for env in ("Hopper-v5", "Walker2d-v5")}
    cited = {  # (env, ablation config) -> the p the docs print
        ("Hopper-v5", "v0.1-estimator=gae_group"): "0.018",
        ("Hopper-v5", "v0.1-estimator=gae_group_index"): "0.019",
        ("Walker2d-v5", "v0.1-estimator=gae_group"): "0.52",
        ("Walker2d-v5", "v0.1-estimator=gae_group_index"): "0.40",
        ("Walker2d-v5", "v0.1-estimator=reward"): "0.32",
    }
    for (env, config), printed in cited.items():
        p = welch_p(_evals("ablations", "gr2po", config, env), default[env])
        assert p is not None and f"{p:.{len(printed) - 2}f}" == printed, (env, config, p)
    assert "p = 0.018 and 0.019" in page and "p = 0.52, against `gae_group_index` 0.40, against GRPO 0.32" in page
    grpo = welch_p(_evals("ablations", "gr2po", "v0.1-estimator=reward", "Hopper-v5"), default["Hopper-v5"])
    assert grpo is not None and grpo < 0.001
    hopper = {
        c: statistics.mean(_evals("ablations", "gr2po", c, "Hopper-v5"))
        for c in ("default", *(f"v0.1-estimator={e}" for e in ("gae_group", "gae_group_index", "reward")))
    }
    gae, index, reward = (hopper[f"v0.1-estimator={e}"] for e in ("gae_group", "gae_group_index", "reward"))
    mc = hopper["default"]
    assert f"beats both GAE readings ({mc / gae:.2f}× and {mc / index:.2f}×, p = 0.018 and 0.019)" in page
    assert f"GRPO ({mc / reward:.1f}×, p < 0.001)" in page
    assert f"stay at {gae / reward:.1f}× and {index / reward:.1f}× GRPO's mean" in page
    walker = _evals("ablations", "gr2po", "v0.1-estimator=gae_group", "Walker2d-v5")
    assert f"`gae_group`'s mean rests on one seed's {max(walker):.0f})" in page
    cheetah = welch_p(
        _evals("mujoco-1m", "gr2po", "halfcheetah-1m-trial-35", "HalfCheetah-v5"),
        _evals("mujoco-1m", "gr2po", "default@current", "HalfCheetah-v5"),
    )
    assert cheetah is not None and f"{cheetah:.2f}" == "0.83"
    assert "(Welch p = 0.83" in page and "(level: Welch p = 0.83)" in yml


def test_the_observation_normalisation_evidence_is_the_committed_rows():
    """docs/gr2po.md's reason for normalize_observations="auto": means of candidates-1m's rows, seeds 1000-1002."""
    import statistics

    page = " ".join((README.parent / "docs" / "gr2po.md").read_text().split())
    section = page[page.index("### Observation normalisation") : page.index("### Implementation notes")]
    tuning = (1000, 1001, 1002)
    for env in ("Hopper-v5", "Walker2d-v5", "HalfCheetah-v5", "Ant-v5"):
        normalising, raw = (
            _shown(statistics.mean(_evals("candidates-1m", "gr2po", f"{config}@current", env, tuning)))
            for config in ("constructor-policy-obs-norm", "constructor-raw-obs")
        )
        assert f"{normalising} against {raw} on {env}" in section, (env, normalising, raw)
    means = {
        (config, env): statistics.mean(_evals("candidates-1m", "gr2po", f"{config}@current", env, tuning))
        for config in ("constructor-policy-obs-norm", "constructor-raw-obs")
        for env in ("Hopper-v5", "Walker2d-v5", "HalfCheetah-v5", "Ant-v5")
    }
    ratio = {env: means["constructor-policy-obs-norm", env] / means["constructor-raw-obs", env] for env in README_TASKS}
    first_three = ", ".join(f"{ratio[env]:.2g}×" for env in README_TASKS[:2]) + f" and {ratio['HalfCheetah-v5']:.2g}×"
    assert f"{first_three} on the first three, {100 * (1 - ratio['Ant-v5']):.0f} % less on Ant" in section
    ant = [
        _evals("candidates-1m", "gr2po", f"{c}@current", "Ant-v5", tuning)
        for c in ("constructor-policy-obs-norm", "constructor-raw-obs")
    ]
    ranges = " and ".join(f"{_shown(min(values))} to {_shown(max(values))}" for values in ant)
    assert f"the three seeds of each ({ranges}) overlap" in section and min(ant[1]) < max(ant[0])
    import json

    cost = json.loads((README.parent / "benchmarks" / "results" / "before_after_obs_norm.json").read_text())
    after, before = (cost["medians"][key] for key in ("after", "before"))
    spread = [*cost["rounds"]["before"], *cost["rounds"]["after"]]
    assert f"{cost['after_over_before']:.2f}× the transitions/s with the actor's normalisation" in section
    assert f"({_shown(after)} against {_shown(before)}, medians), inside the rounds' own spread" in section
    assert f"spread ({_shown(min(spread))} to {_shown(max(spread))})" in section


def test_the_paper_budget_numbers_are_the_committed_run():
    """docs/gr2po.md's "paper at its own budget": the in-flight run's committed curve and the action_std JSON."""
    import json

    root = README.parent
    page = (root / "docs" / "experiments.md").read_text()
    section = " ".join(page[page.index("## The paper at its own budget") : page.index("## Why GR2PO lags PPO")].split())
    run = root / "benchmarks" / "in-flight" / "paper-walker2d" / "Walker2d-v5__gr2po__paper__seed42__80000000"
    # the points up to 20M (a resumed run keeps them)
    points = json.loads((run / "state.json").read_text())["curve"]
    curve = {int(p["timesteps"]): p["eval_return"] for p in points if p["timesteps"] <= 20_000_000}
    assert max(curve) == 20_000_000
    assert f"eval return {_shown(curve[2_000_000])} at 2M, {_shown(curve[4_000_000])} at 4M" in section
    later = [value for timesteps, value in curve.items() if 4_000_000 < timesteps < 20_000_000]
    assert f"between {_shown(min(later))} and {_shown(max(later))} after 4M, and {_shown(curve[20_000_000])} at 20M" in section
    # docs/gr2po.md's suites list repeats it ("stalls near 500") beside the issue's setting at 10M
    assert all(abs(value - 500) <= 60 for value in later) and abs(curve[20_000_000] - 500) <= 60
    issue = _evals("issue-walker2d", "gr2po", "issue-walker2d", "Walker2d-v5", (42, 43))
    suites = " ".join((root / "docs" / "gr2po.md").read_text().split())
    assert (
        "`gr2po/paper`, which stalls near 500 on Walker2d here, where the issue's setting (T = 512, minibatches of 4,096,"
        f" std 1) reaches {_shown(issue[0])} and {_shown(issue[1])} at 10M" in suites
    )

    stds = json.loads((root / "benchmarks" / "results" / "action_std.json").read_text())["runs"]
    paper = stds[run.name]
    assert paper["timesteps"] == 20_000_000
    low, high = min(paper["action_std"]), max(paper["action_std"])
    assert f"std is {paper['action_std_mean']:.3f} on average ({low:.3f} to {high:.3f} over the six joints)" in section

    std_1 = run.with_name("Walker2d-v5__gr2po__paper-std-1__seed42__80000000")
    probe = {int(p["timesteps"]): p["eval_return"] for p in json.loads((std_1 / "state.json").read_text())["curve"]}
    probe = {timesteps: value for timesteps, value in probe.items() if timesteps <= 18_000_000}
    rest = [value for timesteps, value in probe.items() if timesteps > 2_000_000]
    assert f"eval return {_shown(probe[2_000_000])} at 2M, then between {_shown(min(rest))} and {_shown(max(rest))}" in section
    assert f"up to 18M ({_shown(probe[18_000_000])} at 18M)" in section
    assert stds[std_1.name]["timesteps"] == 19_000_000
    assert f"from 1 to {stds[std_1.name]['action_std_mean']:.3f} at 19M" in section

    def spread(env: str, algo: str, config: str, seeds: range) -> str:
        means = [stds[f"{env}-v5__{algo}__{config}__seed{seed}__1000000"]["action_std_mean"] for seed in seeds]
        low, high = f"{min(means):.2f}", f"{max(means):.2f}"
        return low if low == high else f"{low} to {high}"

    gr2po = f"{spread('Walker2d', 'gr2po', 'constructor-defaults', range(42, 44))} on Walker2d (seeds 42-43) and "
    gr2po += f"{spread('Hopper', 'gr2po', 'constructor-defaults', range(42, 45))} on Hopper (seeds 42-44)"
    assert gr2po in section
    walker2d, hopper = (spread(env, "ppo", "sb3-defaults", range(43, 46)) for env in ("Walker2d", "Hopper"))
    ppo = f"{walker2d} and {hopper}"
    assert f"are at {ppo} there (seeds 43-45," in section


def test_the_issue_setting_numbers_are_the_committed_run():
    """docs/gr2po.md's "paper at its own budget": the entropy probe's curve, the issue's setting at 10M (row, curve)."""
    import json
    import math

    from sb3_gr2po import GR2PO
    from sb3_gr2po.benchmark.configs import resolve_config
    from sb3_gr2po.benchmark.results import read_curve

    root = README.parent
    page = (root / "docs" / "experiments.md").read_text()
    section = " ".join(page[page.index("## The paper at its own budget") : page.index("## Why GR2PO lags PPO")].split())
    probe = root / "benchmarks" / "in-flight" / "paper-walker2d" / "Walker2d-v5__gr2po__paper-ent-0.01__seed42__80000000"
    state = json.loads((probe / "state.json").read_text())
    assert state["timesteps"] == 6_000_000 and "It stopped at its 6M checkpoint" in section  # not resumed since
    points = {int(p["timesteps"]): p for p in state["curve"]}
    stds = ", ".join(f"{points[t]['action_std']:.3f} at {t // 1_000_000}M" for t in (2_000_000, 4_000_000))
    initial = f"{points[0]['action_std']:.2f}"
    assert f"the std still fell: from {initial} to {stds} and {points[6_000_000]['action_std']:.3f} at 6M" in section
    evals = [_shown(points[t]["eval_return"]) for t in (2_000_000, 4_000_000, 6_000_000)]
    assert f"the eval return was {evals[0]}, {evals[1]} and {evals[2]} there" in section

    (row,) = [r for r in _rows("issue-walker2d") if (r["config"], r["seed"]) == ("issue-walker2d", "42")]
    assert int(row["timesteps"]) == 10_000_000
    final = f"{_shown(float(row['eval_return']))} ± {_shown(float(row['eval_std']))} at 10M"
    final += f" (training {_shown(float(row['train_return']))}; the ± is the spread over the 10 evaluation episodes"
    assert f"It reaches an eval return of {final}" in section
    curve_dir = root / "benchmarks" / "results" / "curves" / "issue-walker2d"
    curve = read_curve(curve_dir / "Walker2d-v5__gr2po__issue-walker2d__seed42__10000000.csv")
    at = {int(p["timesteps"]): p for p in curve}
    shown = [_shown(at[t]["eval_return"]) for t in (1_000_000, 4_000_000, 6_000_000, 7_000_000)]
    assert f"{shown[0]} at 1M, {shown[1]} at 4M, {shown[2]} at 6M and {shown[3]} at 7M" in section
    late = [p["eval_return"] for t, p in at.items() if t > 7_000_000]
    assert f"then {_shown(min(late))} to {_shown(max(late))} up to 10M" in section
    first, last = f"{curve[0]['action_std']:g}", curve[-1]["action_std"]
    assert (
        f"the std went from {first} to {at[1_000_000]['action_std']:.3f} at 1M, {at[5_000_000]['action_std']:.3f} at 5M and"
        f" {last:.3f} at 10M" in section
    )
    (second,) = [r for r in _rows("issue-walker2d") if (r["config"], r["seed"]) == ("issue-walker2d", "43")]
    late_seed = read_curve(curve_dir / "Walker2d-v5__gr2po__issue-walker2d__seed43__10000000.csv")
    by43 = {int(p["timesteps"]): p for p in late_seed}
    seed_43 = (
        f"Seed 43 reaches {_shown(float(second['eval_return']))} ± {_shown(float(second['eval_std']))} at 10M (training "
        f"{_shown(float(second['train_return']))}) after a later take-off: {_shown(by43[7_000_000]['eval_return'])} at 7M, "
        f"{_shown(by43[8_000_000]['eval_return'])} at 8M and {_shown(by43[9_000_000]['eval_return'])} at 9M, its std "
        f"{by43[10_000_000]['action_std']:.3f} at 10M"
    )
    assert seed_43 in section, seed_43
    assert f"the issue setting's own seed 43 was at {_shown(by43[8_000_000]['eval_return'])} at 8M" in section
    std_1 = json.loads((root / "benchmarks" / "results" / "action_std.json").read_text())["runs"][
        "Walker2d-v5__gr2po__paper-std-1__seed42__80000000"
    ]
    assert f"fell from the same 1 to {std_1['action_std_mean']:.3f} at {std_1['timesteps'] // 1_000_000}M" in section

    # the optimizer steps of an update, and per transition, of the issue's setting and of gr2po/paper
    def steps(config: str) -> tuple[int, int]:
        resolved = resolve_config("gr2po", config, "Walker2d-v5")
        rollout = resolved["n_envs"] * resolved["hyperparams"]["n_steps"]
        batch = resolved["hyperparams"]["batch_size"] or GR2PO.default_batch_size(rollout)
        return rollout, rollout // batch * resolved["hyperparams"]["n_epochs"]

    (issue_rollout, issue_steps), (paper_rollout, paper_steps) = steps("issue-walker2d"), steps("paper")
    assert f"give {issue_steps} optimizer steps per update of {issue_rollout:,} transitions, one" in section
    assert f"step per {round(issue_rollout / issue_steps)} transitions" in section
    assert f"takes {paper_steps} per {paper_rollout:,}, one per {round(paper_rollout / paper_steps)}: four times" in section
    assert (issue_rollout / issue_steps) / (paper_rollout / paper_steps) == 4
    assert steps("paper-T-512-minibatch-4096") == steps("issue-walker2d")
    # the update size alone (gr2po/paper with the issue's T and minibatch), at 10M
    issue = row
    (row,) = [r for r in _rows("issue-walker2d") if (r["config"], r["seed"]) == ("paper-T-512-minibatch-4096", "42")]
    assert int(row["timesteps"]) == 10_000_000
    final = f"{_shown(float(row['eval_return']))} ± {_shown(float(row['eval_std']))} at 10M"
    assert f"It reaches an eval return of {final} (training {_shown(float(row['train_return']))}), against" in section
    paper = {
        int(p["timesteps"]): p
        for p in json.loads((probe.with_name(probe.name.replace("paper-ent-0.01", "paper")) / "state.json").read_text())[
            "curve"
        ]
    }
    assert f"against `gr2po/paper`'s {_shown(paper[10_000_000]['eval_return'])} at 10M and the issue setting's" in section
    assert all(math.isnan(p.get("action_std", math.nan)) for p in paper.values())  # "gr2po/paper's curve has no std"
    size = read_curve(curve_dir / "Walker2d-v5__gr2po__paper-T-512-minibatch-4096__seed42__10000000.csv")
    by = {int(p["timesteps"]): p for p in size}
    assert f"from {by[0]['action_std']:.2f} to {size[-1]['action_std']:.3f} at 10M" in section
    rising = [_shown(by[t]["eval_return"]) for t in (3_000_000, 6_000_000, 9_500_032)]
    assert f"{rising[0]} at 3M, {rising[1]} at 6M and {rising[2]} at 9.5M" in section
    assert f"from {_shown(float(row['eval_return']))} to {_shown(float(issue['eval_return']))}, lies" in section

    # the issue's setting but for the third layer (the paper's actor): row, noise and curve at 10M
    (third,) = [r for r in _rows("issue-walker2d") if (r["config"], r["seed"]) == ("paper-T-512-minibatch-4096-std-1", "42")]
    assert int(third["timesteps"]) == 10_000_000
    final = f"{_shown(float(third['eval_return']))} ± {_shown(float(third['eval_std']))} at 10M"
    assert f"It reaches an eval return of {final} (training {_shown(float(third['train_return']))})." in section
    layer = read_curve(curve_dir / "Walker2d-v5__gr2po__paper-T-512-minibatch-4096-std-1__seed42__10000000.csv")
    by = {int(p["timesteps"]): p for p in layer}
    assert f"from {by[0]['action_std']:g} to {by[10_000_000]['action_std']:.3f} at 10M" in section
    climb = [_shown(by[t]["eval_return"]) for t in (1_000_000, 4_000_000, 6_000_000, 10_000_000)]
    assert f"{climb[0]} at 1M, {climb[1]} at 4M, {climb[2]} at 6M and {climb[3]} at 10M" in section
    assert (
        f"the issue setting had {_shown(at[4_000_000]['eval_return'])} at 4M and {_shown(at[6_000_000]['eval_return'])}"
        in section
    )
    assert (
        f"std 1 does worse than std 0.37 ({_shown(float(third['eval_return']))} against {_shown(float(row['eval_return']))})"
        in section
    )
    assert float(third["eval_return"]) < float(row["eval_return"]) < float(issue["eval_return"])

    minibatch_only = steps("paper-minibatch-4096")
    assert minibatch_only[0] == paper_rollout and minibatch_only[0] / minibatch_only[1] == issue_rollout / issue_steps


def test_the_constructor_comparison_numbers_are_the_committed_rows():
    """Diagnosis point 7 (the defaults' bar): defaults-1m's and candidates-1m's means, per task, with the seeds named."""
    import math
    import statistics

    from sb3_gr2po.benchmark.configs import config_hash, parse_policy_kwargs, resolve_config
    from sb3_gr2po.benchmark.report import welch_p
    from sb3_gr2po.benchmark.results import read_curve

    page = " ".join((README.parent / "docs" / "experiments.md").read_text().split())
    section = page[
        page.index("7. **The constructor against PPO's") : page.index(
            "**The initial noise, and 0.1.0's default on the reported seeds.**"
        )
    ]

    def mean(suite: str, algo: str, config: str, env: str, seeds: range) -> float:
        return statistics.mean(_evals(suite, algo, config, f"{env}-v5", tuple(seeds)))

    gr2po_seeds = {"Hopper": range(42, 45), "Walker2d": range(42, 44), "HalfCheetah": range(42, 44), "Ant": range(42, 44)}
    ppo_seeds = {env: range(42, 47) for env in ("Hopper", "Walker2d", "HalfCheetah", "Ant")}
    for env in gr2po_seeds:
        gr2po = mean("defaults-1m", "gr2po", "constructor-0.1@current", env, gr2po_seeds[env])
        ppo = mean("defaults-1m", "ppo", "sb3-defaults", env, ppo_seeds[env])
        ratio = _shown_ratio(gr2po, ppo)
        named = [f"{seeds[0]}-{seeds[-1]}" for seeds in (gr2po_seeds[env], ppo_seeds[env])]
        row = f"| {env} | {_shown(gr2po)} | {named[0]} | {_shown(ppo)} | {named[1]} | {ratio} |"
        assert row in section, row

    tuning = range(1000, 1003)
    four = ("Hopper", "Walker2d", "HalfCheetah", "Ant")
    means = [mean("candidates-1m", "gr2po", "constructor-hopper-trial-38", env, tuning) for env in four]
    shown = [_shown(value) for value in means]
    assert f"Hopper {shown[0]}, Walker2d {shown[1]}, HalfCheetah {shown[2]} and Ant {shown[3]}" in section
    for env, value in zip(four, means, strict=True):  # "above PPO's defaults on all four tasks"
        assert value > mean("defaults-1m", "ppo", "sb3-defaults", env, ppo_seeds[env]), env
    current = [mean("candidates-1m", "gr2po", "constructor-policy-obs-norm", env, tuning) for env in ("HalfCheetah", "Ant")]
    ratios = [_shown_percent(value / default) for value, default in zip(means[2:], current, strict=True)]
    assert f"it reaches {ratios[0]} and {ratios[1]} of what 0.1.0's default reaches" in section
    assert f"on the same seeds ({_shown(current[0])} and {_shown(current[1])};" in section
    seed = (1000,)
    hopper = [
        _evals("candidates-1m", "gr2po", config, "Hopper-v5", seed)[0]
        for config in (
            "constructor-hopper-trial-38",
            "constructor-hopper-trial-38-N-16",
            "constructor-hopper-trial-38-N-16-T-1024",
        )
    ]
    assert f"T = 1,024) gives Hopper {_shown(hopper[0])}" in section
    assert f"transitions an update) gives {_shown(hopper[1])}" in section
    assert f"optimizer steps per transition) gives {_shown(hopper[2])}" in section

    # the candidate on the reported seeds, against PPO's defaults on the seeds in so far
    reported = range(42, 47)
    below = {}
    for env in four:
        values = _evals("defaults-1m", "gr2po", "constructor-hopper-trial-38@current", f"{env}-v5", tuple(reported))
        baseline = _evals("defaults-1m", "ppo", "sb3-defaults", f"{env}-v5", tuple(ppo_seeds[env]))
        candidate, ppo = statistics.mean(values), statistics.mean(baseline)
        assert candidate > ppo, env  # "its mean is above PPO's on all four tasks"
        p = welch_p(values, baseline)
        assert p is not None
        shown_p = _shown_p(p)
        named = f"{ppo_seeds[env][0]}-{ppo_seeds[env][-1]}"
        row = f"| {env} | {_shown(candidate)} ± {_shown(statistics.stdev(values))} | {_shown(ppo)} | {named} | "
        assert row + f"{candidate / ppo:.2g}× | {shown_p} |" in section, row
        below[env] = sum(value < ppo for value in values)
        assert (p < 0.01) == (env == "Ant"), env  # "only Ant's difference is clear"
    assert below["Walker2d"] == 3 and "on Walker2d three of the five seeds end below PPO's mean" in section
    shipped = config_hash(resolve_config("gr2po", "constructor-hopper-trial-38", "Hopper-v5"))
    hopper_rows = {
        int(r["seed"]): r
        for r in _rows("defaults-1m")
        if (r["env"], r["config"], r["config_hash"]) == ("Hopper-v5", "constructor-hopper-trial-38", shipped)
    }
    first = hopper_rows[42]
    ends = f"seed 42 ends at {_shown(float(first['eval_return']))} although its training return is "
    assert ends + f"{_shown(float(first['train_return']))}, because" in section
    others = [float(hopper_rows[seed]["eval_return"]) for seed in range(43, 47)]
    assert f"The other four Hopper seeds end between {_shown(min(others))} and {_shown(max(others))}." in section
    curve = README.parent / "benchmarks" / "results" / "curves" / "defaults-1m"
    points = {
        int(p["timesteps"]): p["eval_return"]
        for p in read_curve(curve / "Hopper-v5__gr2po__constructor-hopper-trial-38__seed42__1000000.csv")
    }
    swing = (
        f"from {_shown(points[600_000])} at 600k to {_shown(points[750_000])} at 750k and {_shown(points[1_000_000])} at 1M"
    )
    assert swing in section
    stds = [read_curve(curve / f"Hopper-v5__gr2po__constructor-hopper-trial-38__seed{seed}__1000000.csv")[-1]["action_std"]
            for seed in reported]  # fmt: skip
    assert f"initial 0.50 ({min(stds):.3f} to {max(stds):.3f} on the five Hopper seeds at 1M)" in section
    policy = resolve_config("gr2po", "constructor-hopper-trial-38", "Hopper-v5")["hyperparams"]
    assert f"{math.exp(parse_policy_kwargs(policy['policy_kwargs'])['log_std_init']):.2f}" == "0.50"
    assert f"It has an entropy bonus of {policy['ent_coef']:.2g}," in section
    shown = [
        _shown(statistics.mean(_evals("defaults-1m", "gr2po", "constructor-hopper-trial-38", f"{env}-v5"))) for env in four[2:]
    ]
    assert f"({shown[0]} and {shown[1]} here," in section


def test_the_new_defaults_numbers_are_the_committed_rows():
    """Diagnosis point 7, "The new defaults": constructor-defaults' rows on the tuning seed, then on the reported
    seeds against PPO's defaults and trial 38 (mean ± sample std, ratio, Welch p)."""
    import statistics

    from sb3_gr2po.benchmark.report import welch_p

    page = " ".join((README.parent / "docs" / "experiments.md").read_text().split())
    section = page[page.index("**The new defaults.**") : page.index("**The initial noise, and 0.1.0's default")]
    four = ("Hopper", "Walker2d", "HalfCheetah", "Ant")
    seed = (1000,)
    ours = [_shown(_evals("candidates-1m", "gr2po", "constructor-defaults@current", f"{env}-v5", seed)[0]) for env in four]
    trial = [_shown(_evals("candidates-1m", "gr2po", "constructor-hopper-trial-38", f"{env}-v5", seed)[0]) for env in four]
    assert f"Hopper {ours[0]}, Walker2d {ours[1]}, HalfCheetah {ours[2]} and Ant {ours[3]}" in section
    assert f"against trial 38's {', '.join(trial[:3])} and {trial[3]} there" in section

    reported = (42, 43, 44, 45, 46)
    for env in four:
        new = _evals("defaults-1m", "gr2po", "constructor-defaults@current", f"{env}-v5", reported)
        ppo = _evals("defaults-1m", "ppo", "sb3-defaults", f"{env}-v5", reported)
        t38 = _evals("defaults-1m", "gr2po", "constructor-hopper-trial-38@current", f"{env}-v5", reported)
        mean, ppo_mean = statistics.mean(new), statistics.mean(ppo)
        ratio = _shown_ratio(mean, ppo_mean)
        row = (
            f"| {env} | {_shown(mean)} ± {_shown(statistics.stdev(new))} | {_shown(ppo_mean)} | {ratio} | "
            f"{_shown_p(welch_p(new, ppo))} | {_shown(statistics.mean(t38))} | {_shown_p(welch_p(new, t38))} |"
        )
        assert row in section, row
        assert mean > ppo_mean, env  # "more than PPO's defaults on all four tasks on average"
        p_ppo, p_trial = welch_p(new, ppo), welch_p(new, t38)
        assert p_ppo is not None and p_trial is not None
        assert (p_ppo < 0.01) == (env in ("HalfCheetah", "Ant")), env  # "clear ... on HalfCheetah and Ant (p < 0.01)"
        below = [value for value in new if value < ppo_mean]
        if env in ("Hopper", "Walker2d"):  # "one seed each ends below PPO's mean (945 on Hopper, 420 on Walker2d)"
            assert len(below) == 1 and f"{_shown(below[0])} on {env}" in section, env
        else:
            assert not below, env
        assert (p_trial < 0.05) == (env == "Ant"), env  # "no clear difference ... and costs on Ant"
        if env == "Ant":
            assert f"costs on Ant ({_shown(mean)} against {_shown(statistics.mean(t38))}, p = {_shown_p(p_trial)})" in section


def test_the_defaults_on_fresh_seeds_are_the_committed_rows():
    """Diagnosis point 7, "On fresh seeds": the constructor's defaults on seeds 3000-3004 (defaults-1m's re-check
    rows) against PPO's defaults on the reported seeds, per task, the verdict on the bar, and the README's and
    gr2po.md's sentences that repeat it."""
    from sb3_gr2po.benchmark.report import welch_p

    page = " ".join((README.parent / "docs" / "experiments.md").read_text().split())
    section = page[page.index("**On fresh seeds, the bar") : page.index("**What ships, on EnvPool")]
    fresh, reported = FRESH, REPORTED
    assert "--fresh-seeds " + " ".join(map(str, fresh)) in section
    ratio, p, below, lead, ppo_mean = {}, {}, {}, {}, {}
    for env in ("Hopper", "Walker2d", "HalfCheetah", "Ant"):
        new = _evals("defaults-1m", "gr2po", "constructor-defaults@current", f"{env}-v5", fresh)
        listed = _evals("defaults-1m", "gr2po", "constructor-defaults@current", f"{env}-v5", reported)
        ppo = _evals("defaults-1m", "ppo", "sb3-defaults", f"{env}-v5", reported)
        ppo_mean[env] = statistics.mean(ppo)
        ratio[env] = _shown_ratio(statistics.mean(new), ppo_mean[env])
        p[env] = _shown_p(welch_p(new, ppo))
        row = (
            f"| {env} | {_shown_pair(new)} | {_shown_pair(listed)} | {_shown_pair(ppo)} | {ratio[env]} | {p[env]} | "
            f"{_shown_p(welch_p(new, listed))} |"
        )
        assert row in section, row
        below[env] = sum(value < ppo_mean[env] for value in new)
        lead[env] = statistics.mean(new) / ppo_mean[env], statistics.mean(listed) / ppo_mean[env]
    # "clear their bar ... on HalfCheetah and Ant, as far as on the reported seeds or further (4.9× against 3.7×,
    # and 8.1× both times)"
    cheetah, ant = (tuple(f"{value:.2g}×" for value in lead[env]) for env in ("HalfCheetah", "Ant"))
    assert lead["HalfCheetah"][0] > lead["HalfCheetah"][1] > 1 and ant[0] == ant[1]
    assert f"further ({cheetah[0]} against {cheetah[1]}, and {ant[0]} both times)" in section
    assert float(p["HalfCheetah"]) < 0.01 and float(p["Ant"]) < 0.01
    # "miss it on Hopper (91 %; four of the five below) and Walker2d (88 %; three of five below)", neither clear
    assert lead["Hopper"][0] < 1 and lead["Walker2d"][0] < 1
    assert f"miss it on Hopper ({ratio['Hopper']} of PPO's defaults; four of the five fresh seeds" in section
    assert below["Hopper"] == 4 and below["Walker2d"] == 3
    assert f"Walker2d ({ratio['Walker2d']}; three of five below)" in section
    assert float(p["Hopper"]) > 0.05 and float(p["Walker2d"]) > 0.05
    assert f"Neither shortfall separates at five seeds (p = {p['Hopper']} and {p['Walker2d']})" in section
    ppo_minutes = [float(r["wall_s"]) / 60 for r in _rows("defaults-1m") if r["config"] == "sb3-defaults"]
    assert len(ppo_minutes) == 20 and f"took {min(ppo_minutes):.0f} to {max(ppo_minutes):.0f} minutes each" in section
    entries = [_evals("mujoco-1m", "gr2po", config, f"{env}-v5", reported) for config, env in
               (("hopper-1m-trial-38@current", "Hopper"), ("default@current", "Walker2d"))]  # fmt: skip
    assert all(statistics.mean(entries[i]) < ppo_mean[env] for i, env in enumerate(("Hopper", "Walker2d")))  # "Nor do"
    assert f"(Hopper {_shown_pair(entries[0])}, Walker2d {_shown_pair(entries[1])} on the reported seeds" in section
    readme = " ".join(README.read_text().split())
    assert (
        f"keep that lead on HalfCheetah and Ant ({ratio['HalfCheetah']}, {ratio['Ant']}) and fall behind on Hopper "
        f"({ratio['Hopper']} of PPO's defaults, p = {p['Hopper']}) and Walker2d ({ratio['Walker2d']}, p = {p['Walker2d']})"
    ) in readme
    gr2po = " ".join((README.parent / "docs" / "gr2po.md").read_text().split())
    assert f"(Hopper {ratio['Hopper']} and Walker2d {ratio['Walker2d']} of PPO's defaults, neither clear)" in gr2po


def test_the_tuning_seeds_for_a_new_default_are_the_committed_rows():
    """Diagnosis point 7, "Looking for a default that clears the bar": candidates-1m's tuning-seed rows of the
    defaults, trial 38 and the decaying learning rate (every current row: a new one must reach the table), their
    curves, the reported seeds' comparison of trial 38 with the defaults, and the sentences read from them."""
    from sb3_gr2po.benchmark.configs import config_hash, resolve_config

    page = " ".join((README.parent / "docs" / "experiments.md").read_text().split())
    section = page[page.index("**Looking for a default that clears") : page.index("**What ships, on EnvPool")]
    configs = ("constructor-defaults", "constructor-hopper-trial-38", "constructor-lr-linear")
    tasks = ("Hopper", "Walker2d", "HalfCheetah", "Ant")
    rows = {
        (env, config): [
            r
            for r in _rows("candidates-1m")
            if (r["algo"], r["config"], r["env"]) == ("gr2po", config, f"{env}-v5")
            and int(r["seed"]) in TUNING
            and r["config_hash"] == config_hash(resolve_config("gr2po", config, f"{env}-v5"))
        ]
        for env in tasks
        for config in configs
    }
    value = lambda r: float(r["eval_return"])  # noqa: E731
    seeds_shown = lambda s: f"{s[0]}–{s[-1]}" if s == tuple(range(s[0], s[-1] + 1)) else ", ".join(map(str, s))  # noqa: E731
    mean: dict[tuple[str, str], float] = {}
    for env in tasks:
        cells = []
        for config in configs:
            if not rows[env, config]:
                cells.append("–")
                continue
            mean[env, config] = statistics.mean(map(value, rows[env, config]))
            seeds = tuple(sorted(int(r["seed"]) for r in rows[env, config]))
            cells.append(f"{_shown(mean[env, config])} ({seeds_shown(seeds)})")
        mean[env, "ppo"] = statistics.mean(_evals("defaults-1m", "ppo", "sb3-defaults", f"{env}-v5", REPORTED))
        row = f"| {env} | {' | '.join(cells)} | {_shown(mean[env, 'ppo'])} |"
        assert row in section, row
    # "Three of the five fresh Hopper seeds end at 1,048 to 1,054"
    fresh = _evals("defaults-1m", "gr2po", "constructor-defaults@current", "Hopper-v5", FRESH)
    standing = sorted(v for v in fresh if 1000 <= v < 1100)
    assert len(standing) == 3 and f"seeds end at {_shown(standing[0])} to {_shown(standing[-1])}, the return" in section
    # fresh seed 3003 "stands from 400k to 700k, then falls to 397 by 1M"
    (seed_3003,) = (r for r in _rows("defaults-1m") if r["config"] == "constructor-defaults" and r["env"] == "Hopper-v5"
                    and r["seed"] == "3003")  # fmt: skip
    curve = {int(p["timesteps"]): p["eval_return"] for p in _curve(seed_3003, "defaults-1m")}
    stood = [t for t, v in curve.items() if 1000 <= v < 1100]
    assert stood == list(range(400_000, 700_001, 50_000)) and curve[750_000] < 1000
    assert f"stands from 400k to 700k, then falls to {_shown(value(seed_3003))} by 1M" in section
    # the decaying rate: "below PPO's defaults' mean in all six of its runs"; two Hopper seeds stand still from 350k
    # and 400k to the end, "1,046 and 1,048 at 1M", the third "stays near 320"
    decaying = {env: rows[env, configs[2]] for env in ("Hopper", "Walker2d")}
    assert sum(map(len, decaying.values())) == 6 and "all six of its runs" in section
    assert all(value(r) < mean[env, "ppo"] for env, runs in decaying.items() for r in runs)
    starts, ends = [], []
    for r in decaying["Hopper"]:
        points = [(int(p["timesteps"]), p["eval_return"]) for p in _curve(r, "candidates-1m")]
        below = [i for i, (_, v) in enumerate(points) if v < 1000]
        first = below[-1] + 1 if below else 0  # the stand that lasts to the end begins here
        if first == len(points):
            assert all(v < 400 for _, v in points[len(points) // 2 :]) and round(value(r), -1) == 320  # "near 320"
            continue
        assert all(v < 1100 for _, v in points[first:])  # standing, not a gait
        starts.append(points[first][0])
        ends.append(value(r))
    assert sorted(starts) == [350_000, 400_000] and len(ends) == 2
    assert f"stand still from 350k and 400k to the end ({_shown(min(ends))} and {_shown(max(ends))} at 1M)" in section
    # trial 38 "ahead of the defaults on Hopper on every tuning seed (2,396 to 3,003, against 1,149 to 2,637)"
    by_seed = {
        (env, config): {int(r["seed"]): value(r) for r in rows[env, config]} for env in ("Hopper", "Walker2d")
        for config in configs[:2]
    }  # fmt: skip
    hopper = [by_seed["Hopper", config] for config in configs[:2]]
    assert hopper[0].keys() == hopper[1].keys() and all(hopper[1][s] > hopper[0][s] for s in hopper[0])
    assert (
        f"every tuning seed ({_shown(min(hopper[1].values()))} to {_shown(max(hopper[1].values()))}, against "
        f"{_shown(min(hopper[0].values()))} to {_shown(max(hopper[0].values()))})"
    ) in section
    # Walker2d "on average (751 against 645; seed 1000 is the one the other way, 384 against 1,044)"
    walker = [by_seed["Walker2d", config] for config in configs[:2]]
    other_way = [s for s in walker[0] if walker[1][s] < walker[0][s]]
    assert mean["Walker2d", configs[1]] > mean["Walker2d", configs[0]] and other_way == [1000]
    assert (
        f"({_shown(mean['Walker2d', configs[1]])} against {_shown(mean['Walker2d', configs[0]])}; seed 1000 is the one "
        f"the other way, {_shown(walker[1][1000])} against {_shown(walker[0][1000])})"
    ) in section
    # HalfCheetah: "about half the defaults' return (1,095 against 2,327 ...), still 1.9× PPO's defaults"
    cheetah = mean["HalfCheetah", configs[1]]
    assert 0.4 < cheetah / mean["HalfCheetah", configs[0]] < 0.6
    assert f"({_shown(cheetah)} against {_shown(mean['HalfCheetah', configs[0]])}, on partly" in section
    assert (
        cheetah > mean["HalfCheetah", "ppo"] and f"still {_shown_ratio(cheetah, mean['HalfCheetah', 'ppo'])} PPO's" in section
    )
    # the reported seeds: ahead on Hopper and Ant, behind on Walker2d and HalfCheetah, only Ant's difference separates
    from sb3_gr2po.benchmark.report import welch_p

    pair = {}
    for env in tasks:
        trial, defaults = (_evals("defaults-1m", "gr2po", f"{c}@current", f"{env}-v5", REPORTED) for c in configs[:2][::-1])
        pair[env] = f"{_shown(statistics.mean(trial))} against {_shown(statistics.mean(defaults))}"
        ahead = statistics.mean(trial) > statistics.mean(defaults)
        assert ahead == (env in ("Hopper", "Ant")) and (welch_p(trial, defaults) < 0.05) == (env == "Ant"), env
    assert f"on Hopper and Ant ({pair['Hopper']}; {pair['Ant']}) and behind on Walker2d and" in section
    assert f"HalfCheetah ({pair['Walker2d']}; {pair['HalfCheetah']}), and only Ant's" in section
    assert "fresh seeds 3005–3009" in section


def test_the_candidate_default_on_fresh_seeds_is_the_committed_rows():
    """Diagnosis point 7, "The candidate on fresh seeds": constructor-std-0.5 on seeds 3005-3009 against PPO's
    defaults on the reported seeds and the defaults' fresh seeds, the rule's verdict, Hopper's two late falls read
    from their curves, and the README's sentence."""
    from sb3_gr2po.benchmark.report import welch_p

    page = " ".join((README.parent / "docs" / "experiments.md").read_text().split())
    section = page[page.index("**The candidate on fresh seeds.**") : page.index("**What ships, on EnvPool")]
    candidate = (3005, 3006, 3007, 3008, 3009)
    new, ratio, p = {}, {}, {}
    for env in ("Hopper", "Walker2d", "HalfCheetah", "Ant"):
        new[env] = _evals("defaults-1m", "gr2po", "constructor-std-0.5@current", f"{env}-v5", candidate)
        ppo = _evals("defaults-1m", "ppo", "sb3-defaults", f"{env}-v5", REPORTED)
        old = _evals("defaults-1m", "gr2po", "constructor-defaults@current", f"{env}-v5", FRESH)
        ratio[env] = _shown_ratio(statistics.mean(new[env]), statistics.mean(ppo))
        p[env] = _shown_p(welch_p(new[env], ppo)), _shown_p(welch_p(new[env], old))
        row = (
            f"| {env} | {_shown_pair(new[env])} | {_shown_pair(ppo)} | {ratio[env]} | {p[env][0]} | {_shown_pair(old)} | "
            f"{p[env][1]} |"
        )
        assert row in section, row
        assert statistics.mean(new[env]) > statistics.mean(ppo), env  # "above PPO's defaults' on all four tasks"
    assert f"where the defaults missed it (Hopper {ratio['Hopper']}, Walker2d {ratio['Walker2d']})" in section
    assert float(p["Hopper"][0]) > 0.05 and f"within the noise (p = {p['Hopper'][0]})" in section
    # Hopper's two late falls: "seed 3006: 2,095 at 850k, 237 at 1M; 3008: 2,641 at 950k, 255 at 1M"
    for seed, high_at in ((3006, 850_000), (3008, 950_000)):
        (row_,) = (
            r
            for r in _rows("defaults-1m")
            if (r["config"], r["env"], r["seed"]) == ("constructor-std-0.5", "Hopper-v5", str(seed))
        )
        curve = {int(point["timesteps"]): point["eval_return"] for point in _curve(row_, "defaults-1m")}
        assert curve[high_at] > 2000 > 300 > float(row_["eval_return"])
        assert f"{seed}: {_shown(curve[high_at])} at {high_at // 1000}k, {_shown(float(row_['eval_return']))} at 1M" in section
    assert sum(value < 300 for value in new["Hopper"]) == 2  # "two of the five seeds end near 250"
    # "The price is HalfCheetah: 1,150 against the defaults' 2,838 (p = 0.0024), though still 2× PPO's defaults. On Ant
    # the two do not separate."
    old_cheetah = statistics.mean(_evals("defaults-1m", "gr2po", "constructor-defaults@current", "HalfCheetah-v5", FRESH))
    assert float(p["HalfCheetah"][1]) < 0.01 and float(p["Ant"][1]) > 0.05
    assert (
        f"HalfCheetah: {_shown(statistics.mean(new['HalfCheetah']))} against the defaults' {_shown(old_cheetah)} (p = "
        f"{p['HalfCheetah'][1]}), though still {ratio['HalfCheetah']} PPO's defaults"
    ) in section
    readme = " ".join(README.read_text().split())
    assert (
        f"clears the bar on fresh seeds 3005–3009 on all four tasks (Hopper {ratio['Hopper']}, p = {p['Hopper'][0]}; "
        f"Walker2d {ratio['Walker2d']}, p = {p['Walker2d'][0]}) at "
        f"{_shown_percent(statistics.mean(new['HalfCheetah']) / old_cheetah)}"
        " of the defaults' HalfCheetah"
    ) in readme


def test_what_ships_numbers_are_the_committed_rows():
    """Diagnosis point 7, "What ships, on EnvPool": gr2po/shipped's rows in mujoco-1m against PPO on the same sampler
    and PPO's best configuration (mean ± sample std, ratios, Welch p), the zoo entries' means, and the same
    configuration on gymnasium's envs (defaults-1m's constructor-defaults)."""
    import statistics

    from sb3_gr2po.benchmark.report import welch_p

    page = " ".join((README.parent / "docs" / "experiments.md").read_text().split())
    section = page[page.index("**What ships, on EnvPool") : page.index("**The initial noise, and 0.1.0's default")]
    reported = (42, 43, 44, 45, 46)
    samplers = []
    for env in ("Hopper", "Walker2d", "HalfCheetah", "Ant"):
        ours = _evals("mujoco-1m", "gr2po", "shipped@current", f"{env}-v5", reported)
        same = _evals("mujoco-1m", "ppo", "same-sampler@current", f"{env}-v5", reported)
        zoo = _evals("mujoco-1m", "ppo", "zoo@current", f"{env}-v5", (42, 43, 44))
        mean, same_mean, zoo_mean = statistics.mean(ours), statistics.mean(same), statistics.mean(zoo)
        best, where = (same_mean, "same sampler") if same_mean >= zoo_mean else (zoo_mean, "zoo")
        row = (
            f"| {env} | {_shown(mean)} ± {_shown(statistics.stdev(ours))} | {_shown(same_mean)} | "
            f"{_shown_ratio(mean, same_mean)} | {_shown_p(welch_p(ours, same))} | {_shown(best)} ({where}) | "
            f"{_shown_ratio(mean, best)} |"
        )
        assert row in section, row
        assert (mean >= best) == (env == "Ant"), env  # "met on Ant only"
        if env == "Ant":  # "and there without a clear difference"
            assert (p := welch_p(ours, same)) is not None and p > 0.05
        else:  # "missed by 44 % on Hopper"
            assert f"{_shown_percent(1 - mean / best)} on {env}" in section, env
        gym = _evals("defaults-1m", "gr2po", "constructor-defaults@current", f"{env}-v5", reported)
        assert f"{env} {_shown(statistics.mean(gym))} against {_shown(mean)}" in section, env
        samplers.append(welch_p(gym, ours))
    low, high = min(samplers), max(samplers)  # type: ignore[type-var]
    assert low is not None and high is not None and low > 0.05
    assert f"(Welch p {low:.2f} to {high:.2f}:" in section
    entries = {
        "HalfCheetah": ("halfcheetah-1m-trial-35", "HalfCheetah-v5"),
        "Ant": ("ant-1m-trial-32", "Ant-v5"),  # the shipped entry (hyperparams/gr2po.yml)
        "Hopper": ("hopper-1m-trial-38", "Hopper-v5"),
        "Walker2d": ("default@current", "Walker2d-v5"),
    }
    means = {
        name: statistics.mean(_evals("mujoco-1m", "gr2po", config, env, reported)) for name, (config, env) in entries.items()
    }
    for name, (_, env) in entries.items():  # "do better on HalfCheetah and Ant, not on Hopper or Walker2d"
        shipped = statistics.mean(_evals("mujoco-1m", "gr2po", "shipped@current", env, reported))
        assert (means[name] > shipped) == (name in ("HalfCheetah", "Ant")), name
    shown = {name: _shown(value) for name, value in means.items()}
    assert f"HalfCheetah ({shown['HalfCheetah']}, trial 35, below) and Ant ({shown['Ant']}, trial 32, below)" in section
    assert f"not on Hopper ({shown['Hopper']}) or Walker2d ({shown['Walker2d']})" in section


def test_what_ships_against_grpo_is_the_committed_rows():
    """Diagnosis point 7, "What ships, on EnvPool": GRPO under the same settings (grpo/shipped), the ratios, Welch p
    and which of the four tasks meet the issue's 3x-GRPO goal."""
    import statistics

    from sb3_gr2po.benchmark.report import welch_p

    page = " ".join((README.parent / "docs" / "experiments.md").read_text().split())
    section = page[
        page.index("GRPO under the same settings (`grpo/shipped`") : page.index("**The initial noise, and 0.1.0's default")
    ]
    reported = (42, 43, 44, 45, 46)
    ours, grpo, p = {}, {}, {}
    for env in ("Hopper", "Walker2d", "HalfCheetah", "Ant"):
        a = _evals("mujoco-1m", "gr2po", "shipped@current", f"{env}-v5", reported)
        g = _evals("mujoco-1m", "grpo", "shipped@current", f"{env}-v5", reported)
        ours[env], grpo[env], p[env] = statistics.mean(a), statistics.mean(g), _shown_p(welch_p(a, g))
    shown = {env: _shown(value) for env, value in grpo.items()}
    tasks = (
        f"Hopper {shown['Hopper']}, Walker2d {shown['Walker2d']}, HalfCheetah {shown['HalfCheetah']} and Ant {shown['Ant']}"
    )
    assert f"reaches {tasks}" in section
    assert f"{ours['Hopper'] / grpo['Hopper']:.2g}× GRPO's on Hopper (p = {p['Hopper']})" in section
    assert f"{ours['Walker2d'] / grpo['Walker2d']:.2g}× on Walker2d (p = {p['Walker2d']})" in section
    random = statistics.mean(_evals("mujoco-1m", "random", "uniform", "HalfCheetah-v5", reported))
    assert random < grpo["HalfCheetah"] < 0 < ours["HalfCheetah"]  # "below zero, between random actions' and GR2PO's"
    assert f"random actions' {_shown(random)} and GR2PO's {_shown(ours['HalfCheetah'])} (p = {p['HalfCheetah']})" in section
    met = {env for env in ours if grpo[env] <= 0 or ours[env] >= 3 * grpo[env]}
    assert met == {"Hopper", "HalfCheetah"}  # "met on Hopper and HalfCheetah and missed on Walker2d and on Ant"
    assert grpo["Ant"] > ours["Ant"] and f"({shown['Ant']} against {_shown(ours['Ant'])}, p = {p['Ant']})" in section
    assert 0.9 * 1000 < grpo["Ant"] < 1000  # "close to the 1,000 that Ant's healthy reward pays"


#: docs/gr2po.md's ablation tables: (section title, first column's header, [(label, config)], the base config)
ABLATION_TABLES = {
    "group size": (
        "N (T = 1,024)",
        [("4 (shipped)", "shipped"), ("8", "n_envs=8"), ("32", "n_envs=32"), ("128", "n_envs=128"), ("512", "n_envs=512")],
    ),
    "rollout length": ("T (N = 4)", [("256", "n_steps=256"), ("1,024 (shipped)", "shipped"), ("4,096", "n_steps=4096")]),
    "ratio clipping": (
        "ε (`target_kl=0.1`)",
        [("0.1", "clip_range=0.1"), ("0.2", "clip_range=0.2"), ("0.3 (shipped)", "shipped"), ("none", "clip_range=none")],
    ),
    "return estimation": (
        "estimator",
        [
            ("`return` (GR2PO, eq. 3–5; shipped)", "shipped"),
            ("`gae_group` (the rollout's mean return as baseline)", "estimator=gae_group"),
            ("`gae_group_index` (the per-index group mean μ_t)", "estimator=gae_group_index"),
            ("`reward` (GRPO)", "estimator=reward"),
        ],
    ),
}
ABLATION_ENVS = ("Hopper-v5", "Walker2d-v5")
ABLATION_SEEDS = (42, 43, 44)
ABLATION_BUDGET = 3_000_000


def _ablation_values(config: str, env: str, at: int | None) -> list[float] | None:
    """The 3 seeds' eval returns of an ablation value at 3M (``at=None``) or read off the curves at ``at``;
    ``None`` while a seed is missing."""
    from sb3_gr2po.benchmark.report import _value_at
    from sb3_gr2po.benchmark.results import read_curve

    rows = [r for r in _rows("ablations") if (r["algo"], r["config"], r["env"]) == ("gr2po", config, env)]
    rows = [r for r in rows if int(r["seed"]) in ABLATION_SEEDS]
    if len(rows) < len(ABLATION_SEEDS):
        return None
    if at is None:
        return [float(r["eval_return"]) for r in rows]
    curves = README.parent / "benchmarks" / "results" / "curves" / "ablations"
    values = [
        _value_at(read_curve(curves / f"{env}__gr2po__{config}__seed{r['seed']}__{ABLATION_BUDGET}.csv"), at) for r in rows
    ]
    assert all(value is not None for value in values), (config, env, at)
    return [float(value) for value in values if value is not None]


def ablation_table(title: str) -> list[str] | None:
    """One of docs/gr2po.md's ablation tables, as it must read: per value and task the mean ± sample std over
    seeds 42-44 at 1M (off the curves) and at 3M, with Welch's p against shipped where it is below 0.05;
    ``None`` while a seed of any of its values is missing."""
    from sb3_gr2po.benchmark.report import welch_p

    header, entries = ABLATION_TABLES[title]
    columns = [f"{env.removesuffix('-v5')} at {budget}" for env in ABLATION_ENVS for budget in ("1M", "3M")]
    lines = [f"| {header} | " + " | ".join(columns) + " |", "|---" * (len(columns) + 1) + "|"]
    for label, config in entries:
        cells = [label]
        for env in ABLATION_ENVS:
            for at in (1_000_000, None):
                values = _ablation_values(config, env, at)
                if values is None:
                    return None
                cell = f"{_shown(statistics.mean(values))} ± {_shown(statistics.stdev(values))}"
                base = _ablation_values("shipped", env, at)
                p = None if config == "shipped" or base is None else welch_p(values, base)
                cells.append(cell + (f" (p = {_shown_p(p)})" if p is not None and p < 0.05 else ""))
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def test_the_ablation_tables_are_the_committed_rows():
    """docs/gr2po.md's ablation tables are what ablation_table computes from the rows and curves; an ablation
    with a seed still missing has no table, and the page says it is under way."""
    page = (README.parent / "docs" / "experiments.md").read_text()
    section = page[page.index("## The paper's ablations at CPU scale") :]
    for title, (header, _) in ABLATION_TABLES.items():
        table = ablation_table(title)
        if table is None:
            assert f"**{title.capitalize()}**: under way" in section and f"| {header} | Hopper at 1M |" not in section, title
            continue
        for line in table:
            assert line in section, (title, line)


def test_the_return_estimation_table_on_0_1_0_s_default_is_the_committed_rows():
    page = (README.parent / "docs" / "experiments.md").read_text()
    rows = {
        "`return` (GR2PO, eq. 3–5)": "default",
        "`gae_group` (the rollout's mean return as baseline)": "v0.1-estimator=gae_group",
        "`gae_group_index` (the per-index group mean μ_t)": "v0.1-estimator=gae_group_index",
        "`reward` (GRPO)": "v0.1-estimator=reward",
    }
    for label, config in rows.items():
        cells = [_evals("ablations", "gr2po", config, env, ABLATION_SEEDS) for env in ABLATION_ENVS]
        shown = " | ".join(f"{_shown(statistics.mean(v))} ± {_shown(statistics.stdev(v))}" for v in cells)
        assert f"| {label} | {shown} |" in page, (label, shown)


def _logged_updates(config: str, steps: int) -> tuple[int, int]:
    """Over an ablation value's curves (seeds 42-44, both tasks): the updates logged, and those the KL stop cut
    short of ``steps`` optimizer steps."""
    from sb3_gr2po.benchmark.results import read_curve

    curves = README.parent / "benchmarks" / "results" / "curves" / "ablations"
    logged = [
        point["gradient_steps"]
        for env in ABLATION_ENVS
        for seed in ABLATION_SEEDS
        for point in read_curve(curves / f"{env}__gr2po__{config}__seed{seed}__{ABLATION_BUDGET}.csv")
        if not math.isnan(point["gradient_steps"])
    ]
    return len(logged), sum(value < steps for value in logged)


def test_the_ablation_prose_numbers_are_the_committed_curves():
    page = " ".join((README.parent / "docs" / "experiments.md").read_text().split())
    logged, cut = _logged_updates("clip_range=none", 5)
    assert f"of the {logged} updates the six no-clipping curves log" in page and f"the KL stop cut {cut} short" in page
    # why the ablations run 3M: what ships has not finished learning at 1M (seed 42 of mujoco-1m, then of ablations)
    at_1m, at_3m = (
        [_shown(_evals(suite, "gr2po", "shipped", env, (42,))[0]) for env in ABLATION_ENVS]
        for suite in ("mujoco-1m", "ablations")
    )
    assert (
        f"seed 42: Hopper {at_1m[0]} and Walker2d {at_1m[1]} at 1M in `mujoco-1m`, {at_3m[0]} and {at_3m[1]} at 3M here"
        in page
    )


def test_the_blas_thread_cost_is_its_json():
    import json

    blas = json.loads((README.parent / "benchmarks" / "results" / "blas_threads.json").read_text())
    page = " ".join((README.parent / "docs" / "gr2po.md").read_text().split())
    assert f"N = {blas['command_args']['n_envs']}, 2 cores, took {blas['default_over_limited']:.2f}× as long" in page


def test_the_paused_issue_walker2d_run_is_where_the_page_says():
    import json

    run = "Walker2d-v5__gr2po__paper-minibatch-4096__seed42__10000000"
    progress = json.loads((README.parent / "benchmarks" / "in-flight" / "issue-walker2d" / run / "progress.json").read_text())
    page = " ".join((README.parent / "docs" / "experiments.md").read_text().split())
    assert f"paused at {progress['timesteps'] / 1e6:.2f}M of its {progress['budget'] // 1_000_000}M transitions" in page


AT = (1_000_000, None)  # the ablation tables' two budgets: 1M off the curves, and the runs' end


def _ablation_grid(configs: dict, envs: tuple[str, ...] = ABLATION_ENVS) -> dict:
    """``{(key, env, at): the 3 seeds' eval returns}`` for ``configs`` (``{key: config}``); skips the test while a
    seed is missing."""
    grid = {}
    for key, config in configs.items():
        for env in envs:
            for at in AT:
                values = _ablation_values(config, env, at)
                if values is None:
                    pytest.skip(f"a seed of {config} on {env} is still missing")
                grid[key, env, at] = values
    return grid


def _welch(a: list[float], b: list[float]) -> float:
    from sb3_gr2po.benchmark.report import welch_p

    p = welch_p(a, b)
    assert p is not None
    return p


def test_the_return_estimation_verdict_is_the_committed_rows():
    """The return-estimation ablation's prose, on what ships: its p-values and ratios from the rows and curves."""
    page = " ".join((README.parent / "docs" / "experiments.md").read_text().split())
    estimators = ("estimator=gae_group", "estimator=gae_group_index", "estimator=reward")
    grid = _ablation_grid({config: config for config in ("shipped", *estimators)})
    hopper = {config: grid[config, "Hopper-v5", 1_000_000] for config in ("shipped", *estimators)}
    mean = {config: statistics.mean(values) for config, values in hopper.items()}
    worst = max(_welch(hopper[config], hopper["shipped"]) for config in estimators)
    assert f"clearly ahead of all three (every p ≤ {_shown_p(worst)})" in page
    gae, index = (_shown_percent(mean[config] / mean["shipped"]) for config in estimators[:2])
    assert f"both GAE readings reach about a quarter of it ({gae} and {index})" in page
    rises = _welch(grid["estimator=gae_group", "Hopper-v5", None], grid["shipped", "Hopper-v5", None])
    assert f"`gae_group`'s p rises to {_shown_p(rises)}" in page
    walker = [_welch(grid[c, "Walker2d-v5", at], grid["shipped", "Walker2d-v5", at]) for c in estimators for at in AT]
    assert min(walker) > 0.05 and "On Walker2d nothing separates at three seeds (every p against MC is above 0.05)" in page
    ratios = " and ".join(f"{mean[config] / mean['estimator=reward']:.2g}×" for config in estimators[:2])
    ps = " and ".join(_shown_p(_welch(hopper[config], hopper["estimator=reward"])) for config in estimators[:2])
    assert f"on Hopper at 1M they are {ratios} GRPO's mean (p = {ps})" in page
    between = min(_welch(grid[estimators[0], env, at], grid[estimators[1], env, at]) for env in ABLATION_ENVS for at in AT)
    assert f"do not separate from each other on either task at either budget (every p ≥ {between:.2f})" in page


def test_the_group_size_verdict_is_the_committed_rows():
    """The group-size ablation's prose: update counts, p-values, ranges and the KL stop's cuts from the rows and curves."""
    page = " ".join((README.parent / "docs" / "experiments.md").read_text().split())
    groups = (4, 8, 32, 128, 512)
    configs = {n: "shipped" if n == 4 else f"n_envs={n}" for n in groups}
    values = _ablation_grid(configs)

    def p(n: int, env: str, at: int | None) -> float:
        return _welch(values[n, env, at], values[4, env, at])

    updates = ", ".join(str(math.ceil(ABLATION_BUDGET / (1024 * n))) for n in groups[:-1])
    assert f"make {updates} and {math.ceil(ABLATION_BUDGET / (1024 * 512))} updates" in page
    assert f"where N = 512 would make {math.ceil(80_000_000 / (1024 * 512))} updates" in page
    means = {key: statistics.mean(v) for key, v in values.items()}
    for at in AT:
        hopper = [means[n, "Hopper-v5", at] for n in groups]
        assert hopper == sorted(hopper, reverse=True), "the mean falls as N grows on Hopper"
        assert all(means[4, env, at] == max(means[n, env, at] for n in groups) for env in ABLATION_ENVS)
    four_against_eight = f"p = {_shown_p(p(8, 'Hopper-v5', 1_000_000))} at 1M, {_shown_p(p(8, 'Hopper-v5', None))} at 3M"
    assert f"N = 4 and 8 do not separate ({four_against_eight})" in page
    assert f"(every p ≤ {_shown_p(max(p(n, 'Hopper-v5', 1_000_000) for n in (32, 128, 512)))})" in page
    assert f"at 3M (p = {_shown_p(p(128, 'Hopper-v5', None))} and {_shown_p(p(512, 'Hopper-v5', None))})" in page
    n32 = values[32, "Hopper-v5", None]
    assert f"N = 32 stops at {_shown(statistics.mean(n32))} ± {_shown(statistics.stdev(n32))}" in page
    large = [value for n in (128, 512) for value in values[n, "Walker2d-v5", None]]
    assert f"N = 128 and 512 end between {min(large):.0f} and {max(large):.0f}" in page
    walker = min(p(n, "Walker2d-v5", at) for n in groups[1:] for at in AT)
    assert walker >= 0.1 and f"nothing separates from N = 4 (every p ≥ {walker:.2f})" in page
    shipped = values[4, "Walker2d-v5", None]
    assert f"whose seeds spread from {_shown(min(shipped))} to {_shown(max(shipped))}" in page
    for n in groups[1:]:
        logged, cut = _logged_updates(configs[n], 5 * 1024 * n // 4096)
        assert logged > 0 and cut == 0, n
    assert "The KL stop cut none of these updates short" in page


def test_the_rollout_length_verdict_and_the_choice_of_n_t_and_eps_are_the_committed_rows():
    """The rollout-length prose and "Choosing N, T and ε": ratios, p-values and orderings from the rows and curves."""
    page = " ".join((README.parent / "docs" / "experiments.md").read_text().split())
    lengths = {256: "n_steps=256", 1024: "shipped", 4096: "n_steps=4096"}
    values = _ablation_grid(lengths)
    means = {key: statistics.mean(v) for key, v in values.items()}
    assert all(means[1024, env, at] == max(means[t, env, at] for t in lengths) for env in ABLATION_ENVS for at in AT)
    short, long_ = (means[1024, "Hopper-v5", 1_000_000] / means[t, "Hopper-v5", 1_000_000] for t in (256, 4096))
    ps = [_welch(values[t, "Hopper-v5", 1_000_000], values[1024, "Hopper-v5", 1_000_000]) for t in (256, 4096)]
    assert all(p < 0.05 for p in ps)
    shown = f"{short:.2g}× T = 256's mean and {long_:.2g}× T = 4,096's (p = {_shown_p(ps[0])} and {_shown_p(ps[1])})"
    assert f"it reaches {shown}" in page
    at_3m = [_welch(values[t, env, None], values[1024, env, None]) for t in (256, 4096) for env in ABLATION_ENVS]
    assert all(p >= 0.05 for p in at_3m), "at 3M nothing separates from it"
    ends = [value for env in ABLATION_ENVS for value in values[4096, env, None]]
    assert all(950 <= value <= 1_100 for value in ends), "at T = 4,096 every seed ends near 1,000 on both tasks"
    for t in (256, 4096):
        logged, cut = _logged_updates(lengths[t], 5 * max(1, t * 4 // 4096))  # 5 epochs of minibatches of <= 4,096
        assert logged > 0 and cut == 0, t
    # "Choosing": the ratio clip's bullet
    clips = _ablation_grid({c: c for c in ("clip_range=0.1", "clip_range=0.2", "shipped", "clip_range=none")})
    names = ("clip_range=0.1", "clip_range=0.2", "shipped", "clip_range=none")
    for env in ABLATION_ENVS:
        assert min(names, key=lambda c: statistics.mean(clips[c, env, None])) == "clip_range=none", env
    for at in AT:
        assert max(names, key=lambda c: statistics.stdev(clips[c, "Hopper-v5", at])) == "clip_range=0.1", at
    assert "0.1 spread its Hopper seeds the most at both budgets" in page
    # the three clips against each other: the shipped 0.3 has the highest mean everywhere and separates from neither;
    # of the twelve pairwise comparisons only 0.1 against 0.2 on Walker2d at 3M falls below 0.05
    columns = [(env, at) for env in ABLATION_ENVS for at in AT]
    assert all(max(names[:3], key=lambda c: statistics.mean(clips[c, env, at])) == "shipped" for env, at in columns)
    assert "ε = 0.3 has the highest mean of the three clips in all four columns" in page
    pairs = {(a, b, env, at): _welch(clips[a, env, at], clips[b, env, at]) for a, b in itertools.combinations(names[:3], 2)
             for env, at in columns}  # fmt: skip
    below = [key for key, p in pairs.items() if p < 0.05]
    assert below == [("clip_range=0.1", "clip_range=0.2", "Walker2d-v5", None)]
    walker = {c: _shown(statistics.mean(clips[c, "Walker2d-v5", None])) for c in names[:3]}
    assert (
        f"one of the twelve pairwise comparisons (three pairs, two tasks, two budgets) falls below 0.05: on Walker2d at"
        f" 3M ε = 0.2 is behind 0.1 ({walker['clip_range=0.2']} against {walker['clip_range=0.1']},"
        f" p = {_shown_p(pairs[below[0]])}), while the shipped 0.3 separates from neither"
        f" (p = {_shown_p(pairs['clip_range=0.2', 'shipped', 'Walker2d-v5', None])} against 0.2,"
        f" {_shown_p(pairs['clip_range=0.1', 'shipped', 'Walker2d-v5', None])} against 0.1)" in page
    )
    # chance: at least one of 12 independent tests below 0.05 has probability 1 - 0.95^12 = 0.46
    assert round(1 - 0.95**12, 1) == 0.5 and "what chance alone gives about half the time" in page


#: docs/experiments.md's wall-clock table: (column header, algo, config) per entry of suite wallclock-15min
WALLCLOCK_ENTRIES = (
    ("GR2PO (`gr2po/shipped`)", "gr2po", "shipped"),
    ("PPO, same sampler (`ppo/same-sampler`)", "ppo", "same-sampler"),
    ("PPO, RL Zoo (`ppo/zoo`)", "ppo", "zoo"),
    ("SAC, RL Zoo (`sac/zoo`)", "sac", "zoo"),
)
WALLCLOCK_ENVS = ("Hopper-v5", "Walker2d-v5", "HalfCheetah-v5", "Ant-v5")
#: how the page's prose names each entry
WALLCLOCK_NAMES = {
    ("gr2po", "shipped"): "GR2PO",
    ("ppo", "same-sampler"): "PPO on the same sampler",
    ("ppo", "zoo"): "RL Zoo's PPO",
    ("sac", "zoo"): "RL Zoo's SAC",
}


def _wallclock_rows(algo: str, config: str, env: str) -> list[dict[str, str]] | None:
    """The rows of an entry of wallclock-15min on a task (seeds 42-44); ``None`` while a seed is missing."""
    rows = [r for r in _rows("wallclock-15min") if (r["algo"], r["config"], r["env"]) == (algo, config, env)]
    rows = [r for r in rows if int(r["seed"]) in ABLATION_SEEDS]
    return rows if len(rows) == len(ABLATION_SEEDS) else None


def _reached(row: dict[str, str]) -> int:
    """The transitions a wall-clock run reached in its seconds: its curve's last point."""
    return int(_curve(row)[-1]["timesteps"])


def wallclock_table() -> list[str] | None:
    """docs/experiments.md's wall-clock table, as it must read: per task and entry the mean eval return ± sample std
    over seeds 42-44 after 900 s of training, Welch's p against GR2PO where it is below 0.05, and the mean
    transitions reached; ``None`` while a run is missing."""
    from sb3_gr2po.benchmark.report import welch_p

    lines = ["| task | " + " | ".join(header for header, _, _ in WALLCLOCK_ENTRIES) + " |", "|---" * 5 + "|"]
    for env in WALLCLOCK_ENVS:
        cells = [env]
        base = _wallclock_rows("gr2po", "shipped", env)
        for _, algo, config in WALLCLOCK_ENTRIES:
            rows = _wallclock_rows(algo, config, env)
            if rows is None or base is None:
                return None
            values = [float(r["eval_return"]) for r in rows]
            p = None if algo == "gr2po" else welch_p(values, [float(r["eval_return"]) for r in base])
            cell = f"{_shown(statistics.mean(values))} ± {_shown(statistics.stdev(values))}"
            cell += f" (p = {_shown_p(p)})" if p is not None and p < 0.05 else ""
            cells.append(cell + f"; {statistics.mean(_reached(r) for r in rows) / 1e6:#.2g}M")
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _curve(row: dict[str, str], suite: str = "wallclock-15min") -> list[dict[str, float]]:
    """A run's learning curve (``row``: its env, algo, config, seed and budget as ``timesteps``)."""
    from sb3_gr2po.benchmark.results import read_curve

    run = f"{row['env']}__{row['algo']}__{row['config']}__seed{row['seed']}__{row['timesteps']}"
    return read_curve(README.parent / "benchmarks" / "results" / "curves" / suite / f"{run}.csv")


def _wallclock_values(env: str, last: int = 1) -> dict[tuple[str, str], list[float]] | None:
    """Per entry of wallclock-15min on a task, each seed's eval return: the row's (``last=1``) or the mean of its
    curve's last ``last`` evaluations; ``None`` while a run is missing."""
    values = {}
    for _, algo, config in WALLCLOCK_ENTRIES:
        rows = _wallclock_rows(algo, config, env)
        if rows is None:
            return None
        values[algo, config] = [
            float(r["eval_return"]) if last == 1 else statistics.mean(point["eval_return"] for point in _curve(r)[-last:])
            for r in rows
        ]
    return values


def _wallclock_untrained() -> list[tuple[str, str]]:
    """The tasks of wallclock-15min where no entry ends above the untrained policies, with that return: the
    generated page's note under its time-to-reach table."""
    benchmark = (README.parent / "docs" / "benchmark.md").read_text()
    suite = benchmark[benchmark.index("## Suite `wallclock-15min`") :]
    return re.findall(r"(\w+-v5) \(untrained ([\d,]+), best final mean", suite)


def wallclock_verdicts(last: int = 1) -> dict[str, tuple[str, float, tuple[str, str], tuple[str, str]]] | None:
    """Per task, the page's answer to "which gives the best policy for the same 15 minutes, and by how much":
    the entry with the highest mean eval return after 900 s, the next one, the ratio of their means and Welch's
    p, as the sentence that must state them, with that p, the best and the next entry; ``None`` while a run is
    missing. ``last``: each run's return is the mean of its last ``last`` evaluations (1: the row's)."""
    from sb3_gr2po.benchmark.report import welch_p

    verdicts = {}
    for env in WALLCLOCK_ENVS:
        values = _wallclock_values(env, last)
        if values is None:
            return None
        best, after = sorted(values, key=lambda entry: statistics.mean(values[entry]), reverse=True)[:2]
        p = welch_p(values[best], values[after])
        assert p is not None

        ratio = statistics.mean(values[best]) / statistics.mean(values[after])
        verdict = "ahead" if p < 0.05 else "not separated at three seeds"
        first, second = (f"{WALLCLOCK_NAMES[e]} ({_shown(statistics.mean(values[e]))} ± {_shown(statistics.stdev(values[e]))})"
                         for e in (best, after))  # fmt: skip
        sentence = f"{env.removesuffix('-v5')}: {first} over {second}, {ratio:.2f}× (p = {_shown_p(p)}, {verdict})"
        verdicts[env] = (sentence, p, best, after)
    return verdicts


def _check_wallclock_pair(section: str) -> None:
    """The page's GR2PO against PPO on the same sampler, the pair complete on all seeds first."""
    from sb3_gr2po.benchmark.report import welch_p

    pairs, ratios, p = [], [], {}
    for env in WALLCLOCK_ENVS:
        ours, theirs = _wallclock_rows("gr2po", "shipped", env), _wallclock_rows("ppo", "same-sampler", env)
        assert ours is not None and theirs is not None, env
        a, b = ([float(r["eval_return"]) for r in rows] for rows in (ours, theirs))
        p[env] = welch_p(a, b)
        shown = (f"{_shown(statistics.mean(v))} ± {_shown(statistics.stdev(v))}" for v in (a, b))
        pairs.append(f"{env.removesuffix('-v5')} {next(shown)} against {next(shown)} (p = {_shown_p(p[env])})")
        ratios.append(f"{statistics.mean(map(_reached, ours)) / statistics.mean(map(_reached, theirs)):.2g}×")
    assert ", ".join(pairs[:3]) + f" and {pairs[3]}" in section
    assert f"with {', '.join(ratios[:3])} and {ratios[3]} PPO's transitions" in section
    assert [env for env in WALLCLOCK_ENVS if p[env] < 0.05] == ["Walker2d-v5"]  # "clearly behind on Walker2d", the rest not
    assert "clearly behind on Walker2d, ahead in the mean on Hopper and HalfCheetah without separating" in section


def test_the_wallclock_table_is_the_committed_rows():
    """docs/experiments.md's wall-clock table and verdict are what wallclock_table and wallclock_verdicts compute
    from the rows and curves; while a run is missing the page has neither and says how many of the 48 are in.
    The pair complete first (GR2PO against PPO on the same sampler) is stated either way."""
    import inspect

    from sb3_gr2po.benchmark.configs import load_suites, resolve_config

    page = (README.parent / "docs" / "experiments.md").read_text()
    section = " ".join(page[page.index("**Wall-clock**") : page.index("### Choosing N, T and ε")].split())
    suites_list = " ".join((README.parent / "docs" / "gr2po.md").read_text().split())  # its "How to replicate"
    _check_wallclock_pair(section)
    table, verdicts = wallclock_table(), wallclock_verdicts()
    assert (table is None) == (verdicts is None)
    if table is None or verdicts is None:
        finished = len([r for r in _rows("wallclock-15min") if int(r["seed"]) in ABLATION_SEEDS])
        assert f"under way, {finished} of its 48 runs in" in section and "| task |" not in section
        assert f"under way: `wallclock-15min` (under way: {finished} of 48 runs)" in suites_list
        return
    for line in table:
        assert line in section, line
    for sentence, *_ in verdicts.values():
        assert sentence in section, sentence
    assert "under way" not in section and "no verdict" not in section
    assert "`wallclock-15min` (under way" not in suites_list and "complete: `ablations`" in suites_list
    assert "`wallclock-15min`" in suites_list[suites_list.index("complete: `ablations`") : suites_list.index("paused,")]
    # the generated page's table says the same: its best, next and verdict per task
    benchmark = (README.parent / "docs" / "benchmark.md").read_text()
    benchmark = benchmark[benchmark.index("## Suite `wallclock-15min`") :]
    best_table = benchmark[benchmark.index("**Best for the same 900 s**") :].split("\n\n")[1].splitlines()
    for env, (_, p, best, after) in verdicts.items():
        (row,) = (line for line in best_table if line.startswith(f"| {env} |"))
        cells = [cell.strip() for cell in row.split("|")[1:-1]]
        assert cells[1].startswith(f"{'/'.join(best)} (") and cells[2].startswith(f"{'/'.join(after)} ("), row
        assert cells[6].split(";")[0] == (f"{'/'.join(best)} ahead" if p < 0.05 else "not separated"), row
    # Walker2d: GR2PO last, level with SAC
    walker = _wallclock_values("Walker2d-v5")
    assert walker is not None
    from sb3_gr2po.benchmark.report import welch_p

    sac = walker["sac", "zoo"]
    assert min(walker, key=lambda entry: statistics.mean(walker[entry])) == ("gr2po", "shipped")
    level_p = _shown_p(welch_p(walker["gr2po", "shipped"], sac))
    level = f"({_shown(statistics.mean(sac))} ± {_shown(statistics.stdev(sac))}, p = {level_p})"
    assert f"GR2PO's mean is the lowest of the four, level with RL Zoo's SAC {level}" in section
    # where no entry ends above the untrained policies (the generated page's note under its time-to-reach table)
    assert _wallclock_untrained() == [("Ant-v5", "990")]
    assert "and on Ant no entry ends above the untrained policies' 990" in section
    from gymnasium.envs.mujoco.ant_v5 import AntEnv  # "its healthy reward, 1 a step, less its control cost"

    assert inspect.signature(AntEnv.__init__).parameters["healthy_reward"].default == 1.0
    # the verdicts over each run's last three evaluations: the same best, next and verdict, but on Ant
    late = wallclock_verdicts(last=3)
    assert late is not None
    for env in WALLCLOCK_ENVS:
        same = (late[env][2], late[env][3], late[env][1] < 0.05) == (
            verdicts[env][2],
            verdicts[env][3],
            verdicts[env][1] < 0.05,
        )
        assert same != (env == "Ant-v5"), env
        assert (late[env][1] < 0.05) == (env == "Walker2d-v5"), env  # "ahead on Walker2d, not separated on the other three"
    assert (late["Ant-v5"][2], late["Ant-v5"][3]) == (verdicts["Ant-v5"][3], verdicts["Ant-v5"][2])  # "swap places"
    ant = _wallclock_values("Ant-v5", last=3)
    assert ant is not None
    late_means = {entry: _shown(statistics.mean(values)) for entry, values in ant.items()}
    shown = f"(GR2PO {late_means['gr2po', 'shipped']}, PPO on the same sampler {late_means['ppo', 'same-sampler']})"
    assert f"only on Ant do the first two swap places {shown}" in section
    evaluations = {round(point["wall_s"]) for r in _rows("wallclock-15min") for point in _curve(r)[-3:]}
    assert evaluations <= set(range(805, 906)) and "the last 90 of its 900 s" in section  # 810, 855, 900 s
    # who reaches the halfway return first (the generated page's time-to-reach table), and in how many seconds
    times = benchmark[benchmark.index("**Time to reach a return**") :].split("\n\n")[1].splitlines()
    header = [cell.strip() for cell in times[0].split("|")[1:-1]]
    first, never, said = [], [], []
    for line in times[2:]:
        cells = dict(zip(header, (cell.strip() for cell in line.split("|")[1:-1]), strict=True))
        seconds = {entry: float(cell.split(" s ")[0]) for entry, cell in cells.items() if re.match(r"[\d.]+ s \(", cell)}
        ranked = sorted(seconds, key=seconds.__getitem__)
        task = cells["env"].removesuffix("-v5")
        if ranked and ranked[0] == "gr2po/shipped":
            first.append(task)
            name = WALLCLOCK_NAMES[tuple(ranked[1].split("/"))]  # type: ignore[index]
            said.append(f"{task} {cells['gr2po/shipped'].split(' (')[0]} against {name}'s {cells[ranked[1]].split(' (')[0]}")
        if cells["gr2po/shipped"].startswith("not reached"):
            never.append(task)
    assert (first, never) == (["Hopper", "HalfCheetah"], ["Walker2d"])  # as the page says
    assert "GR2PO is the first to the halfway return on Hopper and HalfCheetah and never reaches it on Walker2d" in section
    assert f"{said[0]}, {said[1]}, closer than one 45 s evaluation interval" in section
    suite = load_suites()["wallclock-15min"]
    assert suite.wall_clock_s is not None and suite.wall_clock_s / suite.evaluations == 45  # the evaluation interval
    # "its PPO steps one env on every task, and its SAC, one gradient step per transition on one thread (after
    # 10,000 random ones)": the zoo's entries as the runner resolves them, and the rows' threads
    for env in WALLCLOCK_ENVS:
        ppo, sac_config = resolve_config("ppo", "zoo", env), resolve_config("sac", "zoo", env)
        hyper = sac_config["hyperparams"]
        assert ppo["n_envs"] == 1 and sac_config["n_envs"] == 1, env
        assert (hyper["train_freq"], hyper["gradient_steps"], hyper["learning_starts"]) == (1, 1, 10_000), env
    assert {r["machine"].split("; ")[-1] for r in _rows("wallclock-15min")} == {"1 thread(s) per run"}
    assert (
        "its PPO steps one env on every task, and its SAC, one gradient step per transition on one thread (after 10,000"
        in section
    )
    means = sorted(statistics.mean(_reached(r) for r in _wallclock_rows("sac", "zoo", env) or []) for env in WALLCLOCK_ENVS)
    assert f"reaches only {means[0] / 1e6:#.2g}M to {means[-1] / 1e6:#.2g}M transitions in the 900 s" in section
    # every row had its core (the generated check: none below 0.9)
    load = benchmark[benchmark.index("**Did each run have its core?**") :].split("\n\n")[1].splitlines()[2:]
    assert len(load) == 16 and all(line.endswith("| none |") for line in load)
    assert "Every row in the table had at least 0.9 of its core" in section


def test_the_readme_states_the_wallclock_verdict():
    """README's learning section: the wall-clock study's answer, from the same rows as the page's verdict, once
    all 48 runs are in (before, that it is not finished)."""
    from sb3_gr2po.benchmark.report import welch_p

    flat = " ".join(README.read_text().split())
    verdicts = wallclock_verdicts()
    if verdicts is None:
        assert "the equal-wall-clock one (`wallclock-15min`) is not finished" in flat
        return
    ours, ppo = (("gr2po", "shipped"), ("ppo", "same-sampler"))
    for env in ("Hopper-v5", "HalfCheetah-v5"):
        assert verdicts[env][2] == ours and verdicts[env][1] >= 0.05, env  # "without separating from the next entry"
    assert verdicts["Walker2d-v5"][2] == ppo and verdicts["Walker2d-v5"][1] < 0.05  # "far ahead"
    values = _wallclock_values("Walker2d-v5")
    assert values is not None
    walker = [values[ppo], values[ours]]
    means = [_shown(statistics.mean(values)) for values in walker]
    shown = f"({means[0]} against GR2PO's {means[1]}, p = {_shown_p(welch_p(*walker))})"
    assert (
        "**At equal wall-clock** (15 minutes a run here, `wallclock-15min`, 3 seeds) GR2PO has the highest mean on Hopper"
        f" and HalfCheetah without separating from the next entry, PPO on the same sampler is far ahead on Walker2d {shown},"
        " and on Ant no algorithm ends above the untrained policy" in flat
    )
    assert [env for env, _ in _wallclock_untrained()] == ["Ant-v5"]


def test_the_overshoot_of_an_on_policy_budget_is_read_from_the_curves():
    """docs/gr2po.md: an on-policy run trains to the end of its budget's rollout; N = 512's curves end there."""
    from sb3_gr2po.benchmark.configs import resolve_config

    resolved = resolve_config("gr2po", "n_envs=512", "Hopper-v5")
    rollout = resolved["hyperparams"]["n_steps"] * resolved["n_envs"]
    rows = [r for r in _rows("ablations") if (r["algo"], r["config"]) == ("gr2po", "n_envs=512")]
    ends = {(r["env"], int(r["seed"])): int(_curve(r, "ablations")[-1]["timesteps"]) for r in rows}
    budget = int(rows[0]["timesteps"])
    assert len(rows) == 6 and all(int(r["timesteps"]) == budget for r in rows)
    end = -(-budget // rollout) * rollout  # the rollout the budget falls in, trained to its end
    resumed = ends.pop(("Hopper-v5", 43))
    assert set(ends.values()) == {end} and end > budget and end < resumed < end + rollout
    assert f"with the same {end // rollout} updates" in " ".join((README.parent / "docs" / "gr2po.md").read_text().split())
    page = " ".join((README.parent / "docs" / "gr2po.md").read_text().split())
    assert f"`ablations`' N = 512, rollouts of {rollout:,}, trains {end:,} of its {budget // 1_000_000}M" in page
    assert (
        f"Hopper-v5 seed 43, resumed by an older runner from a checkpoint inside a rollout, ends its curve at {resumed:,}"
        in page
    )
    assert f"ends at {resumed:,}" in " ".join((README.parent / "CHANGELOG.md").read_text().split())


def test_the_cost_of_mujoco_long_is_computed_from_the_rows():
    """The suites list's "about 39 core-hours" for `mujoco-long`: 10M over each entry's mean transitions/s in mujoco-1m."""
    from sb3_gr2po.benchmark.configs import load_suites

    suite = load_suites()["mujoco-long"]
    rows = _rows("mujoco-1m")
    hours = 0.0
    for run in suite.runs():
        fps = [float(r["fps"]) for r in rows if (r["algo"], r["config"], r["env"]) == (run.algo, run.config, run.env)]
        hours += run.budget / statistics.mean(fps) / 3600
    page = " ".join((README.parent / "docs" / "gr2po.md").read_text().split())
    assert (
        f"`mujoco-long` (what ships and PPO on the same sampler, 10M transitions, 3 seeds: about {hours:.0f} core-hours"
        in page
    )
    # what an entry's finished runs took, against that estimate for them
    long_rows = _rows("mujoco-long")
    for (algo, config), name in ((("gr2po", "shipped"), "GR2PO's 12 runs"), (("ppo", "same-sampler"), "PPO's 12 runs")):
        finished = [r for r in long_rows if (r["algo"], r["config"]) == (algo, config)]
        if len(finished) < sum(1 for run in suite.runs() if (run.algo, run.config) == (algo, config)):
            assert f"{name} took" not in page
            continue
        rates = {
            env: statistics.mean(float(r["fps"]) for r in rows if (r["algo"], r["config"], r["env"]) == (algo, config, env))
            for env in {r["env"] for r in finished}
        }
        took = sum(float(r["wall_s"]) for r in finished) / 3600
        estimate = sum(float(r["timesteps"]) / rates[r["env"]] for r in finished) / 3600
        ratios = [float(r["fps"]) / rates[r["env"]] for r in finished]
        assert (
            f"{name} took {took:.1f} core-hours where that estimate gives them {estimate:.1f}, at"
            f" {min(ratios):.2f} to {max(ratios):.2f} of `mujoco-1m`'s transitions/s" in page
        )


def _assert_mujoco_long_progress(flat: str) -> None:
    """The README's state of `mujoco-long`: not run, under way with the finished runs each entry has in the rows,
    or complete (then neither phrase stands)."""
    from collections import Counter

    from sb3_gr2po.benchmark.configs import load_suites

    path = README.parent / "benchmarks" / "results" / "mujoco-long.csv"
    if not path.exists():
        assert "(`mujoco-long`) is not run yet" in flat
        return
    planned = Counter((run.algo, run.config) for run in load_suites()["mujoco-long"].runs())
    done = Counter(key for key in ((r["algo"], r["config"]) for r in _rows("mujoco-long")) if key in planned)
    assert "(`mujoco-long`) is not run yet" not in flat
    gr2po, ppo = ("gr2po", "shipped"), ("ppo", "same-sampler")
    assert set(planned) == {gr2po, ppo}

    # what ships at 10M: per task the finished seeds' mean ± sample std, beside the same runs' evaluations at 1M and 3M
    def curve(env: str, seed: int) -> list[dict[str, float]]:
        row = {"env": env, "algo": "gr2po", "config": "shipped", "seed": str(seed), "timesteps": "10000000"}
        return _curve(row, "mujoco-long")

    def seeds_done(env: str) -> tuple[int, ...]:
        rows = _rows("mujoco-long")
        return tuple(sorted(int(r["seed"]) for r in rows if (r["env"], r["algo"], r["config"]) == (env, *gr2po)))

    def at(env: str, timesteps: int) -> float:
        """The finished seeds' mean evaluation at ``timesteps`` (a point every curve has)."""
        points = [{int(p["timesteps"]): p["eval_return"] for p in curve(env, seed)} for seed in seeds_done(env)]
        return statistics.mean(values[timesteps] for values in points)

    def final(env: str) -> str:
        values = _evals("mujoco-long", "gr2po", "shipped", env, seeds_done(env))
        return f"{_shown(statistics.mean(values))} ± {_shown(statistics.stdev(values))}"

    learners = ("Hopper-v5", "Walker2d-v5", "HalfCheetah-v5")
    assert all(seeds_done(env) == (42, 43, 44) for env in learners)
    assert all(at(env, 1_000_000) < at(env, 3_000_000) < statistics.mean(
        _evals("mujoco-long", "gr2po", "shipped", env, (42, 43, 44))) for env in learners)  # fmt: skip
    hopper, walker, cheetah = (final(env) for env in learners)
    early = {t: ", ".join(_shown(at(env, t)) for env in learners[:2]) + f" and {_shown(at(learners[2], t))}"
             for t in (1_000_000, 3_000_000)}  # fmt: skip
    assert (
        f"as it ships, Hopper {hopper}, Walker2d {walker} and HalfCheetah {cheetah} at 10M transitions (suite `mujoco-long`,"
        f" seeds 42–44), where the same runs' evaluations averaged {early[1_000_000]} at 1M and {early[3_000_000]} at 3M"
        in flat
    )
    ant_seeds = seeds_done("Ant-v5")
    untrained = [curve("Ant-v5", seed)[0]["eval_return"] for seed in ant_seeds]
    assert all(p["eval_return"] < min(untrained) for seed in ant_seeds for p in curve("Ant-v5", seed)[1:])
    label = "" if len(ant_seeds) == 3 else f" (seeds {_and([str(seed) for seed in ant_seeds])})"
    assert (
        f"On Ant its return falls: {_shown(at('Ant-v5', 1_000_000))} at 1M, {_shown(at('Ant-v5', 3_000_000))} at 3M and"
        f" {final('Ant-v5')} at 10M{label}, below the untrained policy's {_shown(min(untrained))} to"
        f" {_shown(max(untrained))} at every evaluation after step 0" in flat
    )
    later = [p["eval_return"] for p in curve("Walker2d-v5", 42) if p["timesteps"] >= 1_500_000]
    assert f"seed 42's Walker2d evaluations stay between {_shown(min(later))} and {_shown(max(later))} from 1.5M on" in flat

    if done == planned:
        assert "(`mujoco-long`) is under way" not in flat
        return
    assert (
        f"(`mujoco-long`) is under way: GR2PO as it ships has finished {done[gr2po]} of its {planned[gr2po]} runs"
        f" and PPO on the same sampler {done[ppo]} of {planned[ppo]}" in flat
    )


README_TASKS = ("Hopper-v5", "Walker2d-v5", "HalfCheetah-v5", "Ant-v5")
REPORTED = (42, 43, 44, 45, 46)
#: seeds no choice saw, for re-checks (``run --fresh-seeds``): the constructor's defaults in defaults-1m
FRESH = (3000, 3001, 3002, 3003, 3004)
#: the tuning seeds of the search for a new default (candidates-1m)
TUNING = (1000, 1001, 1002, 1003, 1004)
#: the README's learning table: (suite, algo, config, seeds) per column
README_COLUMNS = (
    ("defaults-1m", "gr2po", "constructor-defaults@current", REPORTED),
    ("defaults-1m", "gr2po", "constructor-defaults@current", FRESH),
    ("defaults-1m", "ppo", "sb3-defaults@current", REPORTED),
    ("mujoco-1m", "gr2po", "shipped@current", REPORTED),
    ("mujoco-1m", "grpo", "shipped@current", REPORTED),
    ("mujoco-1m", "ppo", "same-sampler@current", REPORTED),
    ("mujoco-1m", "ppo", "zoo@current", (42, 43, 44)),
)


def test_the_readme_says_where_the_defaults_do_not_carry():
    """README's "Which configuration": the constructor's defaults against random actions and the task's zoo
    entry on small-tasks' reported seeds, with each task's budget."""
    from sb3_gr2po.benchmark.configs import load_suites

    flat = " ".join(README.read_text().split())
    budget = load_suites()["small-tasks"].budget_of

    def shown(config: str, env: str, algo: str = "gr2po") -> str:
        values = _evals("small-tasks", algo, config, env, (42, 43, 44, 45, 46))
        return f"{_shown(statistics.mean(values))} ± {_shown(statistics.stdev(values))}"

    defaults = {env: shown("constructor-defaults", env) for env in ("CartPole-v1", "InvertedPendulum-v5", "Pendulum-v1")}
    assert f"CartPole-v1 {defaults['CartPole-v1']} at {budget('CartPole-v1') // 1000}k transitions" in flat
    entry = shown("gymnasium-obs-norm", "InvertedPendulum-v5")
    assert f"InvertedPendulum-v5 {defaults['InvertedPendulum-v5']} at 100k (its zoo entry {entry})" in flat
    assert budget("InvertedPendulum-v5") == 100_000 and budget("Pendulum-v1") == 200_000
    random, entry = shown("uniform", "Pendulum-v1", "random"), shown("pendulum-200k-trial-37", "Pendulum-v1")
    assert (
        f"Pendulum-v1 {defaults['Pendulum-v1']} at 200k, no better than random actions ({random}; its zoo entry {entry})"
        in flat
    )
    pendulum = _evals("small-tasks", "gr2po", "constructor-defaults", "Pendulum-v1")
    assert statistics.mean(pendulum) < statistics.mean(_evals("small-tasks", "random", "uniform", "Pendulum-v1"))


def test_the_readmes_learning_summary_is_the_committed_rows():
    """README's "Does it learn?" and "Which configuration": the table's means, and each bullet's ratio and Welch p."""
    from sb3_gr2po.benchmark.report import welch_p

    text = README.read_text()
    section = text[text.index("## Does it learn?") : text.index("## Speed")]
    flat = " ".join(section.split())
    runs = {
        (column, env): _evals(*spec[:3], env, spec[3]) for column, spec in enumerate(README_COLUMNS) for env in README_TASKS
    }
    mean = {key: statistics.mean(values) for key, values in runs.items()}
    for env in README_TASKS:
        assert f"| {env} | " + " | ".join(_shown(mean[column, env]) for column in range(len(README_COLUMNS))) + " |" in section
    # against PPO's defaults: ahead on all four, clearly on HalfCheetah and Ant
    assert all(mean[0, env] > mean[2, env] for env in README_TASKS) and "ahead in the mean on all four tasks" in flat
    clear = {env for env in README_TASKS if _welch(runs[0, env], runs[2, env]) < 0.05}
    assert clear == {"HalfCheetah-v5", "Ant-v5"} and "clearly (Welch p < 0.05 at five seeds) on HalfCheetah and Ant" in flat

    def against(env: str, column: int) -> str:  # GR2PO on EnvPool against another column: ratio and p
        return f"{_shown_ratio(mean[3, env], mean[column, env])}, p = {_shown_p(welch_p(runs[3, env], runs[column, env]))}"

    hopper_p = _shown_p(_welch(runs[3, "Hopper-v5"], runs[5, "Hopper-v5"]))
    assert f"behind on Hopper (56 % of PPO on the same sampler, p = {hopper_p})" in flat
    assert _shown_ratio(mean[3, "Hopper-v5"], mean[5, "Hopper-v5"]) == "56 %"
    assert f"Walker2d ({against('Walker2d-v5', 5)})" in flat
    cheetah = f"HalfCheetah ({against('HalfCheetah-v5', 5)}, and "
    assert cheetah + f"{_shown_ratio(mean[3, 'HalfCheetah-v5'], mean[6, 'HalfCheetah-v5'])} of RL Zoo's PPO)" in flat
    assert f"ahead on Ant only in the mean ({against('Ant-v5', 5)}: not separated at five seeds)" in flat
    assert _welch(runs[3, "Ant-v5"], runs[5, "Ant-v5"]) >= 0.05
    assert (
        all(mean[3, env] < max(mean[5, env], mean[6, env]) for env in README_TASKS[:3])
        and mean[3, "Ant-v5"] > mean[5, "Ant-v5"]
    )
    grpo = mean[3, "Hopper-v5"] / mean[4, "Hopper-v5"]
    assert (
        f"it is {grpo:.2g}× on Hopper and behind on Ant ({_shown(mean[3, 'Ant-v5'])} against {_shown(mean[4, 'Ant-v5'])})"
        in flat
    )
    # more transitions: what ships at 3M (ablations), the issue's setting at 10M
    hopper, walker = (
        statistics.mean(_evals("ablations", "gr2po", "shipped", env, ABLATION_SEEDS)) for env in README_TASKS[:2]
    )
    assert f"average Hopper {_shown(hopper)} and Walker2d {_shown(walker)} at 3M, suite `ablations`)" in flat
    issue = _evals("issue-walker2d", "gr2po", "issue-walker2d", "Walker2d-v5", (42, 43))
    assert f"Walker2d reaches {_shown(issue[0])} and {_shown(issue[1])} at 10M" in flat
    _assert_mujoco_long_progress(flat)
    # which configuration: the constructor's defaults as the README states them
    import inspect

    from sb3_gr2po import GR2PO

    defaults = {k: v.default for k, v in inspect.signature(GR2PO.__init__).parameters.items()}
    n, t = defaults["n_envs"], defaults["n_steps"]
    assert defaults["batch_size"] is None and n * t == 4096  # None: the whole rollout, up to 4,096
    eps, kl, epochs = defaults["clip_range"], defaults["target_kl"], defaults["n_epochs"]
    stated = (
        f"(N = {n}, T = {t:,}, the whole rollout of {n * t:,} as one minibatch, {epochs} epochs, ε = {eps}, `target_kl={kl}`)"
    )
    assert stated in flat
    # the zoo's entries against the defaults on EnvPool, on the same seeds
    entries = {
        "HalfCheetah-v5": "halfcheetah-1m-trial-35@current",
        "Ant-v5": "ant-1m-trial-32@current",
        "Hopper-v5": "hopper-1m-trial-38@current",
        "Walker2d-v5": "default@current",
    }
    zoo = {env: _evals("mujoco-1m", "gr2po", config, env, REPORTED) for env, config in entries.items()}
    ps = {env: _welch(zoo[env], runs[3, env]) for env in entries}
    above, level = ("HalfCheetah-v5", "Ant-v5"), ("Hopper-v5", "Walker2d-v5")
    assert all(statistics.mean(zoo[env]) > mean[3, env] and ps[env] < 0.05 for env in above)
    assert all(ps[env] >= 0.05 for env in level)
    for names, word in ((above, "above the defaults on EnvPool"), (level, "level with them")):
        means = " and ".join(_shown(statistics.mean(zoo[env])) for env in names)
        theirs = " and ".join(_shown(mean[3, env]) for env in names)
        shown_ps = " and ".join(_shown_p(ps[env]) for env in names)
        assert f"{word} ({means} against {theirs}, p = {shown_ps})" in flat, word


def test_coming_from_ppo_states_the_constructors_defaults():
    """ "Coming from PPO", point 4: every `name=value` it gives is the constructor's default, and it names those
    where GR2PO's default differs from PPO's."""
    import inspect

    from stable_baselines3 import PPO

    from sb3_gr2po import GR2PO

    page = (README.parent / "docs" / "gr2po.md").read_text()
    point = page[page.index("4. **Other defaults.**") : page.index("5. **Refused where PPO goes on.**")]
    stated = dict(re.findall(r"`(\w+)=([^`]+)`", point))
    from sb3_gr2po.gr2po.policies import ActorPolicy

    ours = {k: v.default for k, v in inspect.signature(GR2PO.__init__).parameters.items()}
    ppo = {k: v.default for k, v in inspect.signature(PPO.__init__).parameters.items()}
    policy = {k: v.default for k, v in inspect.signature(ActorPolicy.__init__).parameters.items()}
    for name, value in stated.items():
        parsed = None if value == "None" else value.strip("'\"") if value[0] in "'\"" else float(value)
        assert parsed == {**policy, **ours}[name], (name, value)
    differs = {name for name in ours if name in ppo and ours[name] != ppo[name] and name not in ("policy", "env")}
    assert differs <= set(stated), sorted(differs - set(stated))


def test_the_envpool_example_states_what_the_rows_give():
    """docs/envpool.md's example is gr2po/shipped (EnvPool, N = 4, nothing else set); its comment, the rows' Hopper mean."""
    page = (README.parent / "docs" / "envpool.md").read_text()
    values = _evals("mujoco-1m", "gr2po", "shipped@current", "Hopper-v5", REPORTED)
    shown = f"{_shown(statistics.mean(values))} +- {_shown(statistics.stdev(values))}"
    assert f"the benchmark's gr2po/shipped, {shown} on Hopper-v5 at 1M transitions" in page
    assert 'make_envpool_vec_env("Hopper-v5", n_envs=4, seed=0)' in page and 'GR2PO("MlpPolicy", env, verbose=1)' in page


def test_the_speed_and_thread_numbers_are_the_committed_measurements():
    """README's and docs/gr2po.md's throughput, thread and check-cost numbers: the JSON files the commands wrote."""
    import json

    results = README.parent / "benchmarks" / "results"
    readme = " ".join(README.read_text().split())
    page = " ".join((README.parent / "docs" / "gr2po.md").read_text().split())
    cheetah, hopper = (json.loads((results / f"throughput_{env}.json").read_text()) for env in ("halfcheetah", "hopper"))
    for measured in (cheetah, hopper):  # the settings both pages state
        settings = measured["settings"]
        assert (measured["command_args"]["n_envs"], settings["n_steps"], settings["batch_size"]) == (16, 256, 1024)
        assert (settings["n_epochs"], settings["net_arch"], measured["command_args"]["threads"]) == (5, [64, 64], 1)
    assert "(16 envs, T = 256, minibatches of 1,024, 5 epochs, a 64-64 actor, one thread)" in readme

    def ratio(value: float) -> str:
        return f"{value:.2f}×"

    assert f"HalfCheetah-v5 at {ratio(cheetah['gr2po_over_ppo'])} SB3 PPO's speed" in readme
    assert f"at {_shown_percent(cheetah['gr2po_over_raw'])} of the raw stepping rate" in readme
    assert f"{ratio(hopper['gr2po_over_ppo'])} ({_shown_percent(hopper['gr2po_over_raw'])} of raw)" in readme
    assert f"GR2PO trains at **{ratio(cheetah['gr2po_over_ppo'])}** SB3 PPO's transitions per second" in page
    assert f"and at **{_shown_percent(cheetah['gr2po_over_raw'])}** of the raw" in page
    assert f"(PPO: {_shown_percent(cheetah['ppo_over_raw'])})" in page
    slower = cheetah["fps_median"]["raw"] / hopper["fps_median"]["raw"]
    assert f"whose env is {slower:.1f}× slower to step" in page
    assert (
        f"the same settings give {ratio(hopper['gr2po_over_ppo'])} PPO and {_shown_percent(hopper['gr2po_over_raw'])} of raw"
        in page
    )
    assert f"(PPO: {_shown_percent(hopper['ppo_over_raw'])})" in page
    threads = json.loads((results / "torch_threads.json").read_text())["medians"]
    one, two = threads["1 thread (--threads 1, the default)"], threads["PyTorch's default (2 threads, --threads 0)"]
    assert f"{_shown(one)} transitions/s with one torch thread against {_shown(two)} with PyTorch's default" in page
    assert f"{one / two:.1f}× slower" in page
    checks = json.loads((results / "before_after_checks.json").read_text())
    rounds = [*checks["rounds"]["before"], *checks["rounds"]["after"]]
    after, before = checks["medians"]["after"], checks["medians"]["before"]
    assert f"{checks['after_over_before']:.3f}× the transitions/s ({_shown(after)} against {_shown(before)}, medians)" in page
    assert f"spread ({_shown(min(rounds))}–{_shown(max(rounds))})" in page
    cartpole = json.loads((results / "cartpole_learning.json").read_text())["eval_mean_return_per_seed"]["return"]
    assert f"GR2PO {', '.join(f'{value:.0f}' for value in cartpole.values())} at 20k transitions" in page


def test_the_ant_study_s_progress_is_the_committed_trials():
    """docs/zoo.md and hyperparams/gr2po.yml say how far Ant-v5's study at 1M has gone: its complete and pruned
    trials in the committed export (a failed or cut-off one is re-run, so it does not count)."""
    tuning = README.parent / "benchmarks" / "tuning"
    with open(tuning / "gr2po-Ant-v5-1000000-trials.csv") as file:
        done = sum(row["state"] in ("COMPLETE", "PRUNED") for row in csv.DictReader(file))
    with open(tuning / "studies.csv") as file:
        (study,) = (row for row in csv.DictReader(file) if row["study_name"] == "gr2po-Ant-v5-1000000")
    assert "--max-total-trials 40 " in study["user_attrs_command"]  # the study's 40
    zoo = " ".join((README.parent / "docs" / "zoo.md").read_text().split())
    yml = " ".join(line.lstrip("# ") for line in (README.parent / "hyperparams" / "gr2po.yml").read_text().splitlines())
    if (tuning / "Ant-v5-1000000-best.yml").exists():  # finished: no page may still call it paused
        assert "Ant-v5's study at 1M is paused" not in zoo and "gr2po-Ant-v5-1000000, paused" not in yml
        return
    assert f"Ant-v5's study at 1M is paused after {done} of its 40 trials" in zoo
    assert f"validated default (study paused at {done} of 40 trials)" in zoo
    assert f"its study at 1M is paused at {done} of 40 trials" in yml
    assert f"(gr2po-Ant-v5-1000000, paused at {done} of 40" in yml


def test_the_zoo_check_sentence_is_the_committed_check():
    """docs/zoo.md's sentence on the zoo check: how many entries on seed 3000 landed in their claim's 95 % prediction
    interval, Walker2d-v5's miss, and Ant-v5's check of its tuned entry beside the one of the entry before it."""
    import json

    from sb3_gr2po.benchmark.report import _VALIDATED, prediction_interval
    from zoo_plugins.experiment_manager import entry_comments

    zoo = " ".join((README.parent / "docs" / "zoo.md").read_text().split())
    check = json.loads((README.parent / "benchmarks" / "results" / "zoo_check.json").read_text())
    results = check["results"]
    within = {}
    for env, seeds in results.items():
        row = seeds["3000"]
        claim = _VALIDATED.match(row["entry_comment"])
        if claim is not None:
            low, high = prediction_interval(float(claim[2]), float(claim[3]), int(claim[5]) - int(claim[4]) + 1)
            within[env] = (low <= row["eval_return"] <= high, low, high)
    hits = sum(inside for inside, _, _ in within.values())
    words = {6: "six", 7: "seven"}
    assert f"On seed 3000 {words[hits]} of the {words[len(within)]} entries checked so far do" in zoo
    _, low, high = within["Walker2d-v5"]
    assert not within["Walker2d-v5"][0]
    walker = results["Walker2d-v5"]["3000"]["eval_return"]
    assert f"Walker2d-v5's does not ({walker:.0f} against {low:.0f} to {high:.0f}" in zoo
    ant = results["Ant-v5"]["3000"]
    assert ant["entry_comment"] == entry_comments()["Ant-v5"] and "gr2po/ant-1m-trial-32" in ant["entry_comment"]
    (previous,) = check["superseded"]["Ant-v5"]["3000"]
    assert "gr2po/default" in previous["entry_comment"]
    assert (
        f"Ant-v5's row is of its tuned entry ({_shown(ant['eval_return'])}); its previous entry, the default, gave"
        f" {_shown(previous['eval_return'])} on the same seed" in zoo
    )


def test_the_zoo_page_s_reported_seed_comparisons_are_the_rows():
    """docs/zoo.md's HalfCheetah-v5 and Ant-v5 sentences: the shipped trial's mean ± std on seeds 42-46 (mujoco-1m)
    against the default's there, and Welch's p between them."""
    from sb3_gr2po.benchmark.report import welch_p

    zoo = " ".join((README.parent / "docs" / "zoo.md").read_text().split())
    pairs = {}
    for env, trial in (("HalfCheetah-v5", "halfcheetah-1m-trial-35"), ("Ant-v5", "ant-1m-trial-32")):
        ours = _evals("mujoco-1m", "gr2po", f"{trial}@current", env, REPORTED)
        default = _evals("mujoco-1m", "gr2po", "default@current", env, REPORTED)
        shown = [f"{_shown(statistics.mean(v))} ± {_shown(statistics.stdev(v))}" for v in (ours, default)]
        pairs[env] = (*shown, _shown_p(welch_p(ours, default)))
    cheetah, default, _ = pairs["HalfCheetah-v5"]
    assert f"(HalfCheetah's, {cheetah}, is level with the default's {default} there" in zoo
    ant, default, p = pairs["Ant-v5"]
    assert f"(config `ant-1m-trial-32`): {ant} against the default's {default} there (Welch p = {p}): level" in zoo


def _and(items: list[str]) -> str:
    """A list as the page writes it: "a", "a and b", "a, b and c"."""
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def test_experiments_reads_mujoco_long_at_10m():
    """docs/experiments.md's 10M reading: what ships per task against the same runs' 1M and 3M evaluations and PPO's
    1M; Ant's episodes taken apart by benchmark.episode_terms (its untrained policy is the curves' step-0 one)."""
    import json
    import math

    import gymnasium as gym

    from sb3_gr2po.benchmark.configs import load_suites

    page = (README.parent / "docs" / "experiments.md").read_text()
    section = " ".join(page[page.index("## At 10M transitions") : page.index("## The paper's ablations at CPU")].split())
    rows = [r for r in _rows("mujoco-long") if (r["algo"], r["config"]) == ("gr2po", "shipped")]
    planned = sum(1 for run in load_suites()["mujoco-long"].runs() if run.algo == "gr2po")
    assert f"GR2PO has finished {len(rows)} of its {planned} runs" in section
    # PPO's finished runs while they are under way, each beside GR2PO's on its seed
    ppo = sorted(
        (r for r in _rows("mujoco-long") if (r["algo"], r["config"]) == ("ppo", "same-sampler")),
        key=lambda r: (README_TASKS.index(r["env"]), int(r["seed"])),
    )
    if len(ppo) < planned:
        pairs = [
            f"{r['env'].split('-')[0]} seed {r['seed']} {_shown(float(r['eval_return']))} against "
            f"{_shown(_evals('mujoco-long', 'gr2po', 'shipped', r['env'], (int(r['seed']),))[0])}"
            for r in ppo
        ]
        assert (
            "PPO's finished runs so far, each against GR2PO's on the same seed (a verdict waits for a task's three"
            f" seeds): {_and(pairs)}." in section
        )
    # PPO's HalfCheetah seed 43 "fell apart in its last 2M transitions", after its last resume at 6M
    run = {"env": "HalfCheetah-v5", "algo": "ppo", "config": "same-sampler", "seed": "43", "timesteps": "10000000"}
    fell = {int(p["timesteps"]): p for p in _curve(run, "mujoco-long")}
    (row,) = (r for r in ppo if (r["env"], r["seed"]) == ("HalfCheetah-v5", "43"))
    assert fell[8_000_000]["train_return"] > 3000 > 100 > fell[10_000_000]["train_return"]
    assert (
        f"training return was {_shown(fell[8_000_000]['train_return'])} at 8M and "
        f"{_shown(fell[10_000_000]['train_return'])} at 10M, its evaluations {_shown(fell[8_000_000]['eval_return'])} "
        f"and {_shown(fell[10_000_000]['eval_return'])} there ({_shown(float(row['eval_return']))} at the run's end"
    ) in section
    log = (README.parent / "benchmarks" / "in-flight" / "mujoco-long" / "HalfCheetah-v5__ppo__same-sampler__seed43__10000000"
           / "log.txt").read_text()  # fmt: skip
    resumes = re.findall(r"from its checkpoint at (\d+) transitions", log)
    assert round(int(resumes[-1]), -6) == 6_000_000 and "Its last resume from a checkpoint was at 6M" in section

    def seeds(env: str) -> tuple[int, ...]:
        return tuple(sorted(int(r["seed"]) for r in rows if r["env"] == env))

    def curve(env: str, seed: int) -> list[dict[str, float]]:
        row = {"env": env, "algo": "gr2po", "config": "shipped", "seed": str(seed), "timesteps": "10000000"}
        return _curve(row, "mujoco-long")

    def at(env: str, timesteps: int) -> float:
        return statistics.mean(
            next(p["eval_return"] for p in curve(env, seed) if p["timesteps"] == timesteps) for seed in seeds(env)
        )

    learners = ("Hopper-v5", "Walker2d-v5", "HalfCheetah-v5")
    finals = {env: _evals("mujoco-long", "gr2po", "shipped", env, seeds(env)) for env in (*learners, "Ant-v5")}
    tasks = [f"{env.split('-')[0]} {_shown(statistics.mean(finals[env]))} ± {_shown(statistics.stdev(finals[env]))}"
             for env in learners]  # fmt: skip
    assert all(seeds(env) == (42, 43, 44) for env in learners)
    assert f"The mean eval return ± sample std at 10M is {_and(tasks)}" in section
    early = {t: _and([_shown(at(env, t)) for env in learners]) for t in (1_000_000, 3_000_000)}
    assert f"the same runs' evaluations averaged {early[1_000_000]} at 1M and {early[3_000_000]} at 3M" in section
    ppo = {env: statistics.mean(_evals("mujoco-1m", "ppo", "same-sampler@current", env, REPORTED)) for env in README_TASKS}
    zoo = statistics.mean(_evals("mujoco-1m", "ppo", "zoo@current", "HalfCheetah-v5", (42, 43, 44)))
    mean = {env: statistics.mean(finals[env]) for env in learners}
    assert mean["Hopper-v5"] > ppo["Hopper-v5"] and mean["HalfCheetah-v5"] > ppo["HalfCheetah-v5"]
    assert mean["Walker2d-v5"] < ppo["Walker2d-v5"]  # "needs more than ten times PPO's transitions"
    hopper, cheetah, walker = (_shown_ratio(mean[env], ppo[env]) for env in ("Hopper-v5", "HalfCheetah-v5", "Walker2d-v5"))
    assert f"on Hopper ({_shown(ppo['Hopper-v5'])}: GR2PO's 10M is {hopper} it)" in section
    assert (
        f"HalfCheetah ({_shown(ppo['HalfCheetah-v5'])}: {cheetah}; RL Zoo's PPO has {_shown(zoo)} there at 1M, and GR2PO's"
        f" 10M is {_shown_ratio(mean['HalfCheetah-v5'], zoo)} of it), and not on Walker2d ({_shown(ppo['Walker2d-v5'])}:"
        f" {walker})" in section
    )
    walkers = _and([_shown(v) for v in _evals("mujoco-long", "gr2po", "shipped", "Walker2d-v5", (42, 43, 44))])
    later = [p["eval_return"] for p in curve("Walker2d-v5", 42) if p["timesteps"] >= 1_500_000]
    assert (
        f"Walker2d's seeds end at {walkers}, and seed 42's evaluations stay between {_shown(min(later))} and"
        f" {_shown(max(later))} from 1.5M on" in section
    )

    # Ant: below the untrained policy at every later evaluation; its episodes by term
    ant = seeds("Ant-v5")
    untrained = [curve("Ant-v5", seed)[0]["eval_return"] for seed in ant]
    assert all(p["eval_return"] < min(untrained) for seed in ant for p in curve("Ant-v5", seed)[1:])
    labels = _and([str(seed) for seed in ant])
    assert (
        f"The eval return at 10M is {_and([_shown(v) for v in finals['Ant-v5']])} (seeds {labels}), below the untrained"
        f" policy's {_and([_shown(v) for v in untrained])}; no evaluation after step 0 reaches it" in section
    )
    runs = json.loads((README.parent / "benchmarks" / "results" / "episode_terms.json").read_text())["runs"]
    names = [f"Ant-v5__gr2po__shipped__seed{seed}__10000000" for seed in ant]
    trained, initial = [runs[name]["mean"] for name in names], [runs[f"{name}@untrained"]["mean"] for name in names]
    assert all(runs[name]["timesteps"] == 10_002_432 and len(runs[name]["episodes"]) == 10 for name in names)
    assert all(m["length"] == 1000 and runs[f"{name}@untrained"]["episodes_terminated"] == 0
               for name, m in zip(names, initial, strict=True))  # fmt: skip
    # the untrained policy played here is the run's own: the same return as the curve's first evaluation
    assert all(abs(m["return"] - value) < 1e-3 for m, value in zip(initial, untrained, strict=True))

    def listed(means: list[dict], key: str, digits: int = 0, sign: int = 1) -> str:
        return _and([f"{sign * m[key]:,.{digits}f}".replace("-", "−") for m in means])

    assert (
        f"its return ({listed(initial, 'return', 1)}, the curves' step-0 evaluations to the decimal: the same policy on"
        " the same episodes) is its 1,000 of healthy reward less a contact cost of"
        f" {listed(initial, 'reward_contact', 1, -1)} and a control cost of {listed(initial, 'reward_ctrl', 2, -1)},"
        f" with a forward reward of {listed(initial, 'reward_forward', 1)} an episode (it barely moves)" in section
    )
    assert all(m["reward_survive"] == 1000 and abs(m["reward_forward"]) < 10 for m in initial)
    env = gym.make("Ant-v5")
    weight, joints = float(env.unwrapped._ctrl_cost_weight), int(env.action_space.shape[0])  # type: ignore[attr-defined, index]
    env.close()
    per_step = [-m["reward_ctrl"] / m["length"] for m in trained]
    rms = [math.sqrt(cost / (weight * joints)) for cost in per_step]  # weight · Σ a² = weight · joints · mean a²
    stds = {round(curve("Ant-v5", seed)[-1]["action_std"], 2) for seed in ant}
    assert len(stds) == 1 and all(round(curve("Ant-v5", seed)[0]["action_std"], 2) == 0.37 for seed in ant)
    terminated = _and([str(runs[name]["episodes_terminated"]) for name in names])
    assert (
        f"for a forward reward of {listed(trained, 'reward_forward')} an episode, but pay a control cost of"
        f" {listed(trained, 'reward_ctrl', 0, -1)} ({_and([f'{c:.2f}' for c in per_step])} a step over episodes of"
        f" {listed(trained, 'length')} steps on average; {terminated} of the 10 episodes end by termination, the torso"
        f" leaving its healthy height range), for returns of {listed(trained, 'return')} on these episodes; the control"
        f" cost is above the forward reward in every one of the {10 * len(names)}" in section
    )
    episodes = [e for name in names for e in runs[name]["episodes"]]
    assert all(e["terms"]["reward_forward"] < -e["terms"]["reward_ctrl"] for e in episodes)
    assert f"The control cost is {weight} Σ a² over the {joints} joints" in section
    others = ", ".join(f"{value:.2f} for seed {seed}" for seed, value in zip(ant[1:], rms[1:], strict=True))
    assert (
        f"so {per_step[0]:.2f} a step is a root-mean-square action of {rms[0]:.2f} ({others}), where the exploration"
        f" noise around it has fallen from an std of 0.37 to {stds.pop():.2f}" in section
    )
    ant_ppo = ppo["Ant-v5"]
    grpo = statistics.mean(_evals("mujoco-1m", "grpo", "shipped@current", "Ant-v5", REPORTED))
    assert ant_ppo < min(untrained) and abs(grpo - 1000) < 50
    assert f"below the standing policy too ({_shown(ant_ppo)}), and GRPO's {_shown(grpo)} there" in section


def test_experiments_counts_the_mujoco_1m_differences_that_stay_below_5_percent_under_holm():
    """experiments.md's "in `mujoco-1m`, 6 of the 14": the compare table's Welch p and Holm's p below 0.05."""
    page = (README.parent / "docs" / "benchmark.md").read_text()
    section = page[page.index("## Suite `mujoco-1m`") : page.index("## Suite `defaults-1m`")]
    table = section[section.index("| env | entry | eval return (runs) | against |") :].splitlines()[2:]
    rows = [line.split("|")[-3:-1] for line in itertools.takewhile(lambda line: line.startswith("|"), table)]

    def below(cell: str) -> bool:
        cell = cell.strip()
        return cell.startswith("<") or (cell != "–" and float(cell) < 0.05)

    welch, holm = sum(below(w) for w, _ in rows), sum(below(h) for _, h in rows)
    text = " ".join((README.parent / "docs" / "experiments.md").read_text().split())
    assert f"(in `mujoco-1m`, {holm} of the {welch}):" in text and holm < welch


def test_experiments_reads_ppo_s_first_ant_run_at_10m_from_its_row_and_curve():
    """experiments.md: PPO on the same sampler's Ant-v5 seed 42 at 10M against its untrained policy and GR2PO's seed 42."""
    rows = {(r["algo"], r["config"], r["env"], r["seed"]): r for r in _rows("mujoco-long")}
    ppo, ours = rows[("ppo", "same-sampler", "Ant-v5", "42")], rows[("gr2po", "shipped", "Ant-v5", "42")]
    untrained = _curve(ppo, "mujoco-long")[0]
    assert untrained["timesteps"] == 0
    final, start, gr2po = float(ppo["eval_return"]), untrained["eval_return"], float(ours["eval_return"])
    assert final < gr2po < start  # "below its own untrained policy's ... and below GR2PO's"
    text = " ".join((README.parent / "docs" / "experiments.md").read_text().split())
    assert (f"first finished Ant run (seed 42) ends at {_shown(final)}, below its own untrained policy's {_shown(start)} "
            f"and below GR2PO's {_shown(gr2po)} on that seed") in text  # fmt: skip
