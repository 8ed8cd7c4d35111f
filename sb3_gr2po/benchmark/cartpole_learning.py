"""
The measurement behind tests/test_learning.py's thresholds: GR2PO vs the paper's GRPO baseline
(immediate-reward advantages) on CartPole-v1, 20,480 transitions, 16 envs, n_steps 64, batch 256,
other defaults; deterministic evaluation over 10 episodes on a separate env (seed 1000 + seed).

    python -m sb3_gr2po.benchmark.cartpole_learning --out benchmarks/results/cartpole_learning.json
"""

import argparse
import json
import platform
import warnings

import stable_baselines3
import torch as th
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

import sb3_gr2po
from sb3_gr2po import GR2PO


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--budget", type=int, default=20_480)
    parser.add_argument("--out", default="benchmarks/results/cartpole_learning.json")
    args = parser.parse_args()
    warnings.filterwarnings("ignore")
    th.set_num_threads(1)
    results: dict[str, dict[int, float]] = {}
    for estimator in ("return", "reward"):
        for seed in map(int, args.seeds.split(",")):
            env = make_vec_env("CartPole-v1", n_envs=16, seed=seed)
            model = GR2PO("MlpPolicy", env, n_steps=64, batch_size=256, advantage_estimator=estimator, seed=seed)
            model.learn(args.budget)
            eval_env = make_vec_env("CartPole-v1", n_envs=1, seed=1000 + seed)
            mean, _ = evaluate_policy(model, eval_env, n_eval_episodes=10)  # type: ignore[misc]
            results.setdefault(estimator, {})[seed] = float(mean)  # type: ignore[arg-type]
            print(f"advantage_estimator={estimator} seed={seed}: {mean:.1f}", flush=True)
    record = {
        "command_args": vars(args),
        "eval_mean_return_per_seed": results,
        "versions": {
            "sb3_gr2po": sb3_gr2po.__version__,
            "stable_baselines3": stable_baselines3.__version__,
            "torch": th.__version__,
            "python": platform.python_version(),
        },
    }
    with open(args.out, "w") as handle:
        json.dump(record, handle, indent=2)


if __name__ == "__main__":
    main()
