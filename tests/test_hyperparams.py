"""The shipped gr2po.yml: covers the listed envs, and every entry builds a valid GR2PO."""

import re

import pytest
import yaml
from stable_baselines3.common.env_util import make_vec_env
from torch import nn

from sb3_gr2po import GR2PO
from zoo_plugins.experiment_manager import default_config_path, entry_comments

REQUIRED = [
    "Hopper-v5", "HalfCheetah-v5", "Walker2d-v5", "Ant-v5", "Humanoid-v5", "Swimmer-v5", "InvertedPendulum-v5",
    "InvertedDoublePendulum-v5", "Reacher-v5", "Pusher-v5", "Pendulum-v1", "CartPole-v1", "default",
]  # fmt: skip
ZOO_ONLY_KEYS = {"n_envs", "n_timesteps", "policy", "normalize", "env_wrapper", "vec_env_wrapper", "frame_stack", "envpool"}


def entries():
    with open(default_config_path()) as handle:
        return yaml.safe_load(handle)


def test_covers_the_listed_envs_and_is_shipped_from_the_package():
    assert set(REQUIRED) <= set(entries())
    assert default_config_path().name == "gr2po.yml"


@pytest.mark.parametrize("env_id", [e for e in REQUIRED if e != "default"])
def test_entry_builds_a_model(env_id):
    entry = dict(entries()[env_id])
    kwargs = {k: v for k, v in entry.items() if k not in ZOO_ONLY_KEYS}
    if "policy_kwargs" in kwargs:
        kwargs["policy_kwargs"] = eval(kwargs["policy_kwargs"], {"nn": nn, "dict": dict})
    assert entry["policy"] == "MlpPolicy" and entry["n_envs"] >= 2
    model = GR2PO(entry["policy"], make_vec_env(env_id, n_envs=entry["n_envs"]), **kwargs)
    assert model.n_envs == entry["n_envs"]


def test_the_atari_entry_builds_a_cnn_model_on_stacked_frames():
    """rl_zoo3 reads `atari` (not `default`) for an Atari id: without it, --env PongNoFrameskip-v4 was a KeyError."""
    import argparse
    from unittest import mock

    from stable_baselines3.common.vec_env import VecFrameStack, VecTransposeImage
    from test_spaces import TinyImageEnv

    from zoo_plugins.experiment_manager import GR2POExperimentManager

    entry = dict(entries()["atari"])
    zoo_manager = GR2POExperimentManager.__mro__[1]  # rl_zoo3's own: what it reads for an Atari id (ale-py is not needed)
    with mock.patch.object(zoo_manager, "is_atari", staticmethod(lambda env_id: True)):
        manager = GR2POExperimentManager(argparse.Namespace(), "gr2po", "PongNoFrameskip-v4", "/tmp/unused")
        hyperparams, _ = manager.read_hyperparameters()
        kwargs, env_wrapper, _, _ = manager._preprocess_hyperparams(hyperparams)  # its schedules and wrapper
    assert env_wrapper is not None and manager.frame_stack == entry["frame_stack"] == 4
    kwargs = {k: v for k, v in kwargs.items() if k not in ZOO_ONLY_KEYS}
    assert kwargs["learning_rate"](1.0) == 2.5e-4 and kwargs["clip_range"](0.5) == 0.05  # linear schedules
    frames = VecTransposeImage(VecFrameStack(make_vec_env(TinyImageEnv, n_envs=entry["n_envs"]), entry["frame_stack"]))
    model = GR2PO(entry["policy"], frames, **kwargs)
    assert model.observation_space.shape == (4, 36, 36) and type(model.policy.features_extractor).__name__ == "NatureCNN"
    assert entry["env_wrapper"] == ["stable_baselines3.common.atari_wrappers.AtariWrapper"]
    model.learn(entry["n_steps"] * entry["n_envs"])  # one rollout and its update
    assert model.num_timesteps == entry["n_steps"] * entry["n_envs"]


def test_entry_comments_are_the_lines_right_above_each_entry(tmp_path):
    yml = tmp_path / "gr2po.yml"
    yml.write_text("# file header\n\n# tuned at 1M\n#   NOT VALIDATED  \nHopper-v5:\n  n_envs: 4\n# about gamma, not Ant\n"
                   "  gamma: 0.99\nAnt-v5:\n  n_envs: 8\n\n# orphan\n\nWalker2d-v5:\n")  # fmt: skip
    assert entry_comments(yml) == {"Hopper-v5": "tuned at 1M NOT VALIDATED", "Ant-v5": "", "Walker2d-v5": ""}


