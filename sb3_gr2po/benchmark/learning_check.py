"""
The measurement behind tests/test_learning.py: GR2PO against the paper's GRPO baseline (the same with
immediate-reward advantages) on a small task, each seed evaluated deterministically over 10 episodes on
a separate env (seed 1000 + seed). The test runs :func:`train_and_evaluate` with the settings below and
thresholds drawn from this command's committed output.

    python -m sb3_gr2po.benchmark.learning_check --task pendulum --seeds 0,1,2,3,4 \
        --out benchmarks/results/pendulum_learning.json
    python -m sb3_gr2po.benchmark.learning_check --task cartpole --seeds 0,1,2 --out benchmarks/results/cartpole_learning.json

``pendulum`` (Pendulum-v1) is the learning evidence: its reward is shaped (``-(θ² + 0.1 θ̇² + 0.001 u²)``),
so the GRPO baseline's per-index z-score of immediate rewards is not degenerate, but swinging up means
first moving away from the top, which only the return sees. ``cartpole`` is kept to reproduce the
earlier numbers; it is no evidence of GR2PO against GRPO: every CartPole reward is 1, so GRPO's
advantages are exactly 0 and it cannot learn at all.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
import warnings
from typing import Any

import stable_baselines3
import torch as th
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

import sb3_gr2po
from sb3_gr2po import GR2PO

#: The constructor's settings when the committed measurements ran, pinned so that the check measures the method and
#: keeps its thresholds whatever the constructor's defaults become.
UPDATE: dict[str, Any] = {
    "n_epochs": 10,
    "clip_range": 0.2,
    "advantage_clip": 3.0,
    "normalize_eps": 1e-8,
    "ent_coef": 0.0,
    "target_kl": None,
    "max_grad_norm": 0.5,
    "group_by": "rollout_index",
    "return_lookahead": 0,
    "state_baseline": False,
    "gae_lambda": 0.95,
    "use_sde": False,
}
#: task -> (env id, transitions, GR2PO keyword arguments besides the estimator); 16 envs. Raw observations
#: (``normalize_observations=False``), as the committed measurements ran before the option existed. Pendulum's initial
#: std is 0.37 of its torque's half-range of 2 (``log_std_init = ln 2 - 1``, the constructor's ``None`` then).
TASKS: dict[str, tuple[str, int, dict[str, Any]]] = {
    "pendulum": (
        "Pendulum-v1",
        300_000,
        {
            "n_steps": 128,
            "batch_size": 512,
            "learning_rate": 1e-3,
            "gamma": 0.95,
            "normalize_observations": False,
            "policy_kwargs": {"net_arch": [64, 64], "log_std_init": math.log(2) - 1},
            **UPDATE,
        },
    ),
    "cartpole": (
        "CartPole-v1",
        20_480,
        {
            "n_steps": 64,
            "batch_size": 256,
            "learning_rate": 3e-4,
            "gamma": 0.99,
            "normalize_observations": False,
            "policy_kwargs": {"net_arch": [64, 64]},
            **UPDATE,
        },
    ),
}


def train_and_evaluate(task: str, seed: int, advantage_estimator: str = "return") -> float:
    """
    :param task: a key of :data:`TASKS`
    :param seed: seed of the model and the training envs (the evaluation env gets 1000 + seed)
    :param advantage_estimator: ``"return"`` (GR2PO) or ``"reward"`` (GRPO)
    :return: the mean deterministic evaluation return over 10 episodes
    """
    env_id, budget, settings = TASKS[task]
    env = make_vec_env(env_id, n_envs=16, seed=seed)
    model = GR2PO("MlpPolicy", env, advantage_estimator=advantage_estimator, seed=seed, **settings)  # type: ignore[arg-type]
    model.learn(budget)
    mean, _ = evaluate_policy(model, make_vec_env(env_id, n_envs=1, seed=1000 + seed), n_eval_episodes=10)
    return float(mean)  # type: ignore[arg-type]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", choices=sorted(TASKS), default="pendulum")
    parser.add_argument("--seeds", default="0,1,2,3,4")
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    warnings.filterwarnings("ignore")
    th.set_num_threads(1)
    results: dict[str, dict[int, float]] = {}
    seconds: dict[str, dict[int, float]] = {}
    for seed in map(int, args.seeds.split(",")):
        for estimator in ("return", "reward"):
            start = time.perf_counter()
            results.setdefault(estimator, {})[seed] = round(train_and_evaluate(args.task, seed, estimator), 1)
            seconds.setdefault(estimator, {})[seed] = round(time.perf_counter() - start, 1)
            print(f"{args.task} advantage_estimator={estimator} seed={seed}: {results[estimator][seed]}", flush=True)
    env_id, budget, settings = TASKS[args.task]
    record = {
        "command_args": vars(args),
        "env": env_id,
        "budget": budget,
        "settings": {"n_envs": 16, **settings},
        "eval_mean_return_per_seed": results,
        "wall_s_per_seed": seconds,
        "machine": f"{platform.machine()}, one torch thread",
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
