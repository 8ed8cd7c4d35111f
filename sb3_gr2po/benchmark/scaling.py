"""
Throughput scaling with the group size N: GR2PO and SB3 PPO training fps and the raw stepping rate,
for DummyVecEnv, SubprocVecEnv and EnvPool, plus the rollout buffer's memory.

Every cell does the same work per transition: Hopper-v5, a rollout of T·N = 8192 transitions
(T = n_steps = 8192 / N: 1024 steps at N = 8, 8 at N = 1024), batch_size 2048 (4 minibatches), 5
epochs, 64×64 actor, target_kl=None, one torch thread, seed 0. So the update costs the same per
transition everywhere and what changes with N is the rollout: the per-step overhead spread over N
envs, and the VecEnv itself. Each cell times whole rollouts+updates (at least --min-transitions)
after one warm-up rollout.

    python -m sb3_gr2po.benchmark.scaling --out benchmarks/results/scaling.csv --plot benchmarks/results/scaling.png
"""

from __future__ import annotations

import argparse
import csv
import os
import platform
import warnings
from collections.abc import Callable

import numpy as np
import torch as th
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import SubprocVecEnv, VecEnv

from sb3_gr2po import GR2PO
from sb3_gr2po.benchmark.throughput import raw_stepping_fps, training_fps  # the same measurement

BACKENDS: dict[str, Callable[[str, int], VecEnv]] = {
    "DummyVecEnv": lambda env_id, n: make_vec_env(env_id, n_envs=n, seed=0),
    "SubprocVecEnv": lambda env_id, n: make_vec_env(env_id, n_envs=n, seed=0, vec_env_cls=SubprocVecEnv),
}


def envpool_backend(env_id: str, n: int) -> VecEnv:
    from sb3_gr2po.common.envpool_vec_env import make_envpool_vec_env

    return make_envpool_vec_env(env_id, n, seed=0)


BACKENDS["EnvPool"] = envpool_backend


def raw_fps(env: VecEnv, transitions: int) -> float:
    return raw_stepping_fps(env, max(transitions // env.num_envs, 20), np.random.default_rng(0))


def train_fps(algo: type, env: VecEnv, rollout: int, transitions: int) -> tuple[float, int]:
    model = algo(
        "MlpPolicy",
        env,
        n_steps=rollout // env.num_envs,
        batch_size=rollout // 4,
        n_epochs=5,
        target_kl=None,
        policy_kwargs=dict(net_arch=[64, 64]),
        device="cpu",
        seed=0,
    )
    model.learn(rollout)  # warm-up
    fps = training_fps(model, max(transitions // rollout, 1) * rollout)
    buffer = model.rollout_buffer
    memory = sum(v.nbytes for v in vars(buffer).values() if isinstance(v, np.ndarray))
    return fps, memory


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="Hopper-v5")
    parser.add_argument("--group-sizes", default="8,32,128,512,1024")
    parser.add_argument("--backends", default="DummyVecEnv,SubprocVecEnv,EnvPool")
    parser.add_argument(
        "--subproc-max",
        type=int,
        default=32,
        help="largest N for SubprocVecEnv (one process per env, each importing gymnasium and MuJoCo)",
    )
    parser.add_argument("--rollout", type=int, default=8192, help="T·N, transitions per rollout")
    parser.add_argument("--min-transitions", type=int, default=32768)
    parser.add_argument("--out", default="benchmarks/results/scaling.csv")
    parser.add_argument("--plot", default=None)
    args = parser.parse_args()
    warnings.filterwarnings("ignore")
    th.set_num_threads(1)

    rows = []
    for backend in args.backends.split(","):
        for n in map(int, args.group_sizes.split(",")):
            if backend == "SubprocVecEnv" and n > args.subproc_max:
                continue
            row: dict[str, object] = {"backend": backend, "n_envs": n}
            for label, measure in (
                ("raw_fps", lambda env: raw_fps(env, args.min_transitions)),
                ("gr2po", lambda env: train_fps(GR2PO, env, args.rollout, args.min_transitions)),
                ("ppo", lambda env: train_fps(PPO, env, args.rollout, args.min_transitions)),
            ):
                env = BACKENDS[backend](args.env, n)
                try:
                    result = measure(env)
                finally:
                    env.close()
                if isinstance(result, float):  # raw_fps
                    row["raw_fps"] = round(result, 1)
                else:
                    fps, memory = result
                    row[f"{label}_fps"] = round(fps, 1)
                    row[f"{label}_us_per_transition"] = round(1e6 / fps, 2)
                    row[f"{label}_buffer_mib"] = round(memory / 2**20, 3)
            row["gr2po_over_raw"] = round(row["gr2po_fps"] / row["raw_fps"], 3)  # type: ignore[operator]
            row["gr2po_over_ppo"] = round(row["gr2po_fps"] / row["ppo_fps"], 3)  # type: ignore[operator]
            rows.append(row)
            print(row, flush=True)
            with open(args.out, "w", newline="") as handle:  # written as it goes
                writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
                writer.writeheader()
                writer.writerows(rows)
    print(
        f"# {args.env}, T*N={args.rollout}, batch={args.rollout // 4}, 5 epochs, 64x64, torch {th.__version__}, "
        f"{platform.machine()} {os.cpu_count()} cores"
    )
    if args.plot:
        plot(rows, args.plot, args.env)


def plot(rows: list[dict], path: str, env_id: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    for backend in dict.fromkeys(r["backend"] for r in rows):
        cells = [r for r in rows if r["backend"] == backend]
        n = [r["n_envs"] for r in cells]
        (line,) = left.plot(n, [r["gr2po_fps"] for r in cells], "o-", label=f"GR2PO, {backend}")
        left.plot(n, [r["raw_fps"] for r in cells], "x:", color=line.get_color(), label=f"raw stepping, {backend}")
        left.plot(n, [r["ppo_fps"] for r in cells], "s--", color=line.get_color(), alpha=0.5, label=f"PPO, {backend}")
        right.plot(n, [r["gr2po_us_per_transition"] for r in cells], "o-", label=f"GR2PO, {backend}")
    for axis in (left, right):
        axis.set_xscale("log", base=2)
        axis.set_xlabel("group size N (parallel envs)")
        axis.grid(alpha=0.3)
    left.set_ylabel("transitions / s")
    left.set_yscale("log")
    right.set_ylabel("GR2PO µs per transition (rollout + update)")
    left.legend(fontsize=7)
    right.legend(fontsize=7)
    fig.suptitle(f"{env_id}: T·N = 8192, batch 2048, 5 epochs, 64×64 actor, 1 torch thread, 2-core CPU")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