def test_every_entry_says_whether_it_is_validated():
    assert set(entry_comments()) == set(entries())  # the parser sees every entry the zoo reads
    for env_id, text in entry_comments().items():
        assert text.startswith("validated at") or "NOT VALIDATED" in text, env_id


def test_validated_entries_are_the_benchmark_configuration_and_state_its_rows():
    """A validated entry is the benchmark configuration it names, at its budget, with the rows' mean +- std."""
    import csv
    import statistics
    from pathlib import Path

    from sb3_gr2po.benchmark.configs import config_hash, load_suites, observation_space, parse_policy_kwargs, resolve_config
    from sb3_gr2po.common.normalization import policy_adds_normalizer

    root = Path(__file__).resolve().parents[1]
    validated = {env: text for env, text in entry_comments().items() if text.startswith("validated at")}
    shipped = {"Hopper-v5", "Walker2d-v5", "HalfCheetah-v5", "Ant-v5", "CartPole-v1", "InvertedPendulum-v5", "Pendulum-v1"}
    assert shipped <= set(validated)
    for env_id, text in validated.items():
        claim = re.match(r"validated at (\d+)([kM]) transitions: eval (-?\d+) \+- (\d+) \(mean \+- sample std over seeds "
                         r"42-46\) as the benchmark's (\w+)/([\w-]+) \((\S+):", text)  # fmt: skip
        assert claim is not None, (env_id, text)
        number, unit, mean, std, algo, config, suite = claim.groups()
        assert int(number) * {"k": 1_000, "M": 1_000_000}[unit] == load_suites()[suite].budget_of(env_id), env_id
        entry = entries()[env_id]
        resolved = resolve_config(algo, config, env_id)
        # no wrapper or other zoo-only setting the benchmark did not have
        assert set(entry) - set(resolved["hyperparams"]) <= ZOO_ONLY_KEYS - {"env_wrapper", "vec_env_wrapper", "frame_stack"}
        assert entry["policy"] == resolved["policy"]
        assert entry["n_timesteps"] == load_suites()[suite].budget_of(env_id)
        assert bool(entry.get("envpool")) == (resolved["sampler"] == "envpool") and entry["n_envs"] == resolved["n_envs"]
        normalize = eval(entry["normalize"]) if isinstance(entry.get("normalize"), str) else entry.get("normalize")
        assert normalize == resolved["normalize"], env_id
        for key, value in entry.items():  # what the entry sets is what the benchmark ran
            if key not in ZOO_ONLY_KEYS:
                expected = resolved["hyperparams"][key]
                if key == "policy_kwargs":
                    value, expected = parse_policy_kwargs(value), parse_policy_kwargs(expected)
                assert value == expected, (env_id, key)
        for key, value in resolved["hyperparams"].items():  # and nothing the benchmark set is missing
            if key == "normalize_observations":  # what the zoo's run decides, under the entry's own VecNormalize
                decided = policy_adds_normalizer(
                    entry.get(key, "auto"),
                    observation_space(env_id),
                    parse_policy_kwargs(entry.get("policy_kwargs")),
                    env_normalizes=normalize is not None and bool(normalize.get("norm_obs", True)),
                )
                assert decided == value, (env_id, key)
                continue
            assert key in entry or value == resolve_config(algo, "constructor-defaults", env_id)["hyperparams"][key], key
        with open(root / "benchmarks" / "results" / f"{suite}.csv") as handle:
            shipped = config_hash(resolved)
            returns = [float(row["eval_return"]) for row in csv.DictReader(handle)
                       if (row["env"], row["algo"], row["config"], row["config_hash"]) == (env_id, algo, config, shipped)
                       and 42 <= int(row["seed"]) <= 46]  # fmt: skip
        assert len(returns) == 5, env_id
        assert (mean, std) == (f"{statistics.mean(returns):.0f}", f"{statistics.stdev(returns):.0f}"), env_id


