"""The shipped gr2po.yml: covers the listed envs, and every entry builds a valid GR2PO."""

import pytest
import yaml
from stable_baselines3.common.env_util import make_vec_env
from torch import nn

from sb3_gr2po import GR2PO
from zoo_plugins.experiment_manager import default_config_path

REQUIRED = [
    "Hopper-v5", "HalfCheetah-v5", "Walker2d-v5", "Ant-v5", "Humanoid-v5", "Swimmer-v5", "InvertedPendulum-v5",
    "InvertedDoublePendulum-v5", "Reacher-v5", "Pusher-v5", "Pendulum-v1", "CartPole-v1", "default",
]  # fmt: skip
ZOO_ONLY_KEYS = {"n_envs", "n_timesteps", "policy", "normalize", "env_wrapper", "vec_env_wrapper", "frame_stack"}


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
