"""
What an untrained policy's exploration noise costs per step (issue 9's diagnosis of Ant-v5).

An untrained SB3 Gaussian policy acts with mean ≈ 0 and standard deviation ``exp(log_std_init)``;
the rollout clips its actions to the action space, so the env sees ``clip(N(0, σ²), low, high)``.
This steps each task's gymnasium env with exactly those actions and averages the reward terms that
the env reports in ``info`` (``reward_ctrl``, ``reward_survive``, ...), per step, over whole
episodes, for each σ: whether the control cost of the initial noise outweighs the reward for staying
alive, i.e. whether the Monte-Carlo return of an untrained policy says that a shorter episode is
better. It also states the closed form of the control cost, ``w · Σ_j b_j² E[clip(σZ / b_j, -1, 1)²]``
over the joints' symmetric bounds ``[-b_j, b_j]`` (``w · d · E[clip(σZ, -1, 1)²]`` on ``[-1, 1]``; ``w`` the
env's ``ctrl_cost_weight``), which the measurement must match.

    python -m sb3_gr2po.benchmark.action_cost --envs Hopper-v5,Walker2d-v5,HalfCheetah-v5,Ant-v5 \\
        --log-std 0,-0.5,-1 --steps 20000 --seed 1000 --out benchmarks/results/action_cost.json
"""

from __future__ import annotations

import argparse
import json
import math
import time
from typing import Any

import gymnasium as gym
import numpy as np

from sb3_gr2po.benchmark.episode_terms import add_reward_terms
from sb3_gr2po.benchmark.training import git_sha, machine, versions


def expected_clipped_square(std: float) -> float:
    """``E[clip(σZ, -1, 1)²]`` for ``Z ~ N(0, 1)``: ``σ²(P(|Z|<c) - 2cφ(c)) + P(|Z|>c)`` with ``c = 1/σ``."""
    c = 1.0 / std
    inside = math.erf(c / math.sqrt(2.0))  # P(|Z| < c)
    density = math.exp(-0.5 * c * c) / math.sqrt(2.0 * math.pi)
    return std * std * (inside - 2.0 * c * density) + (1.0 - inside)


def measure(env_id: str, std: float, steps: int, seed: int) -> dict[str, Any]:
    """
    :param env_id: a gymnasium MuJoCo task
    :param std: the actions' standard deviation (mean 0), before clipping to the action space
    :param steps: at least this many steps, then to the end of the episode in progress
    :param seed: the env's and the noise's seed
    :return: per-step means of every ``reward_*`` term in ``info``, episode count and mean length
    """
    env = gym.make(env_id)
    space = env.action_space
    assert isinstance(space, gym.spaces.Box)
    bounds = [float(b) for b in space.high.reshape(-1)]
    if not np.array_equal(space.low, -space.high):
        raise ValueError(f"{env_id}: the closed form assumes symmetric action bounds, got {space}")
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    sums: dict[str, float] = {}
    lengths: list[int] = []
    length = total = 0
    while True:
        action = np.clip(rng.normal(0.0, std, size=space.shape), space.low, space.high)
        _, _, terminated, truncated, info = env.step(action)
        add_reward_terms(sums, info)
        length += 1
        total += 1
        if terminated or truncated:
            lengths.append(length)
            length = 0
            if total >= steps:
                break
            env.reset()
    env.close()
    unwrapped: Any = env.unwrapped
    weight = float(unwrapped._ctrl_cost_weight)
    return {
        "std": std,
        "steps": total,
        "episodes": len(lengths),
        "mean_episode_length": float(np.mean(lengths)),
        "per_step": {key: value / total for key, value in sorted(sums.items())},
        "ctrl_cost_weight": weight,
        "ctrl_cost_closed_form": weight * sum(b * b * expected_clipped_square(std / b) for b in bounds),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--envs", default="Hopper-v5,Walker2d-v5,HalfCheetah-v5,Ant-v5")
    parser.add_argument("--log-std", default="0,-0.5,-1", help="comma-separated log_std_init values")
    parser.add_argument("--steps", type=int, default=20_000, help="steps per (env, std), whole episodes")
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--out", default=None, help="JSON file to write (default: print only)")
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error(f"--steps must be >= 1, got {args.steps}")
    started = time.time()
    results: dict[str, list[dict[str, Any]]] = {}
    for env_id in args.envs.split(","):
        results[env_id] = []
        for log_std in (float(value) for value in args.log_std.split(",")):
            row = {"log_std_init": log_std, **measure(env_id, math.exp(log_std), args.steps, args.seed)}
            results[env_id].append(row)
            terms = ", ".join(f"{key[7:]} {value:+.3f}" for key, value in row["per_step"].items())
            print(
                f"{env_id} log_std {log_std:+.1f} (std {row['std']:.2f}): {terms} a step; "
                f"episodes of {row['mean_episode_length']:.0f} steps",
                flush=True,
            )
    if args.out:
        document = {
            "command": "python -m sb3_gr2po.benchmark.action_cost "
            f"--envs {args.envs} --log-std {args.log_std} --steps {args.steps} --seed {args.seed} --out {args.out}",
            "wall_s": round(time.time() - started, 1),
            "git_sha": git_sha(),
            "versions": versions(),
            "machine": machine(1),
            "results": results,
        }
        with open(args.out, "w") as file:
            json.dump(document, file, indent=2)
            file.write("\n")


if __name__ == "__main__":
    main()