def test_validated_comments_further_numbers_are_the_rows():
    """Beyond the first line's mean +- std: each validated comment's fresh-seed values, its comparisons with the
    default, PPO and RL Zoo, their Welch p and Walker2d's zoo check are the committed rows (as the yml prints them)."""
    import json
    import statistics

    from test_docs import README, _evals, _study, _welch

    from sb3_gr2po.benchmark.report import _p, prediction_interval

    fresh, reported = (2000, 2001, 2002), (42, 43, 44, 45, 46)
    comments = entry_comments()

    def values(suite: str, algo: str, config: str, env: str, seeds: tuple[int, ...]) -> list[float]:
        return _evals(suite, algo, config, env, seeds)

    def listed(xs: list[float]) -> str:
        return ", ".join(f"{x:.0f}" for x in xs)

    def mean_std(xs: list[float]) -> str:
        return f"{statistics.mean(xs):.0f} +- {statistics.stdev(xs):.0f}"

    for env, trial in (("Hopper-v5", "hopper-1m-trial-38"), ("HalfCheetah-v5", "halfcheetah-1m-trial-35"),
                       ("Ant-v5", "ant-1m-trial-32")):  # fmt: skip
        text, default = comments[env], values("validation-1m", "gr2po", "default", env, fresh)
        there = f"{statistics.mean(default):.0f}" if env == "Hopper-v5" else listed(default)
        assert (
            f"(validation-1m: {listed(values('validation-1m', 'gr2po', trial, env, fresh))}; the default there {there})"
            in text
        )
        if env == "Hopper-v5":
            continue
        shipped, base = (values("mujoco-1m", "gr2po", f"{c}@current", env, reported) for c in (trial, "default"))
        assert f"the default there {mean_std(base)} (level: Welch p = {_p(_welch(shipped, base))})" in text, env
        assert _welch(shipped, base) >= 0.05, env  # "level"
        ppo, zoo = (
            values("mujoco-1m", "ppo", "same-sampler", env, reported),
            values("mujoco-1m", "ppo", "zoo", env, (42, 43, 44)),
        )
        assert f"PPO on the same sampler {mean_std(ppo)}, RL Zoo's PPO {mean_std(zoo)}" in text, env
    # Walker2d: the study's five best on the fresh seeds against the setting that ships, and the zoo check
    text = comments["Walker2d-v5"]
    trials = [t["number"] for t in _study("Walker2d-v5")[2]]  # the study's five best complete trials
    means = sorted((statistics.mean(values("validation-1m", "gr2po", f"walker2d-1m-trial-{n}", "Walker2d-v5", fresh))
                    for n in trials), reverse=True)  # fmt: skip
    default = values("validation-1m", "gr2po", "default", "Walker2d-v5", fresh)
    shown = ", ".join(f"{m:.0f}" for m in means[:-1]) + f" and {means[-1]:.0f}"
    assert (
        f"its five best trials give means of {shown}, this setting {statistics.mean(default):.0f} ({listed(default)})" in text
    )
    assert max(means) < statistics.mean(default)  # "found nothing better"
    check = json.loads((README.parent / "benchmarks" / "results" / "zoo_check.json").read_text())["results"]["Walker2d-v5"]
    zoo = check["3000"]["eval_return"]
    claim = re.match(r"validated at 1M transitions: eval (\d+) \+- (\d+) ", text)  # the first line, as zoo.md reads it
    assert claim is not None
    low, high = prediction_interval(float(claim[1]), float(claim[2]), len(reported))
    assert not low <= zoo <= high
    assert f"fresh seed 3000 (benchmarks/zoo_check.py): {zoo:.0f}, outside the 95 % prediction interval of the first line" \
        f" ({low:.0f} to {high:.0f})" in text  # fmt: skip
    # the small tasks
    text = comments["Pendulum-v1"]
    zoo_ppo = values("small-tasks", "ppo", "zoo", "Pendulum-v1", reported)
    raw = values("small-tasks", "gr2po", "constructor-raw-obs", "Pendulum-v1", reported)
    assert f"RL Zoo's PPO there {mean_std(zoo_ppo)}, the constructor's defaults with raw observations" in text
    assert f"(constructor-raw-obs) {mean_std(raw)}" in text
    assert (
        f"(validation-small: {listed(values('validation-small', 'gr2po', 'pendulum-200k-trial-37', 'Pendulum-v1', fresh))})"
        in text
    )
    text = comments["CartPole-v1"]
    trial = values("validation-small", "gr2po", "cartpole-50k-trial-26", "CartPole-v1", fresh)
    raw = values("validation-small", "gr2po", "constructor-raw-obs", "CartPole-v1", fresh)
    assert set(trial) == {500.0} and f"(validation-small: 500 on each; its setting, raw observations, {listed(raw)})" in text
