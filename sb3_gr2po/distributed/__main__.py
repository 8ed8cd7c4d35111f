"""
Train one GR2PO group spread over the ranks of a torchrun job; rank 0 logs, checkpoints and saves.

    torchrun --nproc-per-node 2 -m sb3_gr2po.distributed --env Hopper-v5 --n-envs 32 -n 1000000 --out runs/hopper
    # several hosts: the same command on each, with --nnodes H --node-rank I --rdzv-endpoint HOST0:29500

Each rank steps ``--n-envs`` envs (its share of the group; the group is ``n_envs x world size``), seeded
``seed + n_envs * rank + i``: the group's envs get ``seed`` to ``seed + n_envs x world size - 1``, the seeds
of one process holding all of them (``make_vec_env``'s). ``--resume runs/hopper/checkpoints/rl_model_<N>_steps.zip``
continues a run on any world size. See docs/distributed.md.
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
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from sb3_gr2po.common.checkpoints import checkpoint_vecnormalize
from sb3_gr2po.distributed import DEFAULT_TIMEOUT_S, DistributedGR2PO, GroupLostError, TorchDistributedGroup, init_group

#: GR2PO arguments the command sets itself, and where they come from
SET_BY_THE_COMMAND = {"policy": "MlpPolicy", "env": "--env and --n-envs", "seed": "--seed", "device": "the group's backend",
                      "verbose": "rank 0 speaks", "group": "torchrun"}  # fmt: skip


def parse_hyperparameters(pairs: list[str]) -> dict[str, Any]:
    """
    ``["n_steps=256", "policy_kwargs=dict(net_arch=[64, 64], activation_fn=nn.ReLU)"]`` -> keyword
    arguments of GR2PO. A ``dict(...)`` may name ``nn`` (torch's) and this package's feature extractors,
    as a zoo yml's ``policy_kwargs`` may.
    """
    from torch import nn

    from sb3_gr2po.common.normalization import POLICY_KWARGS_NAMES

    values: dict[str, Any] = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep or not key.isidentifier():
            raise SystemExit(f"--hyperparams takes key=value pairs, got {pair!r}")
        if key in SET_BY_THE_COMMAND:
            raise SystemExit(f"--hyperparams {key}: set by the command ({SET_BY_THE_COMMAND[key]}), not a hyperparameter")
        try:
            values[key] = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            if text.startswith("dict("):
                names = {"dict": dict, "nn": nn, **POLICY_KWARGS_NAMES}
                try:
                    values[key] = eval(text, {"__builtins__": {}}, names)  # policy_kwargs=dict(...), no builtins
                except NameError as error:
                    raise SystemExit(f"--hyperparams {key}: {error} (known: {sorted(names)})") from None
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
    parser.add_argument(
        "-n",
        "--n-timesteps",
        type=int,
        required=True,
        help="the whole group's transitions to reach in all (a resumed run continues to it)",
    )
    parser.add_argument("--seed", type=int, default=0, help="base seed; rank r uses seed + n_envs r (its env i: + i)")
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
    try:
        model = _make_model(args, group)
        callbacks = _rank_zero_callbacks(args, world) if rank == 0 else []
        start = time.perf_counter()
        # -n is the whole group's total: a resumed run continues to it
        model.learn(
            max(args.n_timesteps - model.num_timesteps, 0), callback=callbacks, reset_num_timesteps=args.resume is None
        )
    except GroupLostError as error:
        print(f"sb3_gr2po.distributed: {error}", file=sys.stderr, flush=True)
        os._exit(3)  # the process group is broken: do not wait in its destructor for the dead rank
    if rank == 0:
        model.save(args.out / "model.zip")
        if args.normalize:
            _save_atomically(model.get_vec_normalize_env(), args.out / "vecnormalize.pkl")
        print(f"saved {args.out / 'model.zip'} ({model.num_timesteps} transitions, world size {world})", flush=True)
        _write_summary(args, model, world, time.perf_counter() - start)
    return 0


def _make_model(args: argparse.Namespace, group: TorchDistributedGroup) -> DistributedGR2PO:
    """This rank's envs and model; rank r's seed is ``seed + n_envs r`` (its env i gets ``seed + n_envs r + i``)."""
    seed = args.seed + args.n_envs * group.rank  # the group's envs: seed + 0, 1, ..., as in one process (no overlap)
    env = make_env(args.env, args.n_envs, seed, args.envpool)
    hyperparams = parse_hyperparameters(args.hyperparams)
    stats = _vecnormalize_beside(args.resume) if args.resume else None
    if args.resume and stats is not None and not args.normalize:
        raise SystemExit(f"{args.resume} was trained under VecNormalize ({stats} beside it): pass --normalize to resume it")
    if args.resume and stats is None and args.normalize:
        raise SystemExit(
            f"--normalize, but no VecNormalize statistics beside {args.resume}: fresh ones would mismatch the policy"
        )
    if args.normalize:
        env = VecNormalize.load(str(stats), env) if stats else VecNormalize(env, norm_obs=True, norm_reward=False)
        env.training = True
    device = "cuda" if group.device.type == "cuda" else "cpu"
    if args.resume:
        # load() would restore rank 0's saved seed on every rank: each rank gets its own again
        return DistributedGR2PO.load(args.resume, env=env, group=group, device=device, seed=seed, **hyperparams)
    return DistributedGR2PO(
        "MlpPolicy", env, group=group, seed=seed, device=device, verbose=int(group.rank == 0), **hyperparams
    )


def _rank_zero_callbacks(args: argparse.Namespace, world: int) -> list[BaseCallback]:
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "command.json").write_text(json.dumps({"argv": sys.argv, "world_size": world}, indent=1) + "\n")
    callbacks: list[BaseCallback] = []
    if args.save_freq > 0:
        callbacks.append(RolloutCheckpoint(args.save_freq, args.out / "checkpoints"))
    if args.eval_freq > 0:
        eval_env = make_env(args.env, 1, args.seed + 10**6, False)
        if args.normalize:
            eval_env = VecNormalize(eval_env, norm_obs=True, norm_reward=False, training=False)
        callbacks.append(RolloutEval(eval_env, args.eval_freq, args))
    return callbacks


def _save_atomically(vec_normalize: VecNormalize | None, path: Path) -> None:
    assert vec_normalize is not None
    partial = path.with_name(f".{path.name}.partial")
    vec_normalize.save(str(partial))
    os.replace(partial, path)


class RolloutCheckpoint(BaseCallback):
    """
    Rank 0's checkpoints, at the start of a rollout: after the previous rollout's VecNormalize statistics
    were merged over the ranks (SB3's CheckpointCallback saves mid-rollout, with rank 0's own). The model
    file is written atomically by GR2PO.save, its statistics likewise.

    :param every: group transitions between checkpoints
    :param folder: where ``rl_model_<N>_steps.zip`` and ``rl_model_vecnormalize_<N>_steps.pkl`` go
    """

    def __init__(self, every: int, folder: Path):
        super().__init__()
        self.every, self.folder = every, folder
        self.next = every

    def _init_callback(self) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        self.next = (self.num_timesteps // self.every + 1) * self.every

    def _on_rollout_start(self) -> None:
        if self.num_timesteps < self.next:
            return
        self.next = (self.num_timesteps // self.every + 1) * self.every
        self.model.save(self.folder / f"rl_model_{self.num_timesteps}_steps.zip")
        vec_normalize = self.model.get_vec_normalize_env()
        if vec_normalize is not None:
            _save_atomically(vec_normalize, self.folder / f"rl_model_vecnormalize_{self.num_timesteps}_steps.pkl")

    def _on_step(self) -> bool:
        return True


class RolloutEval(EvalCallback):
    """
    Rank 0's deterministic evaluation at the start of a rollout, on a separate gymnasium env with the merged,
    frozen statistics; it never stops training (a stop on one rank only would leave the others waiting).
    """

    def __init__(self, eval_env: VecEnv, every: int, args: argparse.Namespace):
        super().__init__(
            eval_env,
            n_eval_episodes=args.eval_episodes,
            eval_freq=1,
            log_path=str(args.out / "eval"),
            best_model_save_path=str(args.out / "best"),
            deterministic=True,
        )
        self.every = every
        self.next = every

    def _on_step(self) -> bool:
        return True

    def _on_rollout_start(self) -> None:
        if self.num_timesteps >= self.next:
            self.next = (self.num_timesteps // self.every + 1) * self.every
            best = self.best_mean_reward
            super()._on_step()
            vec_normalize = self.model.get_vec_normalize_env()
            if self.best_mean_reward > best and vec_normalize is not None and self.best_model_save_path is not None:
                # the statistics the new best model was evaluated with, beside it
                _save_atomically(vec_normalize, Path(self.best_model_save_path) / "vecnormalize.pkl")


def _write_summary(args: argparse.Namespace, model: DistributedGR2PO, world: int, wall_s: float) -> None:
    """``summary.json``: what the run cost, per rollout + update (timings after the first, which warms up)."""
    timings = model.timings[1:] or model.timings or [(0.0, 0.0, 0)]
    summary = {
        "world_size": world,
        "n_envs_per_rank": args.n_envs,
        "group_size": args.n_envs * world,
        "n_steps": model.n_steps,
        "batch_size": model.batch_size,
        "n_epochs": model.n_epochs,
        "target_kl": model.target_kl,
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


if __name__ == "__main__":
    raise SystemExit(main())
