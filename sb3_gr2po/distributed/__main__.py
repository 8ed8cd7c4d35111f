"""
Train one GR2PO group spread over the ranks of a torchrun job; rank 0 logs, checkpoints and saves.

    torchrun --nproc-per-node 2 -m sb3_gr2po.distributed --env Hopper-v5 --n-envs 32 -n 1000000 --out runs/hopper
    # several hosts: the same command on each, with --nnodes H --node-rank I --rdzv-endpoint HOST0:29500

Each rank steps ``--n-envs`` envs (its share of the group; the group is ``n_envs x world size``), seeded
``seed + 1000 * rank + i``. ``--resume runs/hopper/checkpoints/rl_model_<N>_steps.zip`` continues a run
on any world size. See docs/distributed.md.
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from sb3_gr2po.common.checkpoints import checkpoint_vecnormalize
from sb3_gr2po.distributed import DEFAULT_TIMEOUT_S, DistributedGR2PO, GroupLostError, init_group


def parse_hyperparameters(pairs: list[str]) -> dict[str, Any]:
    """``["n_steps=256", "policy_kwargs=dict(net_arch=[64, 64])"]`` -> keyword arguments of GR2PO."""
    values: dict[str, Any] = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep or not key.isidentifier():
            raise SystemExit(f"--hyperparams takes key=value pairs, got {pair!r}")
        try:
            values[key] = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            if text.startswith("dict("):
                values[key] = eval(text, {"__builtins__": {}}, {"dict": dict})  # policy_kwargs=dict(...), no builtins
            else:
                values[key] = text  # a plain string, e.g. advantage_estimator=reward
    return values


def make_env(env_id: str, n_envs: int, seed: int, envpool: bool) -> VecEnv:
    """This rank's share of the group."""
    if envpool:
        from sb3_gr2po.common.envpool_vec_env import make_envpool_vec_env

        return make_envpool_vec_env(env_id, n_envs=n_envs, seed=seed)
    return make_vec_env(env_id, n_envs=n_envs, seed=seed)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="torchrun ... -m sb3_gr2po.distributed", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    parser.add_argument("--env", required=True, help="gymnasium env id (every rank the same task)")
    parser.add_argument("--n-envs", type=int, default=16, help="envs per rank: this rank's share of the group")
    parser.add_argument("-n", "--n-timesteps", type=int, required=True, help="transitions of the whole group")
    parser.add_argument("--seed", type=int, default=0, help="base seed; rank r's envs use seed + 1000 r")
    parser.add_argument("--out", type=Path, required=True, help="rank 0 writes model.zip, vecnormalize.pkl, checkpoints/")
    parser.add_argument("--envpool", action="store_true", help="EnvPool's batched envs instead of gymnasium's")
    parser.add_argument("--normalize", action="store_true", help="VecNormalize observations (statistics merged over ranks)")
    parser.add_argument("--save-freq", type=int, default=0, help="checkpoint every this many group transitions (0: off)")
    parser.add_argument("--eval-freq", type=int, default=0, help="rank 0 evaluates every this many group transitions")
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--resume", type=Path, default=None, help="a model.zip or checkpoint saved by rank 0")
    parser.add_argument("--backend", choices=["gloo", "nccl"], default=None, help="default: nccl with CUDA, else gloo")
    parser.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S, help="seconds a collective waits for a rank")
    parser.add_argument("--hyperparams", nargs="*", default=[], metavar="KEY=VALUE", help="GR2PO arguments")
    args = parser.parse_args(argv)
    if args.n_envs < 1:
        parser.error(f"--n-envs must be >= 1 (envs per rank), got {args.n_envs}")

    group = init_group(args.backend, args.timeout)
    rank, world = group.rank, group.world_size
    env = make_env(args.env, args.n_envs, args.seed + 1000 * rank, args.envpool)
    hyperparams = parse_hyperparameters(args.hyperparams)
    checkpoints = args.out / "checkpoints"
    if args.normalize:
        stats = _vecnormalize_beside(args.resume) if args.resume else None  # the checkpoint's, else the model's
        env = VecNormalize.load(str(stats), env) if stats else VecNormalize(env, norm_obs=True, norm_reward=False)
    device = "cuda" if group.device.type == "cuda" else "cpu"
    if args.resume:
        model = DistributedGR2PO.load(args.resume, env=env, group=group, device=device, **hyperparams)
    else:
        model = DistributedGR2PO("MlpPolicy", env, group=group, seed=args.seed + rank, device=device,
                                 verbose=1 if rank == 0 else 0, **hyperparams)  # fmt: skip
    callbacks: list[BaseCallback] = []
    if rank == 0:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "command.json").write_text(json.dumps({"argv": sys.argv, "world_size": world}, indent=1) + "\n")
        steps_per_call = args.n_envs * world
        if args.save_freq > 0:
            callbacks.append(CheckpointCallback(max(args.save_freq // steps_per_call, 1), str(checkpoints),
                                                save_vecnormalize=args.normalize))  # fmt: skip
        if args.eval_freq > 0:
            eval_env = make_env(args.env, 1, args.seed + 10**6, False)
            if args.normalize:
                eval_env = VecNormalize(eval_env, norm_obs=True, norm_reward=False, training=False)
            callbacks.append(_SyncedEval(eval_env, max(args.eval_freq // steps_per_call, 1), args))
    start = time.perf_counter()
    try:
        model.learn(args.n_timesteps, callback=callbacks, reset_num_timesteps=args.resume is None)
    except GroupLostError as error:
        print(f"sb3_gr2po.distributed: {error}", file=sys.stderr, flush=True)
        os._exit(3)  # the process group is broken: do not wait in its destructor for the dead rank
    if rank == 0:
        model.save(args.out / "model.zip")
        if args.normalize:
            model.get_vec_normalize_env().save(str(args.out / "vecnormalize.pkl"))  # type: ignore[union-attr]
        print(f"saved {args.out / 'model.zip'} ({model.num_timesteps} transitions, world size {world})", flush=True)
        _write_summary(args, model, world, time.perf_counter() - start)
    return 0


def _write_summary(args: argparse.Namespace, model: DistributedGR2PO, world: int, wall_s: float) -> None:
    """``summary.json``: what the run cost, per rollout + update (timings after the first, which warms up)."""
    timings = model.timings[1:] or model.timings
    summary = {
        "world_size": world,
        "n_envs_per_rank": args.n_envs,
        "group_size": args.n_envs * world,
        "n_steps": model.n_steps,
        "batch_size": model.batch_size,
        "n_epochs": model.n_epochs,
        "parameters": sum(param.numel() for param in model.policy.parameters()),
        "timesteps": model.num_timesteps,
        "wall_s": round(wall_s, 3),
        "fps": round(model.num_timesteps / wall_s, 1),
        "rollout_seconds_mean": float(np.mean([t[0] for t in timings])),
        "update_seconds_mean": float(np.mean([t[1] for t in timings])),
        "bytes_reduced_per_update": int(np.median([t[2] for t in timings])),
        "updates": len(model.timings),
    }
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")


def _vecnormalize_beside(model_path: Path) -> Path | None:
    """The VecNormalize statistics saved with a checkpoint (``rl_model_vecnormalize_<N>_steps.pkl``) or a model."""
    beside = model_path.with_name("vecnormalize.pkl")
    return checkpoint_vecnormalize(model_path) or (beside if beside.is_file() else None)


class _SyncedEval(EvalCallback):
    """Rank 0's deterministic evaluation (SB3's EvalCallback syncs the training env's normalisation statistics)."""

    def __init__(self, eval_env: VecEnv, eval_freq: int, args: argparse.Namespace):
        super().__init__(
            eval_env,
            n_eval_episodes=args.eval_episodes,
            eval_freq=eval_freq,
            log_path=str(args.out / "eval"),
            best_model_save_path=str(args.out / "best"),
            deterministic=True,
        )


if __name__ == "__main__":
    raise SystemExit(main())
