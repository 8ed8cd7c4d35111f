"""
Train GR2PO from the command line on an embedded default (CartPole-v1, 50k transitions):

    python -m sb3_gr2po
    python -m sb3_gr2po --env Pendulum-v1 --timesteps 200000 --n-envs 32 --save pendulum.zip

For tuned hyperparameters, logging folders and Optuna use RL Zoo (``docs/``).
"""

from __future__ import annotations

import argparse

from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_gr2po import GR2PO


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
    parser.add_argument("--save", default=None, help="write the trained model here (.zip)")
    parser.add_argument("--verbose", type=int, default=1)
    args = parser.parse_args(argv)

    model = GR2PO(
        "MlpPolicy",
        make_vec_env(args.env, n_envs=args.n_envs, seed=args.seed),
        n_steps=args.n_steps,
        batch_size=args.batch_size,
        seed=args.seed,
        verbose=args.verbose,
    )
    model.learn(args.timesteps)
    eval_env = make_vec_env(args.env, n_envs=1, seed=args.seed + 10_000)
    mean, std = evaluate_policy(model, eval_env, n_eval_episodes=args.eval_episodes)
    print(f"{args.env}: deterministic evaluation over {args.eval_episodes} episodes: {mean:.1f} +/- {std:.1f}")
    if args.save:
        model.save(args.save)
        print(f"saved to {args.save}")


if __name__ == "__main__":
    main()
