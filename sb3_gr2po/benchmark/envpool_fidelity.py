"""
EnvPool's v5 tasks vs gymnasium's: observation/action spaces and the mean random-policy episode
return (uniform actions, 8 envs each, seed 0), with standard errors.

    python -m sb3_gr2po.benchmark.envpool_fidelity --out benchmarks/results/envpool_fidelity.json
"""

import argparse
import json
import warnings

import gymnasium as gym
import numpy as np
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecEnv

from sb3_gr2po.common.envpool_vec_env import make_envpool_vec_env

TASKS = {"Hopper-v5": 200, "Walker2d-v5": 200, "InvertedPendulum-v5": 200, "Reacher-v5": 200,
         "Ant-v5": 200, "HalfCheetah-v5": 20, "Swimmer-v5": 20}  # fmt: skip


def random_policy_returns(venv: VecEnv, n_episodes: int, seed: int) -> np.ndarray:
    """Episode returns (from VecMonitor/Monitor infos) of uniform random actions."""
    rng = np.random.default_rng(seed)
    venv.reset()
    returns: list[float] = []
    low, high = venv.action_space.low, venv.action_space.high  # type: ignore[attr-defined]
    shape = (venv.num_envs, *venv.action_space.shape)  # type: ignore[misc]
    while len(returns) < n_episodes:
        _, _, _, infos = venv.step(rng.uniform(low, high, shape).astype(np.float32))
        returns += [info["episode"]["r"] for info in infos if "episode" in info]
    return np.array(returns[:n_episodes])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="benchmarks/results/envpool_fidelity.json")
    args = parser.parse_args()
    warnings.filterwarnings("ignore")
    results = {}
    for env_id, episodes in TASKS.items():
        pool, reference = make_envpool_vec_env(env_id, 8, seed=0), make_vec_env(env_id, 8, seed=0)
        a, b = random_policy_returns(pool, episodes, 0), random_policy_returns(reference, episodes, 0)
        results[env_id] = {
            "episodes": episodes,
            "same_observation_shape": pool.observation_space.shape == gym.make(env_id).observation_space.shape,
            "same_action_space": pool.action_space == gym.make(env_id).action_space,
            "envpool_mean": float(a.mean()), "envpool_sem": float(a.std(ddof=1) / np.sqrt(len(a))),
            "gymnasium_mean": float(b.mean()), "gymnasium_sem": float(b.std(ddof=1) / np.sqrt(len(b))),
        }  # fmt: skip
        r = results[env_id]
        print(f"{env_id}: EnvPool {r['envpool_mean']:.1f} ± {r['envpool_sem']:.1f}, "
              f"gymnasium {r['gymnasium_mean']:.1f} ± {r['gymnasium_sem']:.1f}", flush=True)  # fmt: skip
    with open(args.out, "w") as handle:
        json.dump(results, handle, indent=2)


if __name__ == "__main__":
    main()
