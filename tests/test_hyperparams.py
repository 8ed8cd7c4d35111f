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
