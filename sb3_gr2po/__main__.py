"""
Train GR2PO from the command line on an embedded default (CartPole-v1, 50k transitions):

    python -m sb3_gr2po
    python -m sb3_gr2po --seed 1 --save cartpole.zip

A progress bar while it trains, then a short summary; ``--verbose`` prints SB3's logger tables.
The command line's N, T and minibatch are chosen for CartPole, not for every task. For tuned hyperparameters,
logging folders and Optuna use RL Zoo (``docs/zoo.md``): ``python -m rl_zoo3.train --algo gr2po --env Pendulum-v1``
runs its validated entry.
"""

from __future__ import annotations

import argparse
import time

import torch as th
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_gr2po import GR2PO
from sb3_gr2po.common.mujoco_warnings import route_mujoco_warnings


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_gr2po", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--env", default="CartPole-v1", help="gymnasium env id")
    parser.add_argument("--timesteps", type=int, default=50_000, help="transitions, all envs counted")
    parser.add_argument("--n-envs", type=int, default=16, help="group size N")
    parser.add_argument("--n-steps", type=int, default=64, help="rollout length T")
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--save", default=None, help="write the trained model here (default: gr2po_<env>.zip)")
    parser.add_argument("--verbose", action="store_true", help="print SB3's logger tables instead of a progress bar")
    parser.add_argument(
        "--threads",
        type=int,
        default=1,
        help="torch threads (default: 1; 0 keeps PyTorch's default, one per core). A 64x64 actor gains "
        "nothing from more, and loses much when another job shares the cores: sb3_gr2po/benchmark/torch_threads.py",
    )
    args = parser.parse_args(argv)
    if args.threads > 0:
        th.set_num_threads(args.threads)
    route_mujoco_warnings()  # no MUJOCO_LOG.TXT in the working folder

    model = GR2PO(
        "MlpPolicy",
        make_vec_env(args.env, n_envs=args.n_envs, seed=args.seed),
        n_steps=args.n_steps,
        batch_size=args.batch_size,
        seed=args.seed,
        verbose=1 if args.verbose else 0,
    )
    start = time.perf_counter()
    model.learn(args.timesteps, progress_bar=not args.verbose)
    seconds = time.perf_counter() - start
    eval_env = make_vec_env(args.env, n_envs=1, seed=args.seed + 10_000)
    mean, std = evaluate_policy(model, eval_env, n_eval_episodes=args.eval_episodes)
    path = args.save or f"gr2po_{args.env.replace('/', '_')}.zip"
    model.save(path)
    print(
        f"{args.env}: {model.num_timesteps:,} transitions in {seconds:.1f} s ({model.num_timesteps / seconds:,.0f}/s)\n"
        f"deterministic evaluation over {args.eval_episodes} episodes: {mean:.1f} ± {std:.1f}\n"
        f"model saved to {path}\n"
        f"next: RL Zoo's tuned entries, python -m rl_zoo3.train --algo gr2po --env {args.env} (docs/zoo.md)"
    )


if __name__ == "__main__":
    main()
