"""
Training throughput of GR2PO vs SB3's PPO vs the raw stepping rate of the same VecEnv.

All three run in one process on identical settings (env, n_envs, n_steps, batch_size, n_epochs,
actor net, ``target_kl=None``), alternating round by round so machine noise hits them alike;
the ratios of the per-round medians are what to compare, not the absolute numbers.

    python -m sb3_gr2po.benchmark.throughput --env HalfCheetah-v5 --n-envs 16 --rounds 5 \
        --out benchmarks/results/throughput.json
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
import warnings
from typing import Any

import numpy as np
import stable_baselines3
import torch as th
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecEnv

import sb3_gr2po
from sb3_gr2po import GR2PO


def raw_stepping_fps(env: VecEnv, n_steps: int, rng: np.random.Generator) -> float:
    """Transitions per second of ``env.step`` with uniform random actions (batched, not per env)."""
    low, high = env.action_space.low, env.action_space.high  # type: ignore[attr-defined]
    shape = (env.num_envs, *env.action_space.shape)  # type: ignore[misc]
    env.reset()
    start = time.perf_counter()
    for _ in range(n_steps):
        env.step(rng.uniform(low, high, size=shape).astype(np.float32))
    return n_steps * env.num_envs / (time.perf_counter() - start)


def training_fps(model: Any, timesteps: int) -> float:
    """Transitions per second of ``learn`` (rollouts and updates), continuing the model's count."""
    start = time.perf_counter()
    model.learn(timesteps, reset_num_timesteps=False)
    return timesteps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="HalfCheetah-v5")
    parser.add_argument("--n-envs", type=int, default=16)
    parser.add_argument("--n-steps", type=int, default=256)
    parser.add_argument("--batch-size", type=int, default=1024)
    parser.add_argument("--n-epochs", type=int, default=5)
    parser.add_argument("--rollouts", type=int, default=2, help="rollouts (+ updates) per timed round")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--threads", type=int, default=1, help="torch.set_num_threads for both algorithms")
    parser.add_argument("--out", default=None, help="write the per-round results as JSON here")
    args = parser.parse_args()
    warnings.filterwarnings("ignore")
    th.set_num_threads(args.threads)

    settings = dict(
        n_steps=args.n_steps,
        batch_size=args.batch_size,
        n_epochs=args.n_epochs,
        target_kl=None,
        policy_kwargs=dict(net_arch=[64, 64]),
        device="cpu",
        seed=0,
    )
    envs = {name: make_vec_env(args.env, n_envs=args.n_envs, seed=0) for name in ("raw", "gr2po", "ppo")}
    # the same network as PPO's (no observation normaliser of GR2PO's own): only the algorithms differ
    gr2po = GR2PO("MlpPolicy", envs["gr2po"], normalize_observations=False, **settings)
    models = {"gr2po": gr2po, "ppo": PPO("MlpPolicy", envs["ppo"], **settings)}
    timesteps = args.rollouts * args.n_steps * args.n_envs
    for model in models.values():  # warm-up: first reset, allocator, lazy imports
        model.learn(args.n_steps * args.n_envs)
    rng = np.random.default_rng(0)

    rounds: dict[str, list[float]] = {"raw": [], "gr2po": [], "ppo": []}
    for _ in range(args.rounds):
        rounds["raw"].append(raw_stepping_fps(envs["raw"], args.rollouts * args.n_steps, rng))
        rounds["gr2po"].append(training_fps(models["gr2po"], timesteps))
        rounds["ppo"].append(training_fps(models["ppo"], timesteps))

    median = {name: statistics.median(values) for name, values in rounds.items()}
    result = {
        "command_args": vars(args),
        "settings": {k: v for k, v in settings.items() if k != "policy_kwargs"} | {"net_arch": [64, 64]},
        "versions": {
            "sb3_gr2po": sb3_gr2po.__version__,
            "stable_baselines3": stable_baselines3.__version__,
            "torch": th.__version__,
            "python": platform.python_version(),
        },
        "machine": {"processor": platform.processor() or platform.machine(), "cpu_count": __import__("os").cpu_count()},
        "fps_per_round": rounds,
        "fps_median": median,
        "gr2po_over_ppo": median["gr2po"] / median["ppo"],
        "gr2po_over_raw": median["gr2po"] / median["raw"],
        "ppo_over_raw": median["ppo"] / median["raw"],
    }
    print(f"{args.env}, n_envs={args.n_envs}, n_steps={args.n_steps}, batch={args.batch_size}, epochs={args.n_epochs}")
    for name in rounds:
        print(f"  {name:>6}: median {median[name]:8.0f} transitions/s  rounds {[round(v) for v in rounds[name]]}")
    print(
        f"  GR2PO / PPO = {result['gr2po_over_ppo']:.2f}x   GR2PO / raw = {result['gr2po_over_raw']:.0%}   "
        f"PPO / raw = {result['ppo_over_raw']:.0%}"
    )
    if args.out:
        with open(args.out, "w") as handle:
            json.dump(result, handle, indent=2)


if __name__ == "__main__":
    main()
